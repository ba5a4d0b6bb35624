//! The learned 2D detector through the real binary: the first PETS09-S2L1 frames replayed with
//! `replay --video --detector-2d learned`, tracks.csv read back over REST and scored against
//! gt.txt; and the same session on a server whose models folder is empty, which falls back to
//! motion + HOG (a warning in its log) instead of failing the stage.
//!
//! Data: PETS09 from GS_SHARED_DATA (skipped with a note when absent); the model from
//! models/ (`bash scripts/models.sh`), required.

use crate::e2e_support::Server;
use crate::e2e_video::{shared_data, write_clip};
use gs_eval::readers::{parse_mot, read_mot, MotRow};
use gs_eval::{evaluate_mot_challenge, Mot2dConfig};
use gs_mtdt::learned::MODEL_FILE;
use std::path::{Path, PathBuf};

/// Frames of the clip (the learned detector needs no background training frames).
const CLIP_FRAMES: usize = 60;
/// Floors of the learned stage on the clip (measured MOTA 0.435, IDF1 0.517 on 2026-12-17
/// 10:03 UTC with the detector on every 3rd frame, 0.413 / 0.564 on every frame; the margin
/// absorbs small changes, a broken detector scores near zero).
const MIN_MOTA: f64 = 0.30;
/// See [`MIN_MOTA`].
const MIN_IDF1: f64 = 0.45;

pub(crate) fn models_dir() -> PathBuf {
    std::env::var_os("GS_MODELS_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("models"))
}

/// Replays `clip` into a fresh server with `models` as its models folder; returns the
/// session JSON and tracks.csv.
async fn replay(clip: &Path, models: &Path) -> (serde_json::Value, String) {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = format!("sqlite://{}/gs.db", dir.path().display());
    let models = models.to_str().expect("utf-8");
    let server = Server::start(&db, &[("GS_MODELS_DIR", models)]);
    let id = replay_into(&server, clip, "learned").await;
    let session = server.session(&id).await;
    let csv = reqwest::get(format!("{}/api/v1/sessions/{id}/tracks.csv", server.http))
        .await
        .expect("GET tracks.csv")
        .text()
        .await
        .expect("body");
    (session, csv)
}

/// Replays `clip` into `server` with the 2D pipeline and `detector`; returns the session id.
pub(crate) async fn replay_into(server: &Server, clip: &Path, detector: &str) -> String {
    let bin = env!("CARGO_BIN_EXE_groundstation");
    let (url, clip) = (server.grpc.clone(), clip.to_path_buf());
    let detector = detector.to_string();
    let out = tokio::task::spawn_blocking(move || {
        std::process::Command::new(bin)
            .args(["replay", "--video"])
            .arg(&clip)
            .args(["--server", &url, "--fast", "--pipelines", "mtdt2d"])
            .args(["--detector-2d", &detector])
            .env("RUST_LOG", "warn")
            .output()
            .expect("run replay")
    })
    .await
    .expect("join");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "replay failed: {stdout}");
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("session "))
        .expect("a session line")
        .trim()
        .to_string()
}

pub(crate) fn clip_and_gt(dir: &Path) -> Option<(PathBuf, Vec<MotRow>)> {
    let base = shared_data().join("pets09-s2l1");
    let video = base.join("vtest.avi");
    if !video.exists() {
        println!("note: {} absent, e2e_learned skipped", video.display());
        return None;
    }
    let clip = dir.join("clip.avi");
    write_clip(&video, &clip, CLIP_FRAMES);
    let gt = read_mot(&base.join("gt/gt.txt"))
        .expect("gt.txt")
        .into_iter()
        .filter(|r| r.frame <= CLIP_FRAMES as i64)
        .collect();
    Some((clip, gt))
}

pub(crate) fn processed(session: &serde_json::Value) -> u64 {
    session["frames_processed"]["mtdt2d"].as_u64().unwrap_or(0)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_learned_session_tracks_pets09_over_rest() {
    let dir = tempfile::tempdir().expect("tempdir");
    let Some((clip, gt)) = clip_and_gt(dir.path()) else {
        return;
    };
    let models = models_dir();
    assert!(
        models.join(MODEL_FILE).is_file(),
        "{} missing: run `bash scripts/models.sh`",
        models.join(MODEL_FILE).display()
    );
    let (session, csv) = replay(&clip, &models).await;
    assert_eq!(session["detector_2d"], "learned", "{session}");
    assert_eq!(processed(&session), CLIP_FRAMES as u64, "{session}");
    let rows = parse_mot(&csv, Path::new("tracks.csv")).expect("tracks.csv parses");
    let m = evaluate_mot_challenge(&gt, &rows, &Mot2dConfig::default()).expect("metrics");
    println!(
        "e2e_learned {CLIP_FRAMES} frames: MOTA {:.3} IDF1 {:.3} MOTP {:.3} FP {} FN {} IDSW {}",
        m.mota, m.idf1, m.motp, m.false_positives, m.misses, m.id_switches
    );
    assert!(m.mota >= MIN_MOTA, "MOTA {:.3} < {MIN_MOTA}", m.mota);
    assert!(m.idf1 >= MIN_IDF1, "IDF1 {:.3} < {MIN_IDF1}", m.idf1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_its_model_a_learned_session_falls_back_and_keeps_running() {
    let dir = tempfile::tempdir().expect("tempdir");
    let Some((clip, _)) = clip_and_gt(dir.path()) else {
        return;
    };
    let empty = tempfile::tempdir().expect("empty models folder");
    let (session, csv) = replay(&clip, empty.path()).await;
    assert_eq!(processed(&session), CLIP_FRAMES as u64, "{session}");
    let failed = &session["failed_stages"];
    assert!(
        failed.as_object().is_none_or(|m| m.is_empty()),
        "no stage failed: {failed}"
    );
    parse_mot(&csv, Path::new("tracks.csv")).expect("tracks.csv parses");
}
