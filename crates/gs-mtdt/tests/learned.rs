//! The learned person detector with the real model (fetched by `bash scripts/models.sh` into
//! models/, or env GS_MODELS_DIR): it loads, finds the people of a PETS09-S2L1 frame where the
//! ground truth has them and nothing in an empty frame, and the 2D pipeline on it tracks the
//! PETS09 slice; a missing or corrupt model is refused with the file's name. The model is
//! required (the test fails with the fetch command when it is absent); PETS09 is shared data,
//! skipped with a note when absent.

mod support;

use gs_core::BBox;
use gs_eval::readers::read_mot;
use gs_mtdt::learned::{LearnedConfig, LearnedPeople, FETCH_COMMAND, MODEL_FILE};
use gs_mtdt::{flow, hog, learned, DetectorKind, Mtdt2d, Mtdt2dConfig, MtdtError};
use opencv::core::{Mat, Rect, Scalar, CV_8UC3};
use opencv::prelude::*;
use opencv::videoio::{VideoCapture, CAP_ANY};
use std::path::PathBuf;
use support::pets;

/// Frames of the PETS09 slice tracked with the learned detector.
const FRAMES: u64 = 150;
/// Floors on the slice (measured MOTA 0.299, IDF1 0.489 with the defaults, detector every 3rd
/// frame, 2026-12-17; 0.275 / 0.485 on every frame: the 300x300 input loses PETS09's small
/// people; the motion + HOG default scores 0.709 / 0.782).
const MOTA_FLOOR: f64 = 0.2;
/// See [`MOTA_FLOOR`].
const IDF1_FLOOR: f64 = 0.4;

fn model_path() -> PathBuf {
    std::env::var_os("GS_MODELS_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models"))
        .join(MODEL_FILE)
}

fn config() -> LearnedConfig {
    LearnedConfig {
        model: model_path(),
        ..LearnedConfig::default()
    }
}

fn load() -> LearnedPeople {
    LearnedPeople::new(config()).unwrap_or_else(|e| panic!("{e} (run `{FETCH_COMMAND}` first)"))
}

#[test]
fn the_model_loads_and_sees_no_one_in_an_empty_frame() {
    let mut det = load();
    let grey = Mat::new_rows_cols_with_default(480, 640, CV_8UC3, Scalar::all(128.0)).expect("mat");
    assert!(det.detect(&grey).expect("detect").is_empty());
    assert!(
        det.detect(&Mat::default()).is_err(),
        "an empty Mat is refused"
    );
}

#[test]
fn the_model_finds_the_people_of_a_pets09_frame() {
    let Some(dir) = pets::pets_dir() else { return };
    let mut det = load();
    let mut cap = VideoCapture::from_file(dir.join("vtest.avi").to_str().expect("utf-8"), CAP_ANY)
        .expect("open");
    let mut frame = Mat::default();
    assert!(cap.read(&mut frame).expect("read"));
    let gt: Vec<BBox> = read_mot(&dir.join("gt/gt.txt"))
        .expect("gt")
        .into_iter()
        .filter(|r| r.frame == 1)
        .map(|r| r.bbox)
        .collect();
    let found = det.detect(&frame).expect("detect");
    let matched = gt
        .iter()
        .filter(|g| found.iter().any(|d| d.bbox.iou(g) >= 0.5))
        .count();
    eprintln!(
        "frame 1: {} ground-truth people, {} found, {matched} matched",
        gt.len(),
        found.len()
    );
    assert!(gt.len() >= 3);
    assert!(matched >= 2, "{found:?}");
    assert!(found.len() <= gt.len() + 1, "{found:?}");
}

#[test]
fn a_missing_or_corrupt_model_is_refused_by_name() {
    let dir = tempfile::tempdir().expect("tempdir");
    let missing = dir.path().join(MODEL_FILE);
    let cfg = Mtdt2dConfig {
        learned: LearnedConfig {
            model: missing.clone(),
            ..LearnedConfig::default()
        },
        ..Mtdt2dConfig::learned()
    };
    match Mtdt2d::new(cfg.clone()) {
        Err(MtdtError::Model { path, reason, .. }) => {
            assert_eq!(path, missing);
            assert_eq!(reason, "missing");
        }
        other => panic!("expected a model error, got {:?}", other.err()),
    }
    // The real model with its last byte flipped.
    let mut bytes = std::fs::read(model_path())
        .unwrap_or_else(|e| panic!("{}: {e} (run `{FETCH_COMMAND}`)", model_path().display()));
    if let Some(b) = bytes.last_mut() {
        *b ^= 0xff;
    }
    std::fs::write(&missing, &bytes).expect("write");
    let msg = Mtdt2d::new(cfg).err().expect("refused").to_string();
    assert!(msg.contains("corrupt") && msg.contains(MODEL_FILE), "{msg}");
}

#[test]
fn the_learned_pipeline_tracks_the_pets09_slice() {
    let Some(dir) = pets::pets_dir() else { return };
    let cfg = Mtdt2dConfig {
        learned: config(),
        ..Mtdt2dConfig::learned()
    };
    assert_eq!(cfg.detector, DetectorKind::Learned);
    let run = pets::run(&dir, cfg, FRAMES);
    eprintln!(
        "learned: MOTA {:.3} IDF1 {:.3} ({} rows, {:.1} ms/frame CPU)",
        run.metrics.mota,
        run.metrics.idf1,
        run.rows.len(),
        run.cpu_seconds * 1e3 / run.frames as f64
    );
    assert_eq!(run.frames, FRAMES);
    assert!(run.metrics.mota >= MOTA_FLOOR, "{:?}", run.metrics);
    assert!(run.metrics.idf1 >= IDF1_FLOOR, "{:?}", run.metrics);
}

#[test]
fn the_committed_text_graph_is_what_the_generator_writes() {
    let python = "/usr/bin/python3";
    let has_cv2 = std::process::Command::new(python)
        .args(["-c", "import cv2"])
        .status()
        .is_ok_and(|s| s.success());
    if !has_cv2 {
        eprintln!("note: {python} without cv2 (apt-get install python3-opencv), skipped");
        return;
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("graph.pbtxt");
    let status = std::process::Command::new(python)
        .arg(root.join("../../scripts/ssd_text_graph.py"))
        .arg(model_path())
        .arg(&out)
        .status()
        .expect("run the generator");
    assert!(status.success());
    let written = std::fs::read_to_string(&out).expect("generated");
    let committed = std::fs::read_to_string(root.join("graphs/ssdlite_mobilenet_v2_person.pbtxt"))
        .expect("committed");
    assert!(
        written == committed,
        "regenerate graphs/ with scripts/ssd_text_graph.py"
    );
}

#[test]
fn between_detector_frames_the_tracks_are_followed_by_flow() {
    let Some(dir) = pets::pets_dir() else { return };
    let cfg = Mtdt2dConfig {
        learned: config(),
        learned_every: 3,
        ..Mtdt2dConfig::learned()
    };
    let mut m = Mtdt2d::new(cfg).expect("pipeline");
    let mut cap = VideoCapture::from_file(dir.join("vtest.avi").to_str().expect("utf-8"), CAP_ANY)
        .expect("open");
    let mut frame = Mat::default();
    let mut by_frame = Vec::new();
    for _ in 0..7 {
        assert!(cap.read(&mut frame).expect("read"));
        by_frame.push(m.process_bgr(&frame, &[]).expect("process").detections);
    }
    for (i, dets) in by_frame.iter().enumerate() {
        let want = if i % 3 == 0 {
            learned::SOURCE
        } else {
            flow::SOURCE
        };
        assert!(!dets.is_empty(), "frame {}: people are there", i + 1);
        assert!(
            dets.iter().all(|d| d.source == want),
            "frame {}: {dets:?}",
            i + 1
        );
    }
    // Followed boxes land where the detector finds the people again (frame 3 -> 4).
    let (followed, detected) = (&by_frame[2], &by_frame[3]);
    let close = followed
        .iter()
        .filter(|f| detected.iter().any(|d| d.bbox.iou(&f.bbox) >= 0.5))
        .count();
    assert!(close * 2 >= followed.len(), "{followed:?} vs {detected:?}");
}

#[test]
fn auto_uses_motion_and_hog_while_the_camera_is_still_and_the_learned_detector_while_it_pans() {
    let Some(dir) = pets::pets_dir() else { return };
    let cfg = Mtdt2dConfig {
        learned: config(),
        ..Mtdt2dConfig::auto()
    };
    let window = cfg.camera_motion.window;
    let mut m = Mtdt2d::new(cfg).expect("pipeline");
    let mut cap = VideoCapture::from_file(dir.join("vtest.avi").to_str().expect("utf-8"), CAP_ANY)
        .expect("open");
    let (still_frames, pan_px) = (30, 4);
    let mut frame = Mat::default();
    let mut sources: Vec<Vec<String>> = Vec::new();
    for i in 0..60 {
        assert!(cap.read(&mut frame).expect("read"));
        // A 640x480 view of the mast camera: still, then panning right.
        let x = if i < still_frames {
            0
        } else {
            pan_px * (i - still_frames)
        };
        let view = Mat::roi(&frame, Rect::new(x, 0, 640, 480))
            .expect("view")
            .try_clone()
            .expect("copy");
        let out = m.process_bgr(&view, &[]).expect("process");
        sources.push(out.detections.into_iter().map(|d| d.source).collect());
    }
    let learned_or_flow = |v: &[Vec<String>]| {
        v.iter()
            .flatten()
            .all(|s| s == learned::SOURCE || s == flow::SOURCE)
            && v.iter().any(|d| !d.is_empty())
    };
    let s = still_frames as usize;
    // Until a window of frames showed the camera at rest: the learned detector.
    assert!(learned_or_flow(&sources[..window]), "{sources:?}");
    // At rest: motion + HOG (the frame after the window, a fresh background model).
    let rest = &sources[window + 2..s];
    assert!(
        rest.iter().flatten().all(|d| d == hog::SOURCE),
        "{sources:?}"
    );
    assert!(rest.iter().any(|d| !d.is_empty()), "{sources:?}");
    // Panning from the first moved frame (x = 0 in frame `s` still) on: the learned detector.
    assert!(learned_or_flow(&sources[s + 1..]), "{sources:?}");
}
