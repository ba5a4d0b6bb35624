//! The command line (clap): one module per subcommand.

use clap::{Parser, Subcommand};

pub mod bench;
pub mod bench_auth;
pub mod bench_detectors;
pub mod bench_finds;
pub mod bench_load;
pub mod bench_mtdt2d;
pub mod bench_people3d;
pub mod bench_people3d_hog;
pub mod bench_slam;
pub mod demo;
pub mod demo_aerial;
pub mod detect_people;
pub mod eval;
pub mod eval_mot;
pub mod eval_people3d;
pub mod eval_slam;
pub mod replay;
pub mod serve;
mod serve_http;
pub mod serve_tls;
pub mod token;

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
    /// Serve gRPC ingest and the HTTP API.
    Serve(serve::ServeArgs),
    /// Be a drone: stream a recorded RGB-D folder to a server.
    Replay(replay::ReplayArgs),
    /// Start the service and fly the simulated drone into it.
    Demo(demo::DemoArgs),
    /// Offline evaluation: trajectory (ATE/RPE), MOT metrics, and the per-stage runs.
    Eval(eval::EvalArgs),
    /// Detect 3D people in one RGB-D frame; prints JSON.
    DetectPeople(detect_people::DetectPeopleArgs),
    /// Benchmarks (speed targets).
    Bench(bench_people3d::BenchArgs),
    /// API tokens: create, list, revoke.
    Token(token::TokenArgs),
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Serve(a) => serve::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Eval(a) => eval::run(a),
        Command::DetectPeople(a) => detect_people::run(a),
        Command::Bench(a) => bench_people3d::run(a),
        Command::Token(a) => token::run(a),
    }
}
