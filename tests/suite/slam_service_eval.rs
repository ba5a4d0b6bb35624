//! The service runs what `eval slam` measures: the first real cabinet keyframes replayed
//! through the real binary with PIPELINE_SLAM give, over REST, the trajectory `groundstation
//! eval slam` writes for the same frames, pose for pose (a replayed session maps each
//! keyframe before the next frame, as eval does).

use crate::e2e_support::*;
use gs_eval::readers::tum::parse_tum;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Frames used (keeps the debug run short).
const FRAMES: usize = 12;
/// The store keeps a keyframe's pose until the backend moves it by more than 0.1 mm or
/// 1e-4 rad (POSE_EPS in the SLAM stage), plus the TUM files' text precision.
const TOLERANCE: f64 = 2e-4;

fn cabinet() -> PathBuf {
    std::env::var("GS_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")))
        .join("tum-fr3-cabinet-keyframes")
}

/// The first `n` keyframes of `src` in the same layout (links, no copies).
fn first_frames(src: &Path, dst: &Path, n: usize) {
    for sub in ["raw_imgs", "depth_imgs"] {
        std::fs::create_dir_all(dst.join(sub)).expect("mkdir");
    }
    for i in 0..n {
        for (sub, suffix) in [("raw_imgs", "rgb_raw.jpg"), ("depth_imgs", "depth_raw.png")] {
            let name = format!("{i:04}_{suffix}");
            std::os::unix::fs::symlink(src.join(sub).join(&name), dst.join(sub).join(&name))
                .expect("link");
        }
    }
    let poses = std::fs::read_to_string(src.join("truth_cam_poses.txt")).expect("poses");
    let head: Vec<&str> = poses.lines().take(n).collect();
    std::fs::write(dst.join("truth_cam_poses.txt"), head.join("\n") + "\n").expect("write");
}

#[tokio::test]
async fn the_service_tracks_the_cabinet_exactly_as_eval_slam_does() {
    let data = cabinet();
    if !data.is_dir() {
        eprintln!("skipping: {} not found", data.display());
        return;
    }
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path().join("cabinet12");
    first_frames(&data, &dir, FRAMES);

    let out = tmp.path().join("eval");
    let status = Command::new(env!("CARGO_BIN_EXE_groundstation"))
        .args(["eval", "slam", "--dataset"])
        .arg(&dir)
        .arg("--out")
        .arg(&out)
        .status()
        .expect("run eval");
    assert!(status.success());
    let path = out.join("trajectory.tum");
    let eval = parse_tum(&std::fs::read_to_string(&path).expect("tum"), &path).expect("eval's TUM");
    assert_eq!(eval.len(), FRAMES, "eval tracked every frame");

    let db = databases("slam_service_eval")
        .await
        .into_iter()
        .next()
        .expect("sqlite");
    let srv = Server::start(&db.url, &[("GS_FINISH_WAIT_MS", "120000")]);
    let grpc = srv.grpc.clone();
    let replay = tokio::task::spawn_blocking(move || {
        Command::new(env!("CARGO_BIN_EXE_groundstation"))
            .arg("replay")
            .arg(&dir)
            .args(["--server", &grpc, "--fast", "--pipelines", "slam"])
            .env("RUST_LOG", "warn")
            .output()
            .expect("run replay")
    })
    .await
    .expect("join");
    let stdout = String::from_utf8_lossy(&replay.stdout);
    assert!(replay.status.success(), "replay failed: {stdout}");
    let id = stdout
        .lines()
        .find_map(|l| l.strip_prefix("session "))
        .and_then(|l| l.split_whitespace().next())
        .expect("a `session` line")
        .to_string();
    let text = reqwest::get(format!(
        "{}/api/v1/sessions/{id}/trajectory?format=tum",
        srv.http
    ))
    .await
    .expect("GET")
    .text()
    .await
    .expect("body");
    let served = parse_tum(&text, Path::new("served.tum")).expect("served TUM");
    assert_eq!(served.len(), FRAMES, "{text}");
    for (i, (a, b)) in eval.iter().zip(&served).enumerate() {
        let dt = (a.pose.translation.vector - b.pose.translation.vector).norm();
        let dq = a.pose.rotation.angle_to(&b.pose.rotation);
        assert!(
            dt < TOLERANCE && dq < TOLERANCE,
            "frame {i}: eval {:?} vs service {:?}",
            a.pose,
            b.pose
        );
    }
}
