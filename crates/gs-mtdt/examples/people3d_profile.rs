//! Runs the whole 3D people chain (detection + tracking) over pre-rendered simulator frames
//! many times, so a profiler (`perf record`) sees the chain and not the renderer.
//!
//!     cargo run -p gs-mtdt --example people3d_profile -- [frames] [passes] [validation_arc|validation_group]
//!
//! Prints the mean milliseconds per frame of each pass and the best pass. The benchmark of record is
//! `groundstation bench people3d` (release build, against PCL).

use gs_core::{ColorImage, DepthImage};
use gs_mtdt::people3d::{People3d, People3dConfig};
use gs_sim::{SimConfig, Simulator};
use std::time::Instant;

/// Frames of one profile run.
type Frames = Vec<(ColorImage, DepthImage)>;

/// Names a file that keeps the rendered frames between runs (e.g. under valgrind, where
/// rendering would take minutes).
const CACHE_ENV: &str = "GS_PROFILE_CACHE";

/// Frames rendered by default (every `STEP`-th frame of the crossing sequence).
const DEFAULT_FRAMES: usize = 30;
/// Passes over the frames by default.
const DEFAULT_PASSES: usize = 10;
/// Stride through the sequence so the frames cover its crossings.
const STEP: usize = 3;
/// Where the crossing sequence has people in view.
const FIRST: usize = 30;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    // A trailing sequence name profiles a validation sequence instead of the crossing.
    let sim_cfg = match raw.last().map(String::as_str) {
        Some("validation_arc") => SimConfig::validation_arc(),
        Some("validation_group") => SimConfig::validation_group(),
        _ => SimConfig::people_crossing(),
    };
    let args: Vec<usize> = raw
        .iter()
        .filter(|a| !a.starts_with("validation"))
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let frames = args.first().copied().unwrap_or(DEFAULT_FRAMES);
    let passes = args.get(1).copied().unwrap_or(DEFAULT_PASSES);
    opencv::core::set_num_threads(1)?;
    let sim = Simulator::new(sim_cfg)?;
    let k = sim.config().intrinsics.clone();
    let rendered = match std::env::var_os(CACHE_ENV) {
        Some(path) => cached(&sim, frames, std::path::Path::new(&path))?,
        None => render(&sim, frames)?,
    };
    let mut best = f64::MAX;
    for pass in 0..passes {
        let mut mtdt = People3d::new(People3dConfig::default())?;
        let (t0, mut people) = (Instant::now(), 0);
        for (c, d) in &rendered {
            people += mtdt.process(d, Some(c), &k)?.0.people.len();
        }
        let ms = t0.elapsed().as_secs_f64() * 1e3 / rendered.len() as f64;
        println!("pass {pass}: {ms:.2} ms/frame, {people} people");
        best = best.min(ms);
    }
    // The fastest pass is the one least disturbed by other load on the machine.
    println!("best {best:.2} ms/frame");
    Ok(())
}

fn render(sim: &Simulator, frames: usize) -> Result<Frames, Box<dyn std::error::Error>> {
    let mut out = Vec::new();
    for i in (0..frames).map(|i| (FIRST + i * STEP) % sim.len()) {
        let f = sim.render(i)?;
        let depth = f.frame.depth.ok_or("simulator frame without depth")?;
        out.push((f.frame.color, depth));
    }
    Ok(out)
}

/// The frames from `path` when it holds as many, else rendered and written there (raw
/// RGB bytes then little-endian depth, frame after frame).
fn cached(
    sim: &Simulator,
    frames: usize,
    path: &std::path::Path,
) -> Result<Frames, Box<dyn std::error::Error>> {
    let k = &sim.config().intrinsics;
    let (w, h) = (k.width, k.height);
    let px = (w * h) as usize;
    let per = px * 5;
    if let Ok(bytes) = std::fs::read(path) {
        if bytes.len() == per * frames {
            return bytes
                .chunks_exact(per)
                .map(|b| {
                    let color = ColorImage::new(w, h, b[..px * 3].to_vec())?;
                    let depth: Vec<u16> = b[px * 3..]
                        .chunks_exact(2)
                        .map(|d| u16::from_le_bytes([d[0], d[1]]))
                        .collect();
                    Ok((
                        color,
                        DepthImage::new(w, h, depth, sim.config().depth_scale)?,
                    ))
                })
                .collect();
        }
    }
    let out = render(sim, frames)?;
    let mut bytes = Vec::with_capacity(per * frames);
    for (c, d) in &out {
        bytes.extend_from_slice(&c.data);
        bytes.extend(d.data.iter().flat_map(|v| v.to_le_bytes()));
    }
    std::fs::write(path, bytes)?;
    Ok(out)
}
