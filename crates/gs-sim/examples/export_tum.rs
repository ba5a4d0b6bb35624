//! Writes a preset's first frames as a TUM RGB-D folder (rgb/, depth/, groundtruth.txt, ...)
//! for `groundstation replay`.
//!
//! `cargo run --release -p gs-sim --example export_tum -- [validation_arc|validation_group|slam_holdout|loop_flight] OUT_DIR [FRAMES]`

use gs_sim::{SimConfig, Simulator};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let cfg = match args.get(1).map(String::as_str) {
        Some("validation_arc") => SimConfig::validation_arc(),
        Some("validation_group") => SimConfig::validation_group(),
        Some("slam_holdout") => SimConfig::slam_holdout(),
        Some("loop_flight") => SimConfig::loop_flight(),
        other => return Err(format!("unknown preset {other:?}").into()),
    };
    let out = PathBuf::from(args.get(2).ok_or("OUT_DIR missing")?);
    let sim = Simulator::new(cfg)?;
    let frames = match args.get(3) {
        Some(n) => n.parse::<usize>()?.min(sim.len()),
        None => sim.len(),
    };
    gs_sim::tum::write_tum_prefix(&sim, frames, &out, |_, _| {})?;
    println!("{frames} frames in {}", out.display());
    Ok(())
}
