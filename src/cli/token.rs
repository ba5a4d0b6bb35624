//! `groundstation token create | list | revoke`: the API tokens in the service's database.
//! A running server honours a revocation within `auth.revocation_poll_ms`.

use crate::service::auth::{self, Role};
use crate::store::Store;
use anyhow::Context;

/// Flags of `token`.
#[derive(Debug, Clone, clap::Args)]
pub struct TokenArgs {
    /// What to do.
    #[command(subcommand)]
    pub action: TokenAction,
}

/// The token subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum TokenAction {
    /// Make a token; prints `id <ID>`, then the secret, once, as the last line.
    Create {
        /// drone (bound to --drone-id), operator (reads) or admin (everything).
        #[arg(long)]
        role: String,
        /// The drone a drone token may fly.
        #[arg(long)]
        drone_id: Option<String>,
        /// A name for people.
        #[arg(long, default_value = "")]
        name: String,
        /// The service's database.
        #[arg(long, env = "GS_DATABASE_URL", default_value = crate::config::DEFAULT_DATABASE_URL)]
        database_url: String,
    },
    /// List the tokens (never their secrets).
    List {
        /// The service's database.
        #[arg(long, env = "GS_DATABASE_URL", default_value = crate::config::DEFAULT_DATABASE_URL)]
        database_url: String,
    },
    /// Revoke a token by its id.
    Revoke {
        /// The token's id (from `create` or `list`).
        id: String,
        /// The service's database.
        #[arg(long, env = "GS_DATABASE_URL", default_value = crate::config::DEFAULT_DATABASE_URL)]
        database_url: String,
    },
}

async fn open(url: &str) -> anyhow::Result<Store> {
    Store::connect(url)
        .await
        .with_context(|| format!("opening the database {url}"))
}

/// Runs `token`.
pub fn run(args: TokenArgs) -> anyhow::Result<()> {
    let rt = tokio::runtime::Runtime::new()?;
    rt.block_on(async {
        match args.action {
            TokenAction::Create {
                role,
                drone_id,
                name,
                database_url,
            } => {
                let role = Role::parse(&role)?;
                let t = auth::new_token(role, drone_id.as_deref(), &name)?;
                let store = open(&database_url).await?;
                store.insert_token(&t.record).await?;
                store.close().await;
                println!("id {}", t.record.id);
                eprintln!("the secret is shown once; keep it (the store holds only its hash):");
                println!("{}", t.secret);
            }
            TokenAction::List { database_url } => {
                let store = open(&database_url).await?;
                let tokens = store.list_tokens().await?;
                store.close().await;
                println!(
                    "{:<16} {:<8} {:<20} {:<25} {:<25} name",
                    "id", "role", "drone_id", "created", "revoked"
                );
                for t in tokens {
                    println!(
                        "{:<16} {:<8} {:<20} {:<25} {:<25} {}",
                        t.id,
                        t.role,
                        t.drone_id.as_deref().unwrap_or("-"),
                        t.created_at
                            .to_rfc3339_opts(chrono::SecondsFormat::Secs, true),
                        t.revoked_at
                            .map(|r| r.to_rfc3339_opts(chrono::SecondsFormat::Secs, true))
                            .unwrap_or_else(|| "-".into()),
                        t.name
                    );
                }
            }
            TokenAction::Revoke { id, database_url } => {
                let store = open(&database_url).await?;
                let done = store.revoke_token(&id, chrono::Utc::now()).await?;
                store.close().await;
                if !done {
                    anyhow::bail!(
                        "no active token with id {id:?} (see `groundstation token list`)"
                    );
                }
                println!("revoked {id}");
            }
        }
        anyhow::Ok(())
    })
}
