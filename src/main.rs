//! groundstation: the ground-station service for search-and-rescue drones.

mod harness;

use clap::{Parser, Subcommand};
use groundstation::cli::{demo, detect_people, replay, serve, token};

/// Ground station for search-and-rescue drones.
#[derive(Debug, Parser)]
#[command(name = "groundstation", version, about)]
struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
enum Command {
    /// Serve gRPC ingest and the HTTP API.
    Serve(serve::ServeArgs),
    /// Be a drone: stream a recorded RGB-D folder to a server.
    Replay(replay::ReplayArgs),
    /// Start the service and fly the simulated drone into it.
    Demo(demo::DemoArgs),
    /// Offline evaluation: trajectory (ATE/RPE), MOT metrics, and the per-stage runs.
    Eval(harness::eval::EvalArgs),
    /// Detect 3D people in one RGB-D frame; prints JSON.
    DetectPeople(detect_people::DetectPeopleArgs),
    /// Benchmarks (speed targets).
    Bench(harness::bench_people3d::BenchArgs),
    /// API tokens: create, list, revoke.
    Token(token::TokenArgs),
}

/// Runs one parsed command line.
fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Serve(a) => serve::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Eval(a) => harness::eval::run(a),
        Command::DetectPeople(a) => detect_people::run(a),
        Command::Bench(a) => harness::bench_people3d::run(a),
        Command::Token(a) => token::run(a),
    }
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
