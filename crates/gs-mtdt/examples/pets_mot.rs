//! Measures the 2D pipeline on PETS09-S2L1: `cargo run --release -p gs-mtdt --example pets_mot
//! -- [motion_hog|classical|external|upper_body|learned|auto] [max_frames]`. Prints one JSON line per run.

#[path = "../tests/support/pets.rs"]
#[allow(dead_code)]
mod pets;

use gs_mtdt::{DetectorKind, Mtdt2dConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = args.get(1).map(String::as_str).unwrap_or("motion_hog");
    let max_frames: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(u64::MAX);
    let Some(dir) = pets::pets_dir() else { return };
    // One thread, as the targets are stated.
    let _ = opencv::core::set_num_threads(1);
    let detector = match kind {
        "classical" => DetectorKind::Classical,
        "external" => DetectorKind::External,
        "upper_body" => DetectorKind::UpperBody,
        "learned" => DetectorKind::Learned,
        "auto" => DetectorKind::Auto,
        _ => DetectorKind::MotionHog,
    };
    // MTDT_CFG: a (partial) Mtdt2dConfig as JSON, for ablations; it names its own detector.
    let cfg = match std::env::var("MTDT_CFG") {
        Ok(json) => serde_json::from_str(&json).expect("MTDT_CFG json"),
        Err(_) => Mtdt2dConfig {
            detector,
            ..Mtdt2dConfig::default()
        },
    };
    let r = pets::run(&dir, cfg, max_frames);
    // MTDT_OUT: also write the reported tracks (MOTChallenge rows) to this file.
    if let Ok(path) = std::env::var("MTDT_OUT") {
        let text: String = r
            .rows
            .iter()
            .map(|w| {
                format!(
                    "{},{},{:.2},{:.2},{:.2},{:.2},1,-1,-1,-1\n",
                    w.frame, w.id, w.bbox.x, w.bbox.y, w.bbox.w, w.bbox.h
                )
            })
            .collect();
        std::fs::write(&path, text).expect("write MTDT_OUT");
    }
    let m = &r.metrics;
    println!(
        "{{\"detector\":\"{kind}\",\"frames\":{},\"fps\":{:.1},\"cpu_fps\":{:.1},\"mota\":{:.4},\"motp\":{:.4},\"idf1\":{:.4},\"idp\":{:.4},\"idr\":{:.4},\"id_switches\":{},\"fp\":{},\"fn\":{},\"mt\":{},\"ml\":{}}}",
        r.frames,
        r.frames as f64 / r.seconds.max(1e-9),
        r.frames as f64 / r.cpu_seconds.max(1e-9),
        m.mota, m.motp, m.idf1, m.idp, m.idr, m.id_switches, m.false_positives, m.misses, m.mostly_tracked, m.mostly_lost
    );
}
