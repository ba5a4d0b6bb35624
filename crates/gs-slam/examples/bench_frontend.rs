//! Frontend speed at 640x480 on the simulator's loop flight (30 fps motion), one thread:
//! ms per frame for tracking alone and with the backend run in turn.
//!
//! `cargo run -p gs-slam --example bench_frontend [FRAMES [STEP]]` (every STEP-th frame: what a
//! stage that falls behind sees; gs-slam and its dependencies are
//! built at opt-level 2 in the dev profile, so this matches a release build closely).
//! Besides wall time it reports this thread's CPU time (Linux schedstat), which a loaded
//! machine inflates far less.

use gs_sim::{SimConfig, Simulator};
use gs_slam::{Slam, SlamConfig};
use std::time::Instant;

/// This thread's time on a CPU so far, seconds (0 where schedstat is unavailable).
fn cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .map_or(0.0, |ns| ns as f64 * 1e-9)
}

/// The image after a JPEG encode and decode at quality `q`.
fn jpeg_roundtrip(
    c: &gs_core::ColorImage,
    q: u8,
) -> Result<gs_core::ColorImage, Box<dyn std::error::Error>> {
    let mut buf = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, q).encode(
        &c.data,
        c.width,
        c.height,
        image::ExtendedColorType::Rgb8,
    )?;
    let back = image::load_from_memory(&buf)?.to_rgb8();
    Ok(gs_core::ColorImage::new(
        c.width,
        c.height,
        back.into_raw(),
    )?)
}

/// Frames timed unless given on the command line.
const DEFAULT_FRAMES: usize = 150;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // One thread: OpenCV's worker threads would do SIFT outside this thread's CPU clock.
    opencv::core::set_num_threads(1)?;
    let n: usize = match std::env::args().nth(1) {
        Some(s) => s.parse()?,
        None => DEFAULT_FRAMES,
    };
    let step: usize = match std::env::args().nth(2) {
        Some(s) => s.parse::<usize>()?.max(1),
        None => 1,
    };
    let sim = Simulator::new(SimConfig::loop_flight())?;
    // GS_BENCH_JPEG=Q sends the colour through JPEG at quality Q first, as a drone's stream
    // arrives.
    let jpeg: Option<u8> = std::env::var("GS_BENCH_JPEG")
        .ok()
        .and_then(|q| q.parse().ok());
    let mut frames = Vec::new();
    for i in (0..n.min(sim.len())).step_by(step) {
        let mut f = sim.render(i)?.frame;
        if let Some(q) = jpeg {
            f.color = jpeg_roundtrip(&f.color, q)?;
        }
        frames.push(f);
    }
    let cfg = SlamConfig::default();
    let mut slam = Slam::new(&cfg, &sim.config().intrinsics)?;
    let (mut front, mut front_cpu, mut back, mut kfs, mut lost) = (0.0, 0.0, 0.0, 0usize, 0usize);
    let mut relocalised = 0usize;
    for f in &frames {
        let (t0, c0) = (Instant::now(), cpu_seconds());
        let out = slam.track(f)?;
        front += t0.elapsed().as_secs_f64();
        front_cpu += cpu_seconds() - c0;
        lost += usize::from(out.pose.is_none());
        relocalised += usize::from(out.state == gs_slam::TrackingState::Relocalised);
        if let Some(kf) = out.new_keyframe {
            let t1 = Instant::now();
            slam.map_keyframe(kf)?;
            back += t1.elapsed().as_secs_f64();
            kfs += 1;
        }
    }
    let m = frames.len() as f64;
    println!(
        "{{\"frames\": {}, \"keyframes\": {kfs}, \"lost\": {lost}, \"relocalised\": {relocalised}, \"frontend_ms_per_frame\": {:.2}, \"frontend_fps\": {:.1}, \"frontend_cpu_ms_per_frame\": {:.2}, \"frontend_cpu_fps\": {:.1}, \"backend_ms_per_keyframe\": {:.1}}}",
        frames.len(),
        front * 1e3 / m,
        m / front,
        front_cpu * 1e3 / m,
        m / front_cpu,
        back * 1e3 / kfs.max(1) as f64
    );
    Ok(())
}
