//! Write transactions that wait for SQLite's one writer instead of failing.
//!
//! A deferred SQLite transaction that reads before it writes holds a WAL read snapshot; if
//! another connection commits in between, upgrading to the write lock fails at once with
//! SQLITE_BUSY ("database is locked": the busy timeout cannot help, waiting would not make
//! the snapshot current). `BEGIN IMMEDIATE` takes the write lock when the transaction starts,
//! where the busy timeout does wait. PostgreSQL's plain BEGIN already behaves.

use sqlx::{PgPool, Postgres, Sqlite, SqlitePool, Transaction};

/// A pool that can start a write transaction.
pub(crate) trait BeginWrite {
    /// The database of the pool.
    type Db: sqlx::Database;

    /// Starts a transaction that will write.
    async fn begin_write(&self) -> Result<Transaction<'static, Self::Db>, sqlx::Error>;
}

impl BeginWrite for SqlitePool {
    type Db = Sqlite;

    async fn begin_write(&self) -> Result<Transaction<'static, Sqlite>, sqlx::Error> {
        self.begin_with("BEGIN IMMEDIATE").await
    }
}

impl BeginWrite for PgPool {
    type Db = Postgres;

    async fn begin_write(&self) -> Result<Transaction<'static, Postgres>, sqlx::Error> {
        self.begin().await
    }
}
