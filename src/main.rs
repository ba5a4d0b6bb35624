//! groundstation: the ground-station service for search-and-rescue drones.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = groundstation::cli::Cli::parse();
    match groundstation::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
