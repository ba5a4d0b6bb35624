//! `groundstation bench slam`: renders the loop flight, times the frontend, runs the Open3D
//! peer on the same files when a Python with open3d is given (GS_TEST_OPEN3D_PYTHON), and says
//! so plainly when it cannot.

use std::process::Command;

/// Frames rendered (keeps the debug run short).
const FRAMES: usize = 10;

#[test]
fn bench_slam_times_the_frontend_and_reports_the_peer_or_why_not() {
    let python =
        std::env::var("GS_TEST_OPEN3D_PYTHON").unwrap_or_else(|_| "/nonexistent/python3".into());
    let out = Command::new(env!("CARGO_BIN_EXE_groundstation"))
        .args(["bench", "slam", "--frames", &FRAMES.to_string(), "--python"])
        .arg(&python)
        .output()
        .expect("run groundstation");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "bench slam failed: {stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let ours = &v["gs_slam"];
    assert_eq!(ours["frames"], FRAMES);
    assert_eq!(
        ours["lost"], 0,
        "the frontend lost frames of a smooth flight"
    );
    assert!(ours["keyframes"].as_u64().expect("keyframes") >= 1);
    assert!(ours["cpu_ms_per_frame"].as_f64().expect("cpu ms") > 0.0);
    // The first frames of the flight: the frontend alone stays within centimetres.
    let ate = ours["ate_rmse_frontend"].as_f64().expect("ate");
    assert!(ate < 0.05, "frontend ATE {ate}");
    // The service's way: the backend beside the frontend, keyframes under backpressure.
    let free = &v["gs_slam_free_running"];
    assert_eq!(free["frames"], FRAMES);
    assert_eq!(free["lost"], 0, "free-running lost frames");
    assert!(free["max_keyframes_waiting"].as_u64().expect("waiting") <= 8);
    assert_eq!(v["resolution"], "640x480");
    if v["open3d"].is_null() {
        assert!(stderr.contains("peer skipped"), "no reason given: {stderr}");
        assert!(v["peer_over_ours_cpu_time"].is_null());
    } else {
        assert_eq!(v["open3d"]["frames"], FRAMES);
        assert!(v["peer_over_ours_cpu_time"].as_f64().expect("ratio") > 0.0);
    }
}
