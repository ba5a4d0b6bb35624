//! `groundstation bench mtdt2d`: the 2D MTDT speed targets of issue 3, measured in one run on
//! one thread: (a) the Rust classical motion path (GMM, morphology, blobs, Kalman, Hungarian),
//! (b) the same pipeline in OpenCV-Python (bench/peers/mtdt2d_classical.py), (c) the whole
//! `PIPELINE_MTDT_2D` stage with its person cues, (d) tracking alone on det.txt, averaged over
//! many repetitions, (e) the stage with the learned detector. With ground truth each run is
//! also scored (MOTA, IDF1). The person detectors alone (learned in Rust and in
//! OpenCV-Python, HOG over the whole frame) are compared too (bench_detectors).
//!
//! Frame decoding is outside the clock for every run (the peer does the same), so what is
//! compared is the pipeline.

use anyhow::Context;
use clap::Args;
use groundstation::pipeline::stages::mtdt2d::Mtdt2dStage;
use groundstation::pipeline::{PipelineKind, SessionInfo, Stage, StageContext};
use gs_core::{Detection2D, Intrinsics, RgbdFrame};
use gs_eval::readers::{read_mot, MotRow};
use gs_eval::{evaluate_mot_challenge, Mot2dConfig};
use gs_mtdt::report::TrackLog;
use gs_mtdt::{DetectorKind, Mtdt2d, Mtdt2dConfig};
use indicatif::{ProgressBar, ProgressStyle};
use opencv::core::Mat;
use opencv::prelude::*;
use opencv::videoio::{VideoCapture, CAP_ANY, CAP_PROP_FRAME_COUNT};
use serde_json::{json, Value};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Debian's interpreter, where apt's python3-opencv and python3-scipy are installed.
const DEFAULT_PYTHON: &str = "/usr/bin/python3";
/// The peer script, relative to the repository.
const DEFAULT_PEER: &str = "bench/peers/mtdt2d_classical.py";
/// Target: the motion path at least this many times the Python peer's fps.
const TARGET_MOTION_SPEEDUP: f64 = 3.0;
/// Target: the whole stage at least this many frames per second.
const TARGET_STAGE_FPS: f64 = 20.0;
/// Target: tracking on det.txt at most this many milliseconds per frame.
const TARGET_ASSOC_MS: f64 = 0.05;
/// Confidence of reported track rows.
const TRACK_CONFIDENCE: f64 = 1.0;
/// Source label of det.txt boxes.
const DET_SOURCE: &str = "det.txt";

/// Arguments of `bench mtdt2d`.
#[derive(Debug, Args)]
pub struct BenchMtdt2dArgs {
    /// The video (default: ../shared/data/pets09-s2l1/vtest.avi).
    #[arg(long)]
    pub video: Option<PathBuf>,
    /// MOTChallenge ground truth: score every run.
    #[arg(long)]
    pub gt: Option<PathBuf>,
    /// MOTChallenge det.txt for the tracking-alone run (skipped without it).
    #[arg(long)]
    pub detections: Option<PathBuf>,
    /// Python with OpenCV and SciPy for the peer (skipped when it cannot run).
    #[arg(long, default_value = DEFAULT_PYTHON)]
    pub python: PathBuf,
    /// The peer script.
    #[arg(long, default_value = DEFAULT_PEER)]
    pub peer: PathBuf,
    /// Only the first N frames.
    #[arg(long)]
    pub frames: Option<u64>,
    /// Repetitions of the whole det.txt sequence for the tracking-alone timing.
    #[arg(long, default_value_t = 200)]
    pub repetitions: u32,
    /// Folder of the learned models (default: env GS_MODELS_DIR, else models/).
    #[arg(long)]
    pub models_dir: Option<PathBuf>,
}

/// This thread's on-CPU time (Linux schedstat); None where the kernel does not say.
pub fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

/// Wall and CPU time of the timed regions of one run (CPU time is what a loaded, shared
/// machine distorts least).
#[derive(Debug, Default, Clone, Copy)]
struct Clock {
    wall: f64,
    cpu: Option<f64>,
}

impl Clock {
    /// Times `f`, adding its wall and CPU time.
    fn time<T>(&mut self, f: impl FnOnce() -> T) -> T {
        let (t, c) = (Instant::now(), thread_cpu_seconds());
        let out = f();
        self.wall += t.elapsed().as_secs_f64();
        self.cpu = match (c, thread_cpu_seconds()) {
            (Some(a), Some(b)) => Some(self.cpu.unwrap_or(0.0) + (b - a)),
            _ => None,
        };
        out
    }
}

/// One run's timing and (with ground truth) accuracy.
struct RunResult {
    name: &'static str,
    frames: u64,
    seconds: f64,
    /// CPU seconds of the timed regions, where known.
    cpu_seconds: Option<f64>,
    /// Reported tracks of one pass (MOTChallenge rows).
    rows: Vec<MotRow>,
    /// Frames of one pass (ground truth is scored up to here).
    pass_frames: u64,
}

impl RunResult {
    fn fps(&self) -> f64 {
        self.frames as f64 / self.seconds.max(f64::EPSILON)
    }

    fn ms_per_frame(&self) -> f64 {
        1e3 * self.seconds / self.frames.max(1) as f64
    }

    fn cpu_fps(&self) -> Option<f64> {
        self.cpu_seconds
            .map(|c| self.frames as f64 / c.max(f64::EPSILON))
    }

    fn cpu_ms_per_frame(&self) -> Option<f64> {
        self.cpu_seconds
            .map(|c| 1e3 * c / self.frames.max(1) as f64)
    }
}

fn bar(len: u64, what: &str) -> anyhow::Result<ProgressBar> {
    let pb = ProgressBar::new(len);
    pb.set_style(ProgressStyle::with_template(&format!(
        "{what:>22} {{bar:40}} {{pos}}/{{len}} {{per_sec}} eta {{eta}}"
    ))?);
    Ok(pb)
}

/// Calls `each(seq, frame)` for every frame (seq from 1), decoding outside the caller's clock.
fn for_each_frame(
    video: &Path,
    limit: u64,
    what: &str,
    mut each: impl FnMut(u64, &Mat) -> anyhow::Result<()>,
) -> anyhow::Result<u64> {
    let name = video.to_str().context("video path is not UTF-8")?;
    let mut cap = VideoCapture::from_file(name, CAP_ANY)?;
    anyhow::ensure!(cap.is_opened()?, "OpenCV cannot open {name}");
    let total = cap.get(CAP_PROP_FRAME_COUNT).unwrap_or(0.0).max(0.0) as u64;
    let pb = bar(total.min(limit), what)?;
    let (mut frame, mut seq) = (Mat::default(), 0);
    while seq < limit && cap.read(&mut frame)? && !frame.empty() {
        seq += 1;
        each(seq, &frame)?;
        pb.inc(1);
    }
    pb.finish_and_clear();
    Ok(seq)
}

/// (a) The classical motion path through gs-mtdt.
fn run_motion(video: &Path, limit: u64) -> anyhow::Result<RunResult> {
    let mut m = Mtdt2d::new(Mtdt2dConfig::classical())?;
    let (mut log, mut clock) = (TrackLog::new(), Clock::default());
    let frames = for_each_frame(video, limit, "rust motion path", |seq, f| {
        let out = clock.time(|| m.process_bgr(f, &[]))?;
        log.push(seq, &out.tracks);
        Ok(())
    })?;
    Ok(RunResult {
        name: "rust classical motion path",
        frames,
        seconds: clock.wall,
        cpu_seconds: clock.cpu,
        rows: crate::harness::eval_mot::report_rows(&log),
        pass_frames: frames,
    })
}

/// (c, e) The service's 2D stage with configuration `cfg` (RGB frame in, stored records and
/// live tracks out); rows are what tracks.csv would serve: states of confirmed tracks up to
/// their last detection.
fn run_stage(
    video: &Path,
    limit: u64,
    cfg: Mtdt2dConfig,
    name: &'static str,
) -> anyhow::Result<RunResult> {
    let mut stage: Option<(Mtdt2dStage, Arc<SessionInfo>)> = None;
    // (frame, track) -> (box, predicted); a back-filled state replaces what was stored for
    // its earlier frame, as the store's upsert does.
    let mut states: BTreeMap<(u64, u64), (gs_core::BBox, bool)> = BTreeMap::new();
    let mut clock = Clock::default();
    let frames = for_each_frame(video, limit, "rust 2D stage", |seq, f| {
        let color = gs_core::cv::bgr_mat_to_color(f)?;
        let (st, info) = match &mut stage {
            Some(s) => s,
            None => {
                let info = Arc::new(SessionInfo {
                    id: "bench".into(),
                    drone_id: "bench".into(),
                    intrinsics: Intrinsics {
                        width: color.width,
                        height: color.height,
                        ..Intrinsics::kinect()
                    },
                    depth_scale: 1.0,
                    frame_rate: 0.0,
                    pipelines: vec![PipelineKind::Mtdt2d],
                    store_frames: false,
                    detector_2d: Some(cfg.detector),
                    wait_for_perception: false,
                    gps_sigma_m: None,
                });
                stage.insert((Mtdt2dStage::with_config(&info, cfg.clone())?, info))
            }
        };
        let frame = RgbdFrame {
            seq,
            timestamp_ns: 0,
            color,
            depth: None,
            pose_hint: None,
            gps: None,
            attitude: None,
            height_agl: None,
        };
        let mut ctx = StageContext::new(Arc::clone(info));
        clock.time(|| st.process(&frame, &mut ctx))?;
        for s in &ctx.outputs.track_states {
            if let Some(b) = s.bbox {
                states.insert(
                    (s.backfill_seq.unwrap_or(seq), s.track_id),
                    (b, s.predicted),
                );
            }
        }
        Ok(())
    })?;
    let mut last_seen: HashMap<u64, u64> = HashMap::new();
    for (&(seq, id), &(_, predicted)) in &states {
        if !predicted {
            let l = last_seen.entry(id).or_insert(seq);
            *l = (*l).max(seq);
        }
    }
    let rows = states
        .into_iter()
        .filter(|((seq, id), _)| last_seen.get(id).is_some_and(|l| seq <= l))
        .map(|((seq, id), (bbox, _))| MotRow {
            frame: seq as i64,
            id: id as i64,
            bbox,
            confidence: TRACK_CONFIDENCE,
            extra: [-1.0; 3],
        })
        .collect();
    Ok(RunResult {
        name,
        frames,
        seconds: clock.wall,
        cpu_seconds: clock.cpu,
        rows,
        pass_frames: frames,
    })
}

/// (d) Tracking alone on det.txt: Kalman, cost, Hungarian and management, repeated.
fn run_assoc(det: &Path, limit: u64, reps: u32) -> anyhow::Result<RunResult> {
    let mut by_frame: BTreeMap<i64, Vec<Detection2D>> = BTreeMap::new();
    for r in read_mot(det)? {
        by_frame.entry(r.frame).or_default().push(Detection2D {
            bbox: r.bbox,
            score: r.confidence,
            source: DET_SOURCE.into(),
        });
    }
    let last = by_frame
        .keys()
        .next_back()
        .copied()
        .unwrap_or(0)
        .min(i64::try_from(limit).unwrap_or(i64::MAX));
    let empty = Vec::new();
    let seq: Vec<&Vec<Detection2D>> = (1..=last)
        .map(|f| by_frame.get(&f).unwrap_or(&empty))
        .collect();
    let pb = bar(u64::from(reps.max(1)), "rust tracking det.txt")?;
    let (mut clock, mut log, none) = (Clock::default(), TrackLog::new(), Mat::default());
    for rep in 0..reps.max(1) {
        let mut m = Mtdt2d::new(Mtdt2dConfig::external())?;
        clock.time(|| -> anyhow::Result<()> {
            for (i, d) in seq.iter().enumerate() {
                let out = m.process_bgr(&none, d)?;
                if rep == 0 {
                    log.push(i as u64 + 1, &out.tracks);
                }
            }
            Ok(())
        })?;
        pb.inc(1);
    }
    pb.finish_and_clear();
    Ok(RunResult {
        name: "rust tracking alone on det.txt",
        frames: seq.len() as u64 * u64::from(reps.max(1)),
        seconds: clock.wall,
        cpu_seconds: clock.cpu,
        rows: crate::harness::eval_mot::report_rows(&log),
        pass_frames: seq.len() as u64,
    })
}

/// (b) The OpenCV-Python peer; `None` (with a note) when it cannot run here.
fn run_peer(a: &BenchMtdt2dArgs, video: &Path, limit: u64) -> anyhow::Result<Option<RunResult>> {
    if !a.python.exists() || !a.peer.is_file() {
        eprintln!(
            "note: peer skipped ({} or {} missing; apt-get install python3-opencv python3-scipy)",
            a.python.display(),
            a.peer.display()
        );
        return Ok(None);
    }
    let tracks = std::env::temp_dir().join(format!(
        "gs-bench-mtdt2d-peer-{}-{}.txt",
        std::process::id(),
        uuid::Uuid::new_v4().simple()
    ));
    let pb = ProgressBar::new_spinner().with_message("opencv-python peer running");
    pb.enable_steady_tick(std::time::Duration::from_millis(200));
    let mut cmd = std::process::Command::new(&a.python);
    cmd.arg(&a.peer)
        .arg("--video")
        .arg(video)
        .arg("--out")
        .arg(&tracks);
    if limit < u64::MAX {
        cmd.args(["--frames", &limit.to_string()]);
    }
    let out = cmd.output().context("running the Python peer")?;
    pb.finish_and_clear();
    if !out.status.success() {
        eprintln!(
            "note: peer failed, skipped: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        return Ok(None);
    }
    let v: Value = serde_json::from_slice(&out.stdout).context("peer output is not JSON")?;
    let frames = v["frames"].as_u64().context("peer JSON without frames")?;
    let result = Ok(Some(RunResult {
        name: "opencv-python classical peer",
        frames,
        seconds: v["seconds"].as_f64().context("peer JSON without seconds")?,
        cpu_seconds: v["cpu_seconds"].as_f64(),
        rows: read_mot(&tracks)?,
        pass_frames: frames,
    }));
    std::fs::remove_file(&tracks).ok();
    result
}

/// Targets are judged on CPU time when the kernel reports it (wall time on this shared
/// machine swings with other people's builds), else on wall time.
fn judged_fps(r: &RunResult) -> f64 {
    r.cpu_fps().unwrap_or_else(|| r.fps())
}

/// Runs `bench mtdt2d`.
pub fn run(a: BenchMtdt2dArgs) -> anyhow::Result<()> {
    opencv::core::set_num_threads(1)?;
    let video = a
        .video
        .clone()
        .unwrap_or_else(|| groundstation::cli::replay::shared_data().join("pets09-s2l1/vtest.avi"));
    anyhow::ensure!(video.is_file(), "no video at {}", video.display());
    let limit = a.frames.unwrap_or(u64::MAX);
    let gt = a.gt.as_deref().map(read_mot).transpose()?;
    let motion = run_motion(&video, limit)?;
    let peer = run_peer(&a, &video, limit)?;
    let stage = run_stage(
        &video,
        limit,
        groundstation::pipeline::detector2d::config_for(None),
        "rust 2D stage (person cues)",
    )?;
    let models_dir = a
        .models_dir
        .clone()
        .unwrap_or_else(groundstation::pipeline::detector2d::models_dir);
    let model = models_dir.join(gs_mtdt::learned::MODEL_FILE);
    let learned = match gs_mtdt::learned::read_checked(&model, gs_mtdt::learned::MODEL_SHA256) {
        Ok(_) => {
            let mut cfg =
                groundstation::pipeline::detector2d::config_for(Some(DetectorKind::Learned));
            cfg.learned.model = model.clone();
            Some(run_stage(
                &video,
                limit,
                cfg,
                "rust 2D stage (learned detector)",
            )?)
        }
        Err(e) => {
            eprintln!("note: learned stage skipped: {e}");
            None
        }
    };
    let detectors =
        crate::harness::bench_detectors::run_all(&a.python, &video, limit, &models_dir)?;
    let assoc = match &a.detections {
        Some(d) => Some(run_assoc(d, limit, a.repetitions)?),
        None => None,
    };
    let speedup = peer
        .as_ref()
        .map(|p| judged_fps(&motion) / judged_fps(p).max(f64::EPSILON));
    let stage_fps = judged_fps(&stage);
    let learned_fps = learned.as_ref().map(judged_fps);
    let assoc_ms = assoc
        .as_ref()
        .map(|r| r.cpu_ms_per_frame().unwrap_or_else(|| r.ms_per_frame()));
    let targets = json!({
        "judged_on": if motion.cpu_seconds.is_some() { "cpu time" } else { "wall time" },
        "motion_speedup_vs_peer": { "measured": speedup, "target": TARGET_MOTION_SPEEDUP,
            "met": speedup.map(|s| s >= TARGET_MOTION_SPEEDUP) },
        "stage_fps": { "measured": stage_fps, "target": TARGET_STAGE_FPS,
            "met": stage_fps >= TARGET_STAGE_FPS },
        "learned_stage_fps": { "measured": learned_fps, "target": TARGET_STAGE_FPS,
            "met": learned_fps.map(|f| f >= TARGET_STAGE_FPS) },
        "assoc_ms_per_frame": { "measured": assoc_ms, "target": TARGET_ASSOC_MS,
            "met": assoc_ms.map(|m| m <= TARGET_ASSOC_MS) },
    });
    let runs: Vec<RunResult> = std::iter::once(motion)
        .chain(peer)
        .chain(std::iter::once(stage))
        .chain(learned)
        .chain(assoc)
        .collect();
    let summary = speedup
        .map(|s| format!("motion path vs peer: {s:.2}x (target >= {TARGET_MOTION_SPEEDUP}x)"));
    report(&video, &runs, &detectors, gt.as_deref(), summary, targets)
}

/// Scores each run against `gt` and prints the table, the summary line, then the JSON.
fn report(
    video: &Path,
    runs: &[RunResult],
    detectors: &[crate::harness::bench_detectors::DetectorRun],
    gt: Option<&[MotRow]>,
    summary: Option<String>,
    targets: Value,
) -> anyhow::Result<()> {
    let mut table = vec![
        "| run | frames | fps (wall) | fps (CPU) | ms/frame (CPU) | MOTA | IDF1 |".to_string(),
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |".to_string(),
    ];
    let mut json_runs = Vec::new();
    let f = |v: Option<f64>, digits: usize| v.map_or("-".to_string(), |v| format!("{v:.digits$}"));
    for r in runs {
        let metrics = match gt {
            Some(gt) => {
                let upto = r.pass_frames as i64;
                let gt: Vec<MotRow> = gt.iter().filter(|g| g.frame <= upto).cloned().collect();
                Some(evaluate_mot_challenge(
                    &gt,
                    &r.rows,
                    &Mot2dConfig::default(),
                )?)
            }
            None => None,
        };
        table.push(format!(
            "| {} | {} | {:.1} | {} | {} | {} | {} |",
            r.name,
            r.frames,
            r.fps(),
            f(r.cpu_fps(), 1),
            f(r.cpu_ms_per_frame(), 4),
            f(metrics.as_ref().map(|m| m.mota), 3),
            f(metrics.as_ref().map(|m| m.idf1), 3),
        ));
        json_runs.push(json!({
            "name": r.name,
            "frames": r.frames,
            "seconds": r.seconds,
            "cpu_seconds": r.cpu_seconds,
            "fps": r.fps(),
            "cpu_fps": r.cpu_fps(),
            "ms_per_frame": r.ms_per_frame(),
            "cpu_ms_per_frame": r.cpu_ms_per_frame(),
            "metrics": metrics,
        }));
    }
    table.push(String::new());
    table.push(format!(
        "| detector alone | frames | ms/frame (wall) | ms/frame (CPU) | recall@{iou} | precision@{iou} |",
        iou = crate::harness::bench_detectors::MATCH_IOU
    ));
    table.push("| --- | ---: | ---: | ---: | ---: | ---: |".into());
    let mut json_detectors = Vec::new();
    for d in detectors {
        let (row, v) = d.report(gt);
        table.push(row);
        json_detectors.push(v);
    }
    let out = json!({
        "video": video,
        "threads": 1,
        "runs": json_runs,
        "detectors": json_detectors,
        "targets": targets,
    });
    println!("{}", table.join("\n"));
    if let Some(s) = summary {
        println!("{s}");
    }
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
