//! Who is calling: bearer tokens (`gs_<id>_<secret>`, Argon2id-hashed in the store), their
//! roles, and what each role may do. gRPC and REST both ask this module; neither decides alone.
//!
//! Checking a secret costs an Argon2id hash (tens of milliseconds, on purpose), so a verified
//! token is remembered by the SHA-256 of the presented text; a background poll of the store
//! forgets revoked tokens within [`crate::config::AuthConfig::revocation_poll_ms`].

use crate::store::{SessionRecord, Store, TokenRecord};
use crate::{Error, Result};
use argon2::password_hash::{PasswordHash, PasswordHasher, PasswordVerifier, SaltString};
use argon2::Argon2;
use rand::RngCore;
use sha2::{Digest, Sha256};
use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// What a token lets its holder do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// One drone: opens, streams into, resumes and closes only its own sessions.
    Drone,
    /// Reads everything over REST, SSE and the dashboard.
    Operator,
    /// Everything: jobs, closing any session.
    Admin,
}

impl Role {
    /// The stored name.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Drone => "drone",
            Role::Operator => "operator",
            Role::Admin => "admin",
        }
    }

    /// Parses a stored or typed name.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "drone" => Ok(Role::Drone),
            "operator" => Ok(Role::Operator),
            "admin" => Ok(Role::Admin),
            other => Err(Error::InvalidArgument(format!(
                "unknown role {other:?} (drone, operator or admin)"
            ))),
        }
    }
}

/// An authenticated caller.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Principal {
    /// The token's id ("insecure" when auth is off).
    pub token_id: String,
    /// Its role.
    pub role: Role,
    /// The drone a drone token is bound to.
    pub drone_id: Option<String>,
}

impl Principal {
    /// The caller when auth is turned off: may do everything.
    fn insecure() -> Self {
        Self {
            token_id: "insecure".into(),
            role: Role::Admin,
            drone_id: None,
        }
    }

    /// May this caller open (or resume) a session of `drone_id`?
    pub fn may_fly(&self, drone_id: &str) -> Result<()> {
        match self.role {
            Role::Admin => Ok(()),
            Role::Drone if self.drone_id.as_deref() == Some(drone_id) => Ok(()),
            Role::Drone => Err(Error::PermissionDenied(format!(
                "token {} is bound to another drone than {drone_id:?}",
                self.token_id
            ))),
            Role::Operator => Err(Error::PermissionDenied(
                "an operator token cannot fly a drone (drone or admin role needed)".into(),
            )),
        }
    }

    /// May this caller stream into, resume or close session `s`?
    pub fn may_use_session(&self, s: &SessionRecord) -> Result<()> {
        self.may_fly(&s.drone_id).map_err(|e| match e {
            Error::PermissionDenied(_) if self.role == Role::Drone => {
                Error::PermissionDenied(format!("session {} belongs to another drone", s.id))
            }
            e => e,
        })
    }

    /// May this caller read (REST GET, SSE, dashboard)?
    pub fn may_read(&self) -> Result<()> {
        match self.role {
            Role::Operator | Role::Admin => Ok(()),
            Role::Drone => Err(Error::PermissionDenied(
                "a drone token cannot read the operator API (operator or admin role needed)".into(),
            )),
        }
    }

    /// May this caller change state over REST (jobs)?
    pub fn may_admin(&self) -> Result<()> {
        match self.role {
            Role::Admin => Ok(()),
            r => Err(Error::PermissionDenied(format!(
                "the {} role cannot do this (admin role needed)",
                r.as_str()
            ))),
        }
    }
}

/// Prefix of every token's text.
const TOKEN_PREFIX: &str = "gs_";
/// Random bytes of a token's public id.
const ID_BYTES: usize = 8;
/// Random bytes of the Argon2 salt (the PHC string format's recommended 16).
const SALT_BYTES: usize = 16;
/// Random bytes of a token's secret (256 bits).
const SECRET_BYTES: usize = 32;

/// A new token: its stored row and the text shown once to whoever made it.
#[derive(Debug)]
pub struct NewToken {
    /// The row to store (with the hash, not the secret).
    pub record: TokenRecord,
    /// The whole token text (`gs_<id>_<secret>`): shown once, never stored.
    pub secret: String,
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn random_hex(n: usize) -> String {
    let mut b = vec![0u8; n];
    rand::rng().fill_bytes(&mut b);
    hex(&b)
}

/// Makes a token of `role` (a drone token needs the drone it is bound to).
pub fn new_token(role: Role, drone_id: Option<&str>, name: &str) -> Result<NewToken> {
    let drone_id = match (role, drone_id) {
        (Role::Drone, Some(d)) => {
            super::limits::check_drone_id(d)?;
            Some(d.to_string())
        }
        (Role::Drone, None) => {
            return Err(Error::InvalidArgument(
                "a drone token needs --drone-id (the drone it may fly)".into(),
            ))
        }
        (_, Some(_)) => {
            return Err(Error::InvalidArgument(
                "--drone-id is only for drone tokens".into(),
            ))
        }
        (_, None) => None,
    };
    let id = random_hex(ID_BYTES);
    let secret = random_hex(SECRET_BYTES);
    let mut salt = [0u8; SALT_BYTES];
    rand::rng().fill_bytes(&mut salt);
    let salt = SaltString::encode_b64(&salt)
        .map_err(|e| Error::Internal(format!("encoding a salt: {e}")))?;
    let secret_hash = Argon2::default()
        .hash_password(secret.as_bytes(), &salt)
        .map_err(|e| Error::Internal(format!("hashing the token: {e}")))?
        .to_string();
    Ok(NewToken {
        record: TokenRecord {
            id: id.clone(),
            name: name.to_string(),
            role: role.as_str().to_string(),
            drone_id,
            secret_hash,
            created_at: chrono::Utc::now(),
            revoked_at: None,
        },
        secret: format!("{TOKEN_PREFIX}{id}_{secret}"),
    })
}

/// Makes a token and stores it; returns the text to hand out.
pub async fn issue(
    store: &Store,
    role: Role,
    drone_id: Option<&str>,
    name: &str,
) -> Result<String> {
    let t = new_token(role, drone_id, name)?;
    store.insert_token(&t.record).await?;
    Ok(t.secret)
}

/// Splits a token's text into id and secret.
fn split_token(text: &str) -> Option<(&str, &str)> {
    let rest = text.strip_prefix(TOKEN_PREFIX)?;
    let (id, secret) = rest.split_once('_')?;
    let hexish = |s: &str, n: usize| s.len() == 2 * n && s.bytes().all(|b| b.is_ascii_hexdigit());
    (hexish(id, ID_BYTES) && hexish(secret, SECRET_BYTES)).then_some((id, secret))
}

/// The token text of an `authorization` value (`Bearer <token>`).
pub fn bearer(header: Option<&str>) -> Result<&str> {
    let h = header.ok_or_else(|| {
        Error::Unauthenticated("no token: send `authorization: Bearer <token>`".into())
    })?;
    let (scheme, token) = h
        .trim()
        .split_once(' ')
        .ok_or_else(|| Error::Unauthenticated("authorization is not `Bearer <token>`".into()))?;
    if !scheme.eq_ignore_ascii_case("bearer") {
        return Err(Error::Unauthenticated(
            "authorization is not `Bearer <token>`".into(),
        ));
    }
    Ok(token.trim())
}

/// Verified tokens by the SHA-256 of their text, with their ids for revocation.
#[derive(Default)]
struct Cache {
    by_digest: HashMap<[u8; 32], Principal>,
}

/// The authenticator: on (tokens from the store) or off (`--insecure-no-auth`).
pub struct Auth {
    store: Option<Store>,
    cache: Mutex<Cache>,
    /// Argon2 checks running at once: each holds 19 MiB and a core for ~80 ms, so a flood of
    /// wrong secrets for a known token id must queue here instead of filling the blocking pool.
    verify_slots: tokio::sync::Semaphore,
}

/// Argon2 verifications at once (a first use per token is rare; more would only buy a
/// guesser more CPU and memory).
const VERIFY_SLOTS: usize = 2;

impl std::fmt::Debug for Auth {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Auth")
            .field("enabled", &self.enabled())
            .finish()
    }
}

impl Auth {
    /// Tokens checked against `store`.
    pub fn with_store(store: Store) -> Self {
        Self {
            store: Some(store),
            cache: Mutex::default(),
            verify_slots: tokio::sync::Semaphore::new(VERIFY_SLOTS),
        }
    }

    /// No authentication: every caller may do everything (local use and tests only).
    pub fn insecure() -> Self {
        Self {
            store: None,
            cache: Mutex::default(),
            verify_slots: tokio::sync::Semaphore::new(VERIFY_SLOTS),
        }
    }

    /// Whether tokens are required.
    pub fn enabled(&self) -> bool {
        self.store.is_some()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Cache> {
        // The cache holds no invariant a panicking holder could break: keep using it.
        self.cache.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Who sends this `authorization` header value: UNAUTHENTICATED when missing, malformed,
    /// unknown, wrong or revoked.
    pub async fn authenticate(&self, header: Option<&str>) -> Result<Principal> {
        let Some(store) = &self.store else {
            return Ok(Principal::insecure());
        };
        let token = bearer(header)?;
        let digest: [u8; 32] = Sha256::digest(token.as_bytes()).into();
        if let Some(p) = self.lock().by_digest.get(&digest) {
            return Ok(p.clone());
        }
        let refused = || Error::Unauthenticated("unknown or revoked token".into());
        let (id, secret) = split_token(token).ok_or_else(refused)?;
        // An unknown id costs a lookup, not a hash.
        let rec = store.token(id).await?.ok_or_else(refused)?;
        if rec.revoked_at.is_some() {
            return Err(refused());
        }
        let hash = rec.secret_hash.clone();
        let secret = secret.to_string();
        let _slot = self
            .verify_slots
            .acquire()
            .await
            .map_err(|e| Error::Internal(format!("token check slots: {e}")))?;
        let ok = tokio::task::spawn_blocking(move || {
            PasswordHash::new(&hash)
                .map(|h| {
                    Argon2::default()
                        .verify_password(secret.as_bytes(), &h)
                        .is_ok()
                })
                .unwrap_or(false)
        })
        .await
        .map_err(|e| Error::Internal(format!("checking a token: {e}")))?;
        if !ok {
            return Err(refused());
        }
        let p = Principal {
            token_id: rec.id,
            role: Role::parse(&rec.role)?,
            drone_id: rec.drone_id,
        };
        self.lock().by_digest.insert(digest, p.clone());
        Ok(p)
    }

    /// Forgets every remembered token that is no longer active.
    pub async fn refresh(&self) -> Result<()> {
        let Some(store) = &self.store else {
            return Ok(());
        };
        let active: HashSet<String> = store.active_token_ids().await?.into_iter().collect();
        self.lock()
            .by_digest
            .retain(|_, p| active.contains(&p.token_id));
        Ok(())
    }

    /// Polls the store every `every` until `stop` turns true, so a revocation by
    /// `groundstation token revoke` takes effect on this running server.
    pub fn spawn_revocation_poll(
        self: &Arc<Self>,
        every: Duration,
        stop: tokio::sync::watch::Receiver<bool>,
    ) {
        if !self.enabled() {
            return;
        }
        let auth = Arc::clone(self);
        super::every_until(every, stop, move || {
            let auth = Arc::clone(&auth);
            async move {
                if let Err(e) = auth.refresh().await {
                    tracing::warn!("refreshing revoked tokens: {e}");
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_split_only_in_their_own_shape() {
        let t = new_token(Role::Operator, None, "ops").expect("token");
        let (id, secret) = split_token(&t.secret).expect("split");
        assert_eq!(id, t.record.id);
        assert_eq!(secret.len(), 2 * SECRET_BYTES);
        assert!(
            !t.record.secret_hash.contains(secret),
            "the hash is not the secret"
        );
        assert!(split_token("gs_zz_zz").is_none());
        assert!(split_token(&t.secret.replace("gs_", "xx_")).is_none());
        assert!(split_token(&format!("{}0", t.secret)).is_none());
    }

    #[test]
    fn roles_allow_what_the_issue_says() {
        let drone = Principal {
            token_id: "a".into(),
            role: Role::Drone,
            drone_id: Some("d1".into()),
        };
        assert!(drone.may_fly("d1").is_ok());
        assert!(matches!(
            drone.may_fly("d2"),
            Err(Error::PermissionDenied(_))
        ));
        assert!(drone.may_read().is_err() && drone.may_admin().is_err());
        let op = Principal {
            role: Role::Operator,
            drone_id: None,
            ..drone.clone()
        };
        assert!(op.may_read().is_ok() && op.may_fly("d1").is_err() && op.may_admin().is_err());
        let admin = Principal {
            role: Role::Admin,
            ..op
        };
        assert!(
            admin.may_read().is_ok() && admin.may_fly("d9").is_ok() && admin.may_admin().is_ok()
        );
    }

    #[test]
    fn drone_tokens_are_bound_and_only_drone_tokens() {
        assert!(new_token(Role::Drone, None, "x").is_err());
        assert!(new_token(Role::Admin, Some("d1"), "x").is_err());
        assert!(new_token(Role::Drone, Some("bad id with spaces"), "x").is_err());
        assert_eq!(
            new_token(Role::Drone, Some("d1"), "x")
                .expect("token")
                .record
                .drone_id
                .as_deref(),
            Some("d1")
        );
    }

    #[test]
    fn bearer_wants_the_bearer_scheme() {
        assert!(matches!(bearer(None), Err(Error::Unauthenticated(_))));
        assert!(bearer(Some("Basic abc")).is_err());
        assert!(bearer(Some("abc")).is_err());
        assert_eq!(bearer(Some("Bearer gs_x")).expect("ok"), "gs_x");
        assert_eq!(bearer(Some("bearer  gs_x ")).expect("ok"), "gs_x");
    }
}
