//! A video file as a drone, end to end: the first frames of PETS09-S2L1 (vtest.avi) are
//! replayed through the running service with the real `groundstation replay --video` while an
//! operator listens on the session's SSE events; tracks.csv is read back over REST, checked for
//! MOTChallenge format and seq numbering, and scored against gt.txt with gs-eval.
//!
//! Data: env GS_SHARED_DATA, else ../shared/data from the repository; skipped with a note when
//! the video is absent.

use crate::e2e_support::{databases, Server};
use futures::StreamExt;
use groundstation::pipeline::PipelineKind;
use groundstation::proto;
use gs_eval::readers::{parse_mot, read_mot, MotRow};
use gs_eval::{evaluate_mot_challenge, Mot2dConfig};
use opencv::core::{Mat, Size};
use opencv::prelude::*;
use opencv::videoio::{VideoCapture, VideoWriter, CAP_ANY};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Frames of the clip: 40 train the background model, the rest are tracked.
const CLIP_FRAMES: usize = 150;
/// PETS09-S2L1's frame rate.
const CLIP_FPS: f64 = 7.0;
/// Lower bounds for the default stage on this clip (measured MOTA 0.606, IDF1 0.726 on
/// 2026-12-14 22:55 UTC: the first 40 frames train the background and tracks are stored from
/// their 9th sighting, so misses dominate; the margin absorbs small algorithm changes, while
/// the classical blob pipeline scores below zero and a broken stage near it).
const MIN_MOTA: f64 = 0.50;
const MIN_IDF1: f64 = 0.60;
/// Generous bound on the whole replay (a hang guard, not a timing target).
const REPLAY_TIMEOUT: Duration = Duration::from_secs(600);

pub(crate) fn shared_data() -> PathBuf {
    std::env::var_os("GS_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data"))
}

/// Writes the first `n` frames of `src` as an MJPEG AVI; returns the frame size.
pub(crate) fn write_clip(src: &Path, dst: &Path, n: usize) -> (u32, u32) {
    let mut cap = VideoCapture::from_file(src.to_str().expect("utf-8"), CAP_ANY).expect("open");
    assert!(
        cap.is_opened().expect("opened"),
        "OpenCV cannot read {src:?}"
    );
    let mut frames = Vec::new();
    let mut f = Mat::default();
    while frames.len() < n && cap.read(&mut f).expect("read") && !f.empty() {
        frames.push(f.try_clone().expect("clone"));
    }
    assert_eq!(frames.len(), n, "the video has at least {n} frames");
    let (w, h) = (frames[0].cols(), frames[0].rows());
    let fourcc = VideoWriter::fourcc('M', 'J', 'P', 'G').expect("fourcc");
    let mut out = VideoWriter::new(
        dst.to_str().expect("utf-8"),
        fourcc,
        CLIP_FPS,
        Size::new(w, h),
        true,
    )
    .expect("writer");
    for f in &frames {
        out.write(f).expect("write");
    }
    drop(out);
    (w as u32, h as u32)
}

/// One parsed SSE message: its `event:` name and its `data:` JSON.
fn parse_sse(body: &str) -> Vec<(String, serde_json::Value)> {
    body.split("\n\n")
        .filter_map(|block| {
            let mut name = None;
            let mut data = String::new();
            for line in block.lines() {
                if let Some(v) = line.strip_prefix("event:") {
                    name = Some(v.trim().to_string());
                } else if let Some(v) = line.strip_prefix("data:") {
                    data.push_str(v.trim_start());
                }
            }
            Some((name?, serde_json::from_str(&data).ok()?))
        })
        .collect()
}

/// Reads the session's SSE stream until the "session" (closed) event.
async fn listen(url: String) -> Vec<(String, serde_json::Value)> {
    let r = reqwest::get(url).await.expect("subscribe");
    assert!(r.status().is_success(), "events: {}", r.status());
    let mut body = String::new();
    let mut stream = r.bytes_stream();
    while let Some(chunk) = stream.next().await {
        body.push_str(&String::from_utf8_lossy(&chunk.expect("chunk")));
        if body.contains("event: session") && body.ends_with("\n\n") {
            break;
        }
    }
    parse_sse(&body)
}

async fn replay_clip(db: &str, clip: &Path, (w, h): (u32, u32), gt: &[MotRow]) {
    let server = Server::start(db, &[]);
    let mut c = server.client().await;
    let open = proto::OpenSessionRequest {
        drone_id: "pets09".into(),
        intrinsics: Some(proto::CameraIntrinsics {
            fx: 665.0,
            fy: 665.0,
            cx: f64::from(w) / 2.0,
            cy: f64::from(h) / 2.0,
            width: w,
            height: h,
            distortion: vec![],
        }),
        frame_rate: CLIP_FPS as f32,
        pipelines: vec![PipelineKind::Mtdt2d.to_proto() as i32],
        wait_for_perception: Some(true),
        ..Default::default()
    };
    let id = c
        .open_session(open)
        .await
        .expect("open")
        .into_inner()
        .session_id;
    let events_url = format!("{}/api/v1/sessions/{id}/events", server.http);
    let listener = tokio::spawn(listen(events_url));
    // The subscription is live once the server answered the GET; give it that moment.
    tokio::time::sleep(Duration::from_millis(500)).await;

    let bin = env!("CARGO_BIN_EXE_groundstation");
    let (server_url, clip) = (server.grpc.clone(), clip.to_path_buf());
    let id2 = id.clone();
    let out = tokio::task::spawn_blocking(move || {
        std::process::Command::new(bin)
            .args(["replay", "--video"])
            .arg(&clip)
            .args(["--server", &server_url, "--fast", "--resume", &id2])
            .env("RUST_LOG", "warn")
            .output()
            .expect("run replay")
    })
    .await
    .expect("join");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "replay failed: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains(&format!("session {id}")), "{stdout}");
    assert!(
        stdout.contains(&format!("stored {CLIP_FRAMES} ")),
        "{stdout}"
    );

    // Seq numbering: the first frame is 1, so seq = MOTChallenge frame number.
    let seqs = server.frame_seqs(&id).await;
    assert_eq!(seqs, (1..=CLIP_FRAMES as u64).collect::<Vec<_>>());

    let csv = reqwest::get(format!("{}/api/v1/sessions/{id}/tracks.csv", server.http))
        .await
        .expect("GET tracks.csv")
        .text()
        .await
        .expect("body");
    for line in csv.lines() {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 10, "MOTChallenge has 10 columns: {line}");
        let frame: u64 = f[0].parse().expect("integer frame");
        assert!((1..=CLIP_FRAMES as u64).contains(&frame), "{line}");
        assert!(f[1].parse::<u64>().expect("integer id") > 0, "{line}");
        let wh: Vec<f64> = f[4..6].iter().map(|v| v.parse().expect("size")).collect();
        assert!(wh.iter().all(|v| *v > 0.0), "{line}");
        assert_eq!(&f[7..], ["-1", "-1", "-1"], "{line}");
    }
    let res = parse_mot(&csv, Path::new("tracks.csv")).expect("tracks.csv parses");
    assert!(!res.is_empty(), "people walk in the clip: tracks expected");
    let m = evaluate_mot_challenge(gt, &res, &Mot2dConfig::default()).expect("metrics");
    println!(
        "e2e_video {CLIP_FRAMES} frames: MOTA {:.3} IDF1 {:.3} MOTP {:.3} FP {} FN {} IDSW {}",
        m.mota, m.idf1, m.motp, m.false_positives, m.misses, m.id_switches
    );
    assert!(m.mota >= MIN_MOTA, "MOTA {:.3} < {MIN_MOTA}", m.mota);
    assert!(m.idf1 >= MIN_IDF1, "IDF1 {:.3} < {MIN_IDF1}", m.idf1);

    // The operator saw it live: one frame event per stored frame, in order, and a "created"
    // track event for every track in tracks.csv, on the frame its stored states start.
    let events = tokio::time::timeout(REPLAY_TIMEOUT, listener)
        .await
        .expect("the session's closed event arrives")
        .expect("listener");
    assert!(events
        .iter()
        .all(|(_, e)| e["session_id"] == serde_json::json!(id)));
    let frame_seqs: Vec<u64> = events
        .iter()
        .filter(|(k, _)| k == "frame")
        .map(|(_, e)| e["payload"]["seq"].as_u64().expect("seq"))
        .collect();
    assert_eq!(frame_seqs, seqs, "one frame event per stored frame");
    let mut first_frame: BTreeMap<i64, i64> = BTreeMap::new();
    for r in &res {
        let e = first_frame.entry(r.id).or_insert(r.frame);
        *e = (*e).min(r.frame);
    }
    let created: BTreeMap<i64, i64> = events
        .iter()
        .filter(|(k, e)| k == "track" && e["payload"]["change"] == "created")
        .map(|(_, e)| {
            let p = &e["payload"];
            assert_eq!(p["kind"], "2d");
            assert!(p["bbox"]["w"].as_f64().expect("box") > 0.0, "{p}");
            (
                p["track_id"].as_i64().expect("id"),
                p["seq"].as_i64().expect("seq"),
            )
        })
        .collect();
    assert!(!created.is_empty(), "track.created events for real tracks");
    // Events are live: `created` comes on the confirming frame, once the track was seen in more
    // than `min_visible_count` frames; the stored states were back-filled from its first frame.
    let min_visible = i64::from(gs_mtdt::Mtdt2dConfig::default().tracker.min_visible_count);
    assert_eq!(
        created.keys().collect::<Vec<_>>(),
        first_frame.keys().collect::<Vec<_>>(),
        "a created event for each stored track"
    );
    for (id, at) in &created {
        let first = first_frame[id];
        assert!(
            *at >= first + min_visible,
            "track {id}: created at {at}, stored from {first}"
        );
    }
    assert!(events.iter().any(|(k, e)| k == "session"
        && e["payload"]["status"] == "closed"
        && e["payload"]["frames_stored"] == CLIP_FRAMES as u64));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn replayed_pets09_clip_is_tracked_served_as_csv_and_streamed_live() {
    let base = shared_data().join("pets09-s2l1");
    let video = base.join("vtest.avi");
    if !video.exists() {
        println!("note: {} absent, e2e_video skipped", video.display());
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = dir.path().join("clip.avi");
    let size = write_clip(&video, &clip, CLIP_FRAMES);
    let gt: Vec<MotRow> = read_mot(&base.join("gt/gt.txt"))
        .expect("gt.txt")
        .into_iter()
        .filter(|r| r.frame <= CLIP_FRAMES as i64)
        .collect();
    assert!(!gt.is_empty());
    for db in databases("e2e_video").await {
        println!("backend {}", db.backend);
        replay_clip(&db.url, &clip, size, &gt).await;
    }
}

/// Python with OpenCV and SciPy for the benchmark peer (Debian's, where apt installs them).
const PEER_PYTHON: &str = "/usr/bin/python3";
/// Frames of the synthetic clip for the peer.
const SYNTH_FRAMES: i64 = 80;

/// Two people as solid boxes walking across a static noisy floor: (frame, id, box).
fn synthetic_truth() -> Vec<MotRow> {
    let mut rows = Vec::new();
    for f in 1..=SYNTH_FRAMES {
        let x = f as f64 * 3.0;
        for (id, left, top) in [(1, 20.0 + x, 30.0), (2, 280.0 - x, 150.0)] {
            rows.push(MotRow {
                frame: f,
                id,
                bbox: gs_core::BBox::new(left, top, 30.0, 70.0),
                confidence: 1.0,
                extra: [-1.0; 3],
            });
        }
    }
    rows
}

fn write_synthetic_clip(path: &Path, truth: &[MotRow]) {
    use opencv::core::{Rect, Scalar, CV_8UC3};
    let (w, h) = (320, 240);
    let fourcc = VideoWriter::fourcc('M', 'J', 'P', 'G').expect("fourcc");
    let mut out = VideoWriter::new(
        path.to_str().expect("utf-8"),
        fourcc,
        10.0,
        Size::new(w, h),
        true,
    )
    .expect("writer");
    for f in 1..=SYNTH_FRAMES {
        let mut img =
            Mat::new_rows_cols_with_default(h, w, CV_8UC3, Scalar::all(90.0)).expect("mat");
        for r in truth.iter().filter(|r| r.frame == f) {
            let b = r.bbox;
            let rect = Rect::new(b.x as i32, b.y as i32, b.w as i32, b.h as i32);
            let c = Scalar::new(40.0 + 150.0 * (r.id - 1) as f64, 60.0, 210.0, 0.0);
            opencv::imgproc::rectangle(&mut img, rect, c, -1, opencv::imgproc::LINE_8, 0)
                .expect("draw");
        }
        out.write(&img).expect("write");
    }
}

/// The OpenCV-Python peer of `bench mtdt2d` is a working tracker, not just a timer: on a clip
/// with known truth it reports both people with MOTChallenge rows and a JSON summary.
#[test]
fn python_classical_peer_tracks_a_synthetic_clip() {
    let ok = std::process::Command::new(PEER_PYTHON)
        .args(["-c", "import cv2, scipy"])
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        println!("note: {PEER_PYTHON} lacks cv2/scipy (apt-get install python3-opencv python3-scipy); peer test skipped");
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let truth = synthetic_truth();
    let clip = dir.path().join("people.avi");
    write_synthetic_clip(&clip, &truth);
    let tracks = dir.path().join("tracks.txt");
    let peer = Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/peers/mtdt2d_classical.py");
    let out = std::process::Command::new(PEER_PYTHON)
        .arg(&peer)
        .arg("--video")
        .arg(&clip)
        .arg("--out")
        .arg(&tracks)
        .output()
        .expect("run peer");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON summary");
    assert_eq!(summary["frames"], SYNTH_FRAMES);
    assert!(summary["fps"].as_f64().expect("fps") > 0.0);
    let rows = read_mot(&tracks).expect("MOTChallenge tracks");
    let m = evaluate_mot_challenge(&truth, &rows, &Mot2dConfig::default()).expect("metrics");
    println!(
        "peer on the synthetic clip: MOTA {:.3} IDF1 {:.3} IDSW {}",
        m.mota, m.idf1, m.id_switches
    );
    // Measured MOTA 0.562, IDF1 0.798, no switch: the misses are the thesis's reporting delay
    // (a track is reported from its 9th sighting, not retroactively) and blob boxes that MOG2
    // trims at the trailing edge.
    assert!(m.mota > 0.45, "MOTA {:.3}", m.mota);
    assert!(m.idf1 > 0.7, "IDF1 {:.3}", m.idf1);
    assert_eq!(m.id_switches, 0);
}

/// `groundstation bench mtdt2d` runs every part in one run and reports them as JSON: on the
/// synthetic clip, with its truth as det.txt, tracking alone must recover both identities.
#[test]
fn bench_mtdt2d_reports_every_run_with_metrics() {
    let dir = tempfile::tempdir().expect("tempdir");
    let truth = synthetic_truth();
    let clip = dir.path().join("people.avi");
    write_synthetic_clip(&clip, &truth);
    let gt = dir.path().join("gt.txt");
    std::fs::write(&gt, gs_eval::readers::format_mot(&truth)).expect("gt");
    let det: Vec<MotRow> = truth.iter().map(|r| MotRow { id: -1, ..*r }).collect();
    let det_path = dir.path().join("det.txt");
    std::fs::write(&det_path, gs_eval::readers::format_mot(&det)).expect("det");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_groundstation"))
        .args(["bench", "mtdt2d", "--video"])
        .arg(&clip)
        .arg("--gt")
        .arg(&gt)
        .arg("--detections")
        .arg(&det_path)
        .args(["--repetitions", "3", "--python", PEER_PYTHON])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run bench");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = &stdout[stdout.find("\n{").expect("JSON after the table") + 1..];
    let v: serde_json::Value = serde_json::from_str(json).expect("JSON");
    let runs = v["runs"].as_array().expect("runs");
    let names: Vec<&str> = runs
        .iter()
        .map(|r| r["name"].as_str().expect("name"))
        .collect();
    assert!(names.contains(&"rust classical motion path"), "{names:?}");
    assert!(names.contains(&"rust 2D stage (person cues)"), "{names:?}");
    let assoc = runs
        .iter()
        .find(|r| r["name"] == "rust tracking alone on det.txt")
        .expect("tracking-alone run");
    assert_eq!(assoc["frames"], 3 * SYNTH_FRAMES);
    assert!(
        assoc["metrics"]["mota"].as_f64().expect("mota") > 0.85,
        "{assoc}"
    );
    assert_eq!(assoc["metrics"]["id_switches"], 0, "{assoc}");
    for r in runs {
        assert!(r["fps"].as_f64().expect("fps") > 0.0, "{r}");
        assert!(r["metrics"]["frames"].as_i64().expect("scored") > 0, "{r}");
    }
    assert!(v["targets"]["stage_fps"]["measured"].as_f64().is_some());
}
