//! API tokens: their rows (id, name, role, bound drone, the secret's hash), never the secret.

use super::{on_pool, Store};
use chrono::{DateTime, Utc};
use serde::Serialize;

/// One token as stored (the secret is only its Argon2id hash).
#[derive(Debug, Clone, PartialEq, Serialize, sqlx::FromRow)]
pub struct TokenRecord {
    /// The public id (the part of the token before the secret).
    pub id: String,
    /// A name for people ("drone-7 field laptop").
    pub name: String,
    /// `drone`, `operator` or `admin`.
    pub role: String,
    /// The drone a `drone` token is bound to.
    pub drone_id: Option<String>,
    /// The secret's Argon2id hash (PHC string); not serialised.
    #[serde(skip)]
    pub secret_hash: String,
    /// When it was made.
    pub created_at: DateTime<Utc>,
    /// When it was revoked; a revoked token lets nobody in.
    pub revoked_at: Option<DateTime<Utc>>,
}

/// The columns of a token row, in [`TokenRecord`]'s order (a macro: sqlx wants static SQL).
macro_rules! columns {
    () => {
        "id, name, role, drone_id, secret_hash, created_at, revoked_at"
    };
}

impl Store {
    /// Stores a new token.
    pub async fn insert_token(&self, t: &TokenRecord) -> crate::Result<()> {
        on_pool!(self, |pool| {
            sqlx::query(
                "INSERT INTO tokens (id, name, role, drone_id, secret_hash, created_at, \
                 revoked_at) VALUES ($1, $2, $3, $4, $5, $6, $7)",
            )
            .bind(&t.id)
            .bind(&t.name)
            .bind(&t.role)
            .bind(t.drone_id.as_deref())
            .bind(&t.secret_hash)
            .bind(t.created_at)
            .bind(t.revoked_at)
            .execute(pool)
            .await?;
        });
        Ok(())
    }

    /// The token with this id, revoked or not.
    pub async fn token(&self, id: &str) -> crate::Result<Option<TokenRecord>> {
        Ok(on_pool!(self, |pool| {
            sqlx::query_as(concat!("SELECT ", columns!(), " FROM tokens WHERE id = $1"))
                .bind(id)
                .fetch_optional(pool)
                .await?
        }))
    }

    /// Every token, oldest first.
    pub async fn list_tokens(&self) -> crate::Result<Vec<TokenRecord>> {
        Ok(on_pool!(self, |pool| {
            sqlx::query_as(concat!(
                "SELECT ",
                columns!(),
                " FROM tokens ORDER BY created_at, id"
            ))
            .fetch_all(pool)
            .await?
        }))
    }

    /// Ids of the tokens not revoked (what a running server polls to honour revocations).
    pub async fn active_token_ids(&self) -> crate::Result<Vec<String>> {
        let rows: Vec<(String,)> = on_pool!(self, |pool| {
            sqlx::query_as("SELECT id FROM tokens WHERE revoked_at IS NULL")
                .fetch_all(pool)
                .await?
        });
        Ok(rows.into_iter().map(|(id,)| id).collect())
    }

    /// Revokes a token; false when there is no such token or it was revoked already.
    pub async fn revoke_token(&self, id: &str, at: DateTime<Utc>) -> crate::Result<bool> {
        let n = on_pool!(self, |pool| {
            sqlx::query("UPDATE tokens SET revoked_at = $1 WHERE id = $2 AND revoked_at IS NULL")
                .bind(at)
                .bind(id)
                .execute(pool)
                .await?
                .rows_affected()
        });
        Ok(n == 1)
    }
}
