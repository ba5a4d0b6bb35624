//! Opening a store from a URL and applying the migrations.

use super::{Backend, Store};
use sqlx::postgres::PgPoolOptions;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use std::str::FromStr;
use std::sync::Arc;
use std::time::Duration;

/// How long a SQLite writer waits for another writer's lock before failing.
const SQLITE_BUSY_TIMEOUT: Duration = Duration::from_secs(30);
/// Connections in a SQLite file pool (readers run beside the one writer in WAL mode).
const SQLITE_MAX_CONNECTIONS: u32 = 8;
/// Connections in a PostgreSQL pool.
const PG_MAX_CONNECTIONS: u32 = 16;
/// How long to wait for a pooled connection.
const ACQUIRE_TIMEOUT: Duration = Duration::from_secs(30);

static SQLITE_MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations/sqlite");
static PG_MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations/postgres");

impl Store {
    /// Opens `url` and applies the migrations.
    ///
    /// Accepts "sqlite://path?mode=rwc", "sqlite::memory:", a plain file path (created if
    /// absent) or "postgres://...". SQLite runs in WAL mode with synchronous=FULL, so a
    /// committed (acked) frame survives a crash or power loss.
    pub async fn connect(url: &str) -> crate::Result<Store> {
        let backend = if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            Backend::Postgres(connect_postgres(url).await?)
        } else {
            Backend::Sqlite(connect_sqlite(url).await?)
        };
        let store = Store {
            backend: Arc::new(backend),
        };
        match &*store.backend {
            Backend::Sqlite(pool) => SQLITE_MIGRATOR.run(pool).await?,
            Backend::Postgres(pool) => PG_MIGRATOR.run(pool).await?,
        }
        tracing::info!(backend = store.backend(), "store ready, migrations applied");
        Ok(store)
    }
}

async fn connect_postgres(url: &str) -> crate::Result<sqlx::PgPool> {
    Ok(PgPoolOptions::new()
        .max_connections(PG_MAX_CONNECTIONS)
        .acquire_timeout(ACQUIRE_TIMEOUT)
        .connect(url)
        .await?)
}

async fn connect_sqlite(url: &str) -> crate::Result<sqlx::SqlitePool> {
    let memory = url.contains(":memory:") || url.contains("mode=memory");
    let options = if url.starts_with("sqlite:") {
        SqliteConnectOptions::from_str(url)?
    } else {
        SqliteConnectOptions::new().filename(url)
    };
    let options = options
        .create_if_missing(true)
        .foreign_keys(true)
        .busy_timeout(SQLITE_BUSY_TIMEOUT)
        .synchronous(SqliteSynchronous::Full);
    // A memory database exists once per connection: keep a single one (WAL needs a file).
    let (options, max) = if memory {
        (options.journal_mode(SqliteJournalMode::Memory), 1)
    } else {
        (
            options.journal_mode(SqliteJournalMode::Wal),
            SQLITE_MAX_CONNECTIONS,
        )
    };
    let mut pool = SqlitePoolOptions::new()
        .max_connections(max)
        .acquire_timeout(ACQUIRE_TIMEOUT);
    if memory {
        // Dropping the last connection would drop the database.
        pool = pool
            .min_connections(1)
            .idle_timeout(None)
            .max_lifetime(None);
    }
    Ok(pool.connect_with(options).await?)
}
