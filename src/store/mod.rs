//! One `Store` over SQLite (the embedded default) and PostgreSQL (fleets), via sqlx.
//!
//! The SQL is written once in the common subset of both dialects (`$N` placeholders, `ON
//! CONFLICT`, JSON as TEXT) and run on whichever pool the URL chose, so both backends behave
//! the same; the schema lives in migrations/sqlite and migrations/postgres.

pub mod admin;
mod connect;
mod finds;
mod frames;
mod jobs;
mod kinds;
mod late;
mod outputs;
mod rows;
mod sessions;
mod slam;
mod slam_restarts;
mod stages;
mod tokens;
mod tracks;
mod types;
mod write_tx;

pub use finds::{FindRecord, SightingRef};
pub use jobs::JobRecord;
pub use kinds::{
    EdgeKind, JobKind, JobStatus, SessionStatus, TrackKind, TrackState, TrackStatus, TrackingState,
};
pub use slam::{KeyframeImages, MapSummary, TrajectoryRow};
pub use slam_restarts::SlamRestart;
pub use stages::{StageCommit, StageFailure, StageProgress};
pub use tokens::TokenRecord;
pub use types::*;

use sqlx::{PgPool, SqlitePool};
use std::sync::Arc;
pub(crate) use write_tx::BeginWrite;

/// Runs `$body` with `$pool` bound to the concrete pool; the body is compiled once per backend.
macro_rules! on_pool {
    ($store:expr, |$pool:ident| $body:expr) => {
        match &*$store.backend {
            $crate::store::Backend::Sqlite($pool) => $body,
            $crate::store::Backend::Postgres($pool) => $body,
        }
    };
}
pub(crate) use on_pool;

/// The database behind a store.
#[derive(Debug)]
pub(crate) enum Backend {
    /// SQLite file or memory database, WAL with synchronous=FULL.
    Sqlite(SqlitePool),
    /// PostgreSQL.
    Postgres(PgPool),
}

/// The service's storage: sessions, frames and everything the pipelines produce. Cheap to clone.
#[derive(Debug, Clone)]
pub struct Store {
    backend: Arc<Backend>,
}

impl Store {
    /// The backend name: "sqlite" or "postgres".
    pub fn backend(&self) -> &'static str {
        match &*self.backend {
            Backend::Sqlite(_) => "sqlite",
            Backend::Postgres(_) => "postgres",
        }
    }

    /// Checks that the database answers (readiness).
    pub async fn ping(&self) -> crate::Result<()> {
        on_pool!(self, |pool| {
            sqlx::query("SELECT 1").execute(pool).await?;
        });
        Ok(())
    }

    /// Closes the pool, waiting for connections to finish (a clean shutdown).
    pub async fn close(&self) {
        on_pool!(self, |pool| pool.close().await)
    }
}

/// Converts a u64 to the i64 the databases store, refusing values that do not fit.
pub(crate) fn to_i64(v: u64, what: &str) -> crate::Result<i64> {
    i64::try_from(v).map_err(|_| crate::Error::InvalidArgument(format!("{what} {v} exceeds i64")))
}

/// Converts a stored i64 back to u64; a negative value means a corrupt row.
pub(crate) fn to_u64(v: i64, what: &str) -> crate::Result<u64> {
    u64::try_from(v).map_err(|_| crate::Error::Internal(format!("stored {what} {v} is negative")))
}

/// Converts a stored i64 to u32 (image sizes).
pub(crate) fn to_u32(v: i64, what: &str) -> crate::Result<u32> {
    u32::try_from(v).map_err(|_| crate::Error::Internal(format!("stored {what} {v} is not a u32")))
}

/// Serializes a value to the JSON text the schema stores.
pub(crate) fn to_json<T: serde::Serialize>(v: &T) -> crate::Result<String> {
    serde_json::to_string(v).map_err(|e| crate::Error::Internal(format!("encoding JSON: {e}")))
}

/// Parses stored JSON text.
pub(crate) fn from_json<T: serde::de::DeserializeOwned>(s: &str, what: &str) -> crate::Result<T> {
    serde_json::from_str(s)
        .map_err(|e| crate::Error::Internal(format!("stored {what} is not valid JSON: {e}")))
}
