//! Runs the 2D pipeline over PETS09-S2L1 (shared data) and scores it with gs-eval.

use gs_core::Detection2D;
use gs_eval::readers::{read_mot, MotRow};
use gs_eval::{evaluate_mot_challenge, Mot2dConfig, MotMetrics};
use gs_mtdt::report::{TrackLog, DEFAULT_MAX_BRIDGED_GAP};
use gs_mtdt::{Mtdt2d, Mtdt2dConfig};
use opencv::core::Mat;
use opencv::prelude::*;
use opencv::videoio::VideoCapture;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

/// The PETS09-S2L1 folder, or `None` (with a note) when the shared data is absent.
pub fn pets_dir() -> Option<PathBuf> {
    let root = std::env::var("GS_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    let dir = root.join("pets09-s2l1");
    if dir.join("vtest.avi").exists() {
        Some(dir)
    } else {
        eprintln!("note: {} absent, skipping PETS09 evaluation", dir.display());
        None
    }
}

/// Result of one run.
pub struct Run {
    /// Metrics.
    pub metrics: MotMetrics,
    /// Frames processed.
    pub frames: u64,
    /// Seconds in the pipeline (decoding excluded).
    pub seconds: f64,
    /// CPU seconds this thread spent in the pipeline (less sensitive to a loaded machine).
    pub cpu_seconds: f64,
    /// Reported rows.
    pub rows: Vec<MotRow>,
}

/// Runs `cfg` over the first `max_frames` frames; scores against gt restricted to those frames.
pub fn run(dir: &std::path::Path, cfg: Mtdt2dConfig, max_frames: u64) -> Run {
    let gt: Vec<MotRow> = read_mot(&dir.join("gt/gt.txt")).expect("gt");
    let det: Vec<MotRow> = read_mot(&dir.join("det/det.txt")).expect("det");
    let mut det_by_frame: BTreeMap<i64, Vec<Detection2D>> = BTreeMap::new();
    for r in det {
        det_by_frame.entry(r.frame).or_default().push(Detection2D {
            bbox: r.bbox,
            score: r.confidence,
            source: "external".into(),
        });
    }
    let mut cap = VideoCapture::from_file(
        dir.join("vtest.avi").to_str().expect("path"),
        opencv::videoio::CAP_ANY,
    )
    .expect("open video");
    let mut mtdt = Mtdt2d::new(cfg).expect("pipeline");
    let mut log = TrackLog::new();
    let mut frame = Mat::default();
    let mut seq = 0u64;
    let mut seconds = 0.0;
    let mut cpu_seconds = 0.0;
    let none = Vec::new();
    let jpeg_quality: Option<i32> = std::env::var("MTDT_JPEG").ok().and_then(|s| s.parse().ok());
    while seq < max_frames && cap.read(&mut frame).expect("read") && !frame.empty() {
        seq += 1;
        let ext = det_by_frame.get(&(seq as i64)).unwrap_or(&none);
        // MTDT_JPEG=Q: round-trip each frame through JPEG quality Q first, as a video replayed
        // to the service arrives (for comparing offline and service runs).
        if let Some(q) = jpeg_quality {
            frame = jpeg_round_trip(&frame, q);
        }
        let t0 = Instant::now();
        let c0 = thread_cpu_ns();
        let out = mtdt.process_bgr(&frame, ext).expect("process");
        seconds += t0.elapsed().as_secs_f64();
        cpu_seconds += thread_cpu_ns().saturating_sub(c0) as f64 * 1e-9;
        log.push(seq, &out.tracks);
    }
    // MTDT_MAX_GAP: longest bridged gap of predicted states, for ablations.
    let max_gap = std::env::var("MTDT_MAX_GAP")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_MAX_BRIDGED_GAP);
    let rows: Vec<MotRow> = log
        .report(max_gap)
        .into_iter()
        .map(|s| MotRow {
            frame: s.seq as i64,
            id: s.id.0 as i64,
            bbox: s.bbox,
            confidence: 1.0,
            extra: [-1.0; 3],
        })
        .collect();
    let gt: Vec<MotRow> = gt.into_iter().filter(|r| r.frame as u64 <= seq).collect();
    let metrics = evaluate_mot_challenge(&gt, &rows, &Mot2dConfig::default()).expect("metrics");
    Run {
        metrics,
        frames: seq,
        seconds,
        cpu_seconds,
        rows,
    }
}

/// Nanoseconds this thread has run on a CPU (Linux schedstat; 0 where unavailable).
fn thread_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

/// `bgr` encoded as JPEG at `quality` and decoded again.
fn jpeg_round_trip(bgr: &Mat, quality: i32) -> Mat {
    use opencv::core::Vector;
    use opencv::imgcodecs;
    let params = Vector::from_slice(&[imgcodecs::IMWRITE_JPEG_QUALITY, quality]);
    let mut buf = Vector::<u8>::new();
    imgcodecs::imencode(".jpg", bgr, &mut buf, &params).expect("jpeg encode");
    imgcodecs::imdecode(&buf, imgcodecs::IMREAD_COLOR).expect("jpeg decode")
}
