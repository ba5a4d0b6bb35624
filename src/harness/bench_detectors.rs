//! The person detectors of `bench mtdt2d` compared frame by frame, without tracking: the
//! learned detector (gs-mtdt's SSDLite through OpenCV dnn), the same model in OpenCV-Python
//! (bench/peers/learned_detector.py) and OpenCV's HOG people detector over the whole frame.
//! Each is timed on one thread (decoding outside the clock) and, with ground truth, scored
//! by recall and precision at IoU 0.5.

use crate::harness::bench_mtdt2d::thread_cpu_seconds;
use anyhow::Context;
use gs_core::BBox;
use gs_eval::readers::{read_mot, MotRow};
use gs_mtdt::hog::shrink_window;
use gs_mtdt::learned::{LearnedConfig, LearnedPeople, MODEL_FILE};
use opencv::core::{Mat, Rect, Size, Vector};
use opencv::objdetect::HOGDescriptor;
use opencv::prelude::*;
use opencv::videoio::{VideoCapture, CAP_ANY};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Overlap at which a detection matches a ground-truth person.
pub const MATCH_IOU: f64 = 0.5;
/// HOG over the whole frame: window stride, pyramid step and SVM threshold (OpenCV's
/// people-detector sample values).
const HOG_STRIDE: i32 = 8;
const HOG_SCALE: f64 = 1.05;
const HOG_HIT_THRESHOLD: f64 = 0.0;
const HOG_GROUP_THRESHOLD: f64 = 2.0;
/// The peer script and the text graph, relative to the repository.
const PEER: &str = "bench/peers/learned_detector.py";
const GRAPH: &str = "crates/gs-mtdt/graphs/ssdlite_mobilenet_v2_person.pbtxt";

/// One detector's run.
pub struct DetectorRun {
    /// What ran.
    pub name: String,
    /// Frames.
    pub frames: u64,
    /// Wall seconds of detection.
    pub seconds: f64,
    /// CPU seconds of detection, where known.
    pub cpu_seconds: Option<f64>,
    /// Detections by frame (seq from 1).
    pub detections: BTreeMap<i64, Vec<BBox>>,
}

impl DetectorRun {
    /// Its row of the table and its JSON, scored against `gt` where given.
    pub fn report(&self, gt: Option<&[MotRow]>) -> (String, Value) {
        let per = |s: f64| 1e3 * s / self.frames.max(1) as f64;
        let score = gt.map(|g| score(g, &self.detections, self.frames as i64));
        let f = |v: Option<f64>, d: usize| v.map_or("-".into(), |v| format!("{v:.d$}"));
        let row = format!(
            "| {} | {} | {:.1} | {} | {} | {} |",
            self.name,
            self.frames,
            per(self.seconds),
            f(self.cpu_seconds.map(per), 1),
            f(score.map(|s| s.0), 3),
            f(score.map(|s| s.1), 3),
        );
        let v = json!({
            "name": self.name, "frames": self.frames, "seconds": self.seconds,
            "cpu_seconds": self.cpu_seconds, "ms_per_frame": per(self.seconds),
            "cpu_ms_per_frame": self.cpu_seconds.map(per),
            "recall": score.map(|s| s.0), "precision": score.map(|s| s.1),
        });
        (row, v)
    }
}

/// Recall and precision at [`MATCH_IOU`] over frames 1..=`upto` (greedy, best overlap first).
pub fn score(gt: &[MotRow], det: &BTreeMap<i64, Vec<BBox>>, upto: i64) -> (f64, f64) {
    let mut by_frame: BTreeMap<i64, Vec<BBox>> = BTreeMap::new();
    for g in gt.iter().filter(|g| g.frame >= 1 && g.frame <= upto) {
        by_frame.entry(g.frame).or_default().push(g.bbox);
    }
    let (mut tp, mut n_gt, mut n_det) = (0usize, 0usize, 0usize);
    for f in 1..=upto {
        let g = by_frame.get(&f).map(Vec::as_slice).unwrap_or(&[]);
        let d = det.get(&f).map(Vec::as_slice).unwrap_or(&[]);
        n_gt += g.len();
        n_det += d.len();
        let mut pairs: Vec<(f64, usize, usize)> = g
            .iter()
            .enumerate()
            .flat_map(|(i, a)| d.iter().enumerate().map(move |(j, b)| (a.iou(b), i, j)))
            .filter(|p| p.0 >= MATCH_IOU)
            .collect();
        pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
        let (mut used_g, mut used_d) = (vec![false; g.len()], vec![false; d.len()]);
        for (_, i, j) in pairs {
            if !used_g[i] && !used_d[j] {
                used_g[i] = true;
                used_d[j] = true;
                tp += 1;
            }
        }
    }
    let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    (ratio(tp, n_gt), ratio(tp, n_det))
}

/// Runs `detect` on every frame up to `limit`, timing it alone.
fn timed(
    video: &Path,
    limit: u64,
    name: String,
    mut detect: impl FnMut(&Mat) -> anyhow::Result<Vec<BBox>>,
) -> anyhow::Result<DetectorRun> {
    let path = video.to_str().context("video path is not UTF-8")?;
    let mut cap = VideoCapture::from_file(path, CAP_ANY)?;
    anyhow::ensure!(cap.is_opened()?, "OpenCV cannot open {path}");
    let (mut frame, mut seq) = (Mat::default(), 0u64);
    let (mut wall, mut cpu) = (0.0, Some(0.0));
    let mut detections = BTreeMap::new();
    while seq < limit && cap.read(&mut frame)? && !frame.empty() {
        seq += 1;
        let (t, c) = (Instant::now(), thread_cpu_seconds());
        let boxes = detect(&frame)?;
        wall += t.elapsed().as_secs_f64();
        cpu = match (cpu, c, thread_cpu_seconds()) {
            (Some(acc), Some(a), Some(b)) => Some(acc + b - a),
            _ => None,
        };
        detections.insert(seq as i64, boxes);
    }
    Ok(DetectorRun {
        name,
        frames: seq,
        seconds: wall,
        cpu_seconds: cpu,
        detections,
    })
}

/// The learned detector in Rust; `None` (with a note) when its model is not there.
pub fn run_learned(video: &Path, limit: u64, model: &Path) -> anyhow::Result<Option<DetectorRun>> {
    let cfg = LearnedConfig {
        model: model.to_path_buf(),
        ..LearnedConfig::default()
    };
    let mut det = match LearnedPeople::new(cfg) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("note: learned detector skipped: {e}");
            return Ok(None);
        }
    };
    let name = "rust learned (SSDLite 300x300, OpenCV dnn)".to_string();
    let run = timed(video, limit, name, |f| {
        Ok(det.detect(f)?.into_iter().map(|d| d.bbox).collect())
    })?;
    Ok(Some(run))
}

/// OpenCV's HOG people detector over the whole frame (no motion regions).
pub fn run_hog(video: &Path, limit: u64) -> anyhow::Result<DetectorRun> {
    let mut hog = HOGDescriptor::default()?;
    hog.set_svm_detector(HOGDescriptor::get_default_people_detector()?);
    let name = "rust HOG people detector, whole frame".to_string();
    timed(video, limit, name, |f| {
        let (mut found, mut weights) = (Vector::<Rect>::new(), Vector::<f64>::new());
        hog.detect_multi_scale_weights(
            f,
            &mut found,
            &mut weights,
            HOG_HIT_THRESHOLD,
            Size::new(HOG_STRIDE, HOG_STRIDE),
            Size::new(0, 0),
            HOG_SCALE,
            HOG_GROUP_THRESHOLD,
            false,
        )?;
        Ok(found
            .iter()
            .map(|r| {
                let b = BBox::new(
                    f64::from(r.x),
                    f64::from(r.y),
                    f64::from(r.width),
                    f64::from(r.height),
                );
                shrink_window(&b)
            })
            .collect())
    })
}

/// The same model in OpenCV-Python; `None` (with a note) when it cannot run here.
pub fn run_peer(
    python: &Path,
    video: &Path,
    limit: u64,
    model: &Path,
) -> anyhow::Result<Option<DetectorRun>> {
    if !python.exists() || !Path::new(PEER).is_file() || !model.is_file() {
        eprintln!(
            "note: learned peer skipped ({}, {PEER} or {} missing)",
            python.display(),
            model.display()
        );
        return Ok(None);
    }
    let out_file = std::env::temp_dir().join(format!(
        "gs-bench-learned-peer-{}-{}.txt",
        std::process::id(),
        uuid::Uuid::new_v4().simple()
    ));
    let mut cmd = std::process::Command::new(python);
    cmd.arg(PEER)
        .arg("--video")
        .arg(video)
        .arg("--model")
        .arg(model);
    cmd.args(["--graph", GRAPH]).arg("--out").arg(&out_file);
    cmd.args([
        "--min-score",
        &LearnedConfig::default().min_score.to_string(),
    ]);
    if limit < u64::MAX {
        cmd.args(["--frames", &limit.to_string()]);
    }
    let out = cmd.output().context("running the learned peer")?;
    if !out.status.success() {
        eprintln!(
            "note: learned peer failed, skipped: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        return Ok(None);
    }
    let v: Value = serde_json::from_slice(&out.stdout).context("peer output is not JSON")?;
    let mut detections: BTreeMap<i64, Vec<BBox>> = BTreeMap::new();
    for r in read_mot(&out_file)? {
        detections.entry(r.frame).or_default().push(r.bbox);
    }
    std::fs::remove_file(&out_file).ok();
    Ok(Some(DetectorRun {
        name: format!(
            "opencv-python {} learned peer (same model)",
            v["opencv"].as_str().unwrap_or("?")
        ),
        frames: v["frames"].as_u64().context("peer JSON without frames")?,
        seconds: v["seconds"].as_f64().context("peer JSON without seconds")?,
        cpu_seconds: v["cpu_seconds"].as_f64(),
        detections,
    }))
}

/// Every detector run, in table order.
pub fn run_all(
    python: &Path,
    video: &Path,
    limit: u64,
    models_dir: &Path,
) -> anyhow::Result<Vec<DetectorRun>> {
    let model: PathBuf = models_dir.join(MODEL_FILE);
    let mut runs = Vec::new();
    runs.extend(run_learned(video, limit, &model)?);
    runs.extend(run_peer(python, video, limit, &model)?);
    runs.push(run_hog(video, limit)?);
    Ok(runs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(frame: i64, x: f64) -> MotRow {
        MotRow {
            frame,
            id: 1,
            bbox: BBox::new(x, 0.0, 10.0, 20.0),
            confidence: 1.0,
            extra: [-1.0; 3],
        }
    }

    #[test]
    fn recall_and_precision_count_one_match_per_person() {
        let gt = vec![row(1, 0.0), row(1, 100.0), row(2, 0.0)];
        let mut det = BTreeMap::new();
        // Two boxes on the first person (one counts), one far from anyone.
        det.insert(
            1,
            vec![
                BBox::new(1.0, 0.0, 10.0, 20.0),
                BBox::new(0.0, 1.0, 10.0, 20.0),
            ],
        );
        det.insert(2, vec![BBox::new(50.0, 0.0, 10.0, 20.0)]);
        let (r, p) = score(&gt, &det, 2);
        assert!((r - 1.0 / 3.0).abs() < 1e-9, "{r}");
        assert!((p - 1.0 / 3.0).abs() < 1e-9, "{p}");
        assert_eq!(score(&gt, &BTreeMap::new(), 2), (0.0, 0.0));
    }
}
