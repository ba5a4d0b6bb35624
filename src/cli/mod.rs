//! The command line (clap): one module per subcommand.

use clap::{Parser, Subcommand};

/// Ground station for search-and-rescue drones.
#[derive(Debug, Parser)]
#[command(name = "groundstation", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the version (placeholder until the subcommands land).
    Version,
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Version => {
            println!("groundstation {}", env!("CARGO_PKG_VERSION"));
            Ok(())
        }
    }
}
