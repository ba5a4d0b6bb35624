//! `groundstation eval slam` on the first cabinet keyframes: files written, ATE small.

use std::path::PathBuf;
use std::process::Command;

/// Frames used (keeps the debug run short).
const FRAMES: usize = 15;

fn cabinet() -> PathBuf {
    std::env::var("GS_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")))
        .join("tum-fr3-cabinet-keyframes")
}

#[test]
fn eval_slam_writes_metrics_trajectory_plot_and_map() {
    let data = cabinet();
    if !data.is_dir() {
        eprintln!("skipping: {} not found", data.display());
        return;
    }
    let out = std::env::temp_dir().join(format!("gs-eval-slam-{}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_groundstation"))
        .args(["eval", "slam", "--dataset"])
        .arg(&data)
        .arg("--out")
        .arg(&out)
        .args(["--max-frames", &FRAMES.to_string()])
        .status()
        .expect("run groundstation");
    assert!(status.success());
    let text = std::fs::read_to_string(out.join("metrics.json")).expect("metrics.json");
    let m: serde_json::Value = serde_json::from_str(&text).expect("json");
    assert_eq!(m["matched_poses"], FRAMES);
    assert_eq!(m["failed_frames"], 0);
    let ate = m["ate_rmse"].as_f64().expect("ate");
    assert!(ate < 0.05, "ATE {ate}");
    assert!(m["frontend_ms_per_frame"].as_f64().expect("ms") > 0.0);
    let tum = std::fs::read_to_string(out.join("trajectory.tum")).expect("trajectory.tum");
    assert_eq!(tum.lines().filter(|l| !l.starts_with('#')).count(), FRAMES);
    let ply = std::fs::read_to_string(out.join("map.ply")).expect("map.ply");
    assert!(ply.starts_with("ply"));
    let png = std::fs::read(out.join("trajectory_topdown.png")).expect("plot");
    assert!(png.starts_with(b"\x89PNG"));
    let _ = std::fs::remove_dir_all(&out);
}
