//! Rendering speed per preset and resolution: `cargo run --release -p gs-sim --example bench [FRAMES]`.

use gs_sim::{SimConfig, Simulator};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let presets = [
        ("people_crossing", SimConfig::people_crossing()),
        ("loop_flight", SimConfig::loop_flight()),
        ("demo", SimConfig::demo()),
    ];
    println!("| preset | resolution | frames | ms/frame |");
    println!("|---|---|---|---|");
    for (name, cfg) in presets {
        for scale in [1.0, 0.5] {
            let sim = Simulator::new(cfg.clone().scaled(scale))?;
            let k = &sim.config().intrinsics;
            let frames = n.min(sim.len());
            // Spread the frames over the sequence so all views count.
            let step = (sim.len() / frames).max(1);
            let start = Instant::now();
            for i in (0..sim.len()).step_by(step).take(frames) {
                std::hint::black_box(sim.render(i)?);
            }
            let ms = start.elapsed().as_secs_f64() * 1e3 / frames as f64;
            println!("| {name} | {}x{} | {frames} | {ms:.1} |", k.width, k.height);
        }
    }
    Ok(())
}
