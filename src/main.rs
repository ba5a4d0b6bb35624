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

/// glibc's own setting of the malloc arena count; when set, it is left as given.
const ARENA_ENV: &str = "MALLOC_ARENA_MAX";

/// One malloc arena per core instead of glibc's eight. A session runs a thread per stage and
/// frees on other threads what one allocated (frames, keyframes); with many arenas the freed
/// memory stays spread over them: four drones' RSS grew 19 % from minute 1 to 5 and stopped
/// at the arena count, with one per core it is flat and the stages process more frames (see
/// docs/BENCHMARKS.md, "malloc arenas").
#[cfg(target_env = "gnu")]
fn limit_malloc_arenas() {
    if std::env::var_os(ARENA_ENV).is_some() {
        return;
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let arenas = i32::try_from(cores).unwrap_or(i32::MAX);
    // SAFETY: mallopt takes two integers; called first in main, before any thread exists.
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, arenas);
    }
}

/// Other C libraries keep their own allocator's behaviour.
#[cfg(not(target_env = "gnu"))]
fn limit_malloc_arenas() {}

fn main() -> std::process::ExitCode {
    limit_malloc_arenas();
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
