//! `groundstation eval mot`: runs the 2D MTDT over a video offline and scores it against
//! MOTChallenge ground truth (CLEAR MOT + IDF1), writing metrics, tracks, overlays and a plot.

use anyhow::Context;
use clap::Args;
use gs_core::Detection2D;
use gs_eval::plots;
use gs_eval::readers::{format_mot, read_mot, MotRow};
use gs_eval::{evaluate_mot_challenge, Mot2dConfig};
use gs_mtdt::report::{TrackLog, DEFAULT_MAX_BRIDGED_GAP};
use gs_mtdt::tracker2d::TrackState;
use gs_mtdt::{DetectorKind, Mtdt2d, Mtdt2dConfig};
use indicatif::{ProgressBar, ProgressStyle};
use opencv::core::{Mat, Point, Rect, Scalar, Vector};
use opencv::prelude::*;
use opencv::videoio::{VideoCapture, CAP_ANY, CAP_PROP_FRAME_COUNT};
use opencv::{imgcodecs, imgproc};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Source label of det.txt detections.
const DET_SOURCE: &str = "det.txt";
/// Confidence written for reported track rows.
const TRACK_CONFIDENCE: f64 = 1.0;
/// Overlay box colour (BGR: green) and line thickness.
const BOX_COLOR: (f64, f64, f64) = (0.0, 255.0, 0.0);
const BOX_THICKNESS: i32 = 2;
/// Overlay id text scale.
const TEXT_SCALE: f64 = 0.6;
/// Pixels above the box where its id is written.
const TEXT_LIFT: i32 = 4;

/// Arguments of `eval mot`.
#[derive(Debug, Args)]
pub struct EvalMotArgs {
    /// The video (e.g. ../shared/data/pets09-s2l1/vtest.avi); frame 1 is the first frame.
    #[arg(long)]
    pub video: PathBuf,
    /// Ground truth, MOTChallenge gt.txt (rows with flag 0 are ignored).
    #[arg(long)]
    pub gt: PathBuf,
    /// MOTChallenge det.txt: track these boxes (the external detector) instead of detecting.
    #[arg(long)]
    pub detections: Option<PathBuf>,
    /// Output folder for metrics.json, tracks.txt, overlays/ and positions.png.
    #[arg(long, default_value = "eval-mot")]
    pub out: PathBuf,
    /// A (partial) Mtdt2dConfig as JSON, e.g. '{"detector":"classical"}'.
    #[arg(long)]
    pub config: Option<String>,
    /// Write an overlay image every N frames (0 = none).
    #[arg(long, default_value_t = 50)]
    pub overlay_every: u64,
    /// Stop after this many frames.
    #[arg(long)]
    pub max_frames: Option<u64>,
    /// OpenCV threads (the targets are stated for one).
    #[arg(long, default_value_t = 1)]
    pub threads: i32,
}

/// det.txt rows grouped by frame.
fn detections_by_frame(path: &Path) -> anyhow::Result<BTreeMap<i64, Vec<Detection2D>>> {
    let mut by_frame: BTreeMap<i64, Vec<Detection2D>> = BTreeMap::new();
    for r in read_mot(path)? {
        by_frame.entry(r.frame).or_default().push(Detection2D {
            bbox: r.bbox,
            score: r.confidence,
            source: DET_SOURCE.into(),
        });
    }
    Ok(by_frame)
}

fn config(a: &EvalMotArgs) -> anyhow::Result<Mtdt2dConfig> {
    let mut cfg: Mtdt2dConfig = match &a.config {
        Some(json) => serde_json::from_str(json).context("--config is not an Mtdt2dConfig")?,
        None => Mtdt2dConfig::default(),
    };
    if a.detections.is_some() {
        cfg.detector = DetectorKind::External;
    }
    Ok(cfg)
}

/// Draws the confirmed tracks with their ids and writes the image.
fn write_overlay(path: &Path, bgr: &Mat, tracks: &[TrackState]) -> anyhow::Result<()> {
    let mut img = bgr.try_clone()?;
    let color = Scalar::new(BOX_COLOR.0, BOX_COLOR.1, BOX_COLOR.2, 0.0);
    for t in tracks.iter().filter(|t| t.confirmed) {
        let b = t.bbox;
        let r = Rect::new(b.x as i32, b.y as i32, b.w as i32, b.h as i32);
        imgproc::rectangle(&mut img, r, color, BOX_THICKNESS, imgproc::LINE_8, 0)?;
        imgproc::put_text(
            &mut img,
            &t.id.0.to_string(),
            Point::new(r.x, r.y - TEXT_LIFT),
            imgproc::FONT_HERSHEY_SIMPLEX,
            TEXT_SCALE,
            color,
            BOX_THICKNESS,
            imgproc::LINE_8,
            false,
        )?;
    }
    let name = path.to_str().context("overlay path is not UTF-8")?;
    if !imgcodecs::imwrite(name, &img, &Vector::new())? {
        anyhow::bail!("OpenCV could not write {name}");
    }
    Ok(())
}

/// The log's reported states (confirmed tracks, bridged gaps) as MOTChallenge rows.
pub fn report_rows(log: &TrackLog) -> Vec<MotRow> {
    log.report(DEFAULT_MAX_BRIDGED_GAP)
        .into_iter()
        .map(|s| MotRow {
            frame: s.seq as i64,
            id: s.id.0 as i64,
            bbox: s.bbox,
            confidence: TRACK_CONFIDENCE,
            extra: [-1.0; 3],
        })
        .collect()
}

/// Runs `eval mot`.
pub fn run(a: EvalMotArgs) -> anyhow::Result<()> {
    let cfg = config(&a)?;
    let gt = read_mot(&a.gt)?;
    let det = match &a.detections {
        Some(p) => detections_by_frame(p)?,
        None => BTreeMap::new(),
    };
    let overlays = a.out.join("overlays");
    std::fs::create_dir_all(&overlays)
        .with_context(|| format!("creating {}", overlays.display()))?;
    opencv::core::set_num_threads(a.threads)?;
    let video = a.video.to_str().context("video path is not UTF-8")?;
    let mut cap = VideoCapture::from_file(video, CAP_ANY)?;
    if !cap.is_opened()? {
        anyhow::bail!("OpenCV cannot open {video}");
    }
    let total = cap.get(CAP_PROP_FRAME_COUNT).unwrap_or(0.0).max(0.0) as u64;
    let limit = a.max_frames.unwrap_or(u64::MAX);
    let bar = ProgressBar::new(total.min(limit));
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames {per_sec} eta {eta}")
            .context("progress template")?,
    );
    let detector = cfg.detector;
    let mut mtdt = Mtdt2d::new(cfg)?;
    let mut log = TrackLog::new();
    let mut frame = Mat::default();
    let none = Vec::new();
    let (mut seq, mut seconds) = (0u64, 0.0);
    while seq < limit && cap.read(&mut frame)? && !frame.empty() {
        seq += 1;
        let ext = det.get(&(seq as i64)).unwrap_or(&none);
        let t0 = Instant::now();
        let out = mtdt.process_bgr(&frame, ext)?;
        seconds += t0.elapsed().as_secs_f64();
        log.push(seq, &out.tracks);
        if a.overlay_every > 0 && seq.is_multiple_of(a.overlay_every) {
            write_overlay(&overlays.join(format!("{seq:06}.jpg")), &frame, &out.tracks)?;
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let rows = report_rows(&log);
    // Score only the frames that ran (a --max-frames run is not charged for the rest).
    let gt: Vec<MotRow> = gt.into_iter().filter(|r| r.frame as u64 <= seq).collect();
    let metrics = evaluate_mot_challenge(&gt, &rows, &Mot2dConfig::default())?;
    let tracks_path = a.out.join("tracks.txt");
    std::fs::write(&tracks_path, format_mot(&rows))
        .with_context(|| format!("writing {}", tracks_path.display()))?;
    let title = format!(
        "{}: MOTA {:.3}, IDF1 {:.3}",
        a.video.display(),
        metrics.mota,
        metrics.idf1
    );
    let plot = a.out.join("positions.png");
    plots::plot_track_positions(&plot, &plots::series_from_mot(&rows), &title)
        .with_context(|| format!("writing {}", plot.display()))?;
    let mut json = serde_json::to_value(&metrics)?;
    if let Some(o) = json.as_object_mut() {
        o.insert(
            "fps".into(),
            (seq as f64 / seconds.max(f64::EPSILON)).into(),
        );
        o.insert("pipeline_seconds".into(), seconds.into());
        o.insert("detector".into(), serde_json::to_value(detector)?);
    }
    let metrics_path = a.out.join("metrics.json");
    std::fs::write(&metrics_path, serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("writing {}", metrics_path.display()))?;
    println!("{json}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Size, CV_8UC3};
    use opencv::videoio::VideoWriter;

    const FRAMES: i64 = 40;
    const SIZE: (i32, i32) = (320, 240);

    /// Two people as boxes moving in opposite directions: (frame, id, left, top, w, h).
    fn truth() -> Vec<MotRow> {
        let mut rows = Vec::new();
        for f in 1..=FRAMES {
            let x = f as f64 * 4.0;
            for (id, left, top) in [(1, 10.0 + x, 40.0), (2, 270.0 - x, 120.0)] {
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

    fn write_video(path: &Path, rows: &[MotRow]) {
        let fourcc = VideoWriter::fourcc('M', 'J', 'P', 'G').expect("fourcc");
        let mut w = VideoWriter::new(
            path.to_str().expect("path"),
            fourcc,
            10.0,
            Size::new(SIZE.0, SIZE.1),
            true,
        )
        .expect("writer");
        assert!(w.is_opened().expect("opened"), "MJPG writer unavailable");
        for f in 1..=FRAMES {
            let mut img =
                Mat::new_rows_cols_with_default(SIZE.1, SIZE.0, CV_8UC3, Scalar::all(90.0))
                    .expect("mat");
            for r in rows.iter().filter(|r| r.frame == f) {
                let b = r.bbox;
                let rect = Rect::new(b.x as i32, b.y as i32, b.w as i32, b.h as i32);
                imgproc::rectangle(&mut img, rect, Scalar::all(220.0), -1, imgproc::LINE_8, 0)
                    .expect("draw");
            }
            w.write(&img).expect("write frame");
        }
    }

    #[test]
    fn tracks_det_txt_over_a_video_and_writes_every_output() {
        let dir = tempfile::tempdir().expect("tempdir");
        let gt = truth();
        let video = dir.path().join("people.avi");
        write_video(&video, &gt);
        let gt_path = dir.path().join("gt.txt");
        std::fs::write(&gt_path, format_mot(&gt)).expect("gt");
        // Detections = ground truth without ids: the tracker alone must recover the identities.
        let det: Vec<MotRow> = gt.iter().map(|r| MotRow { id: -1, ..*r }).collect();
        let det_path = dir.path().join("det.txt");
        std::fs::write(&det_path, format_mot(&det)).expect("det");
        let out = dir.path().join("out");
        run(EvalMotArgs {
            video: video.clone(),
            gt: gt_path,
            detections: Some(det_path),
            out: out.clone(),
            config: None,
            overlay_every: 10,
            max_frames: None,
            threads: 1,
        })
        .expect("eval mot");
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).expect("json"))
                .expect("metrics");
        assert_eq!(m["frames"], FRAMES);
        assert_eq!(m["id_switches"], 0, "{m}");
        assert!(m["mota"].as_f64().expect("mota") > 0.95, "{m}");
        assert!(m["idf1"].as_f64().expect("idf1") > 0.95, "{m}");
        assert!(m["fps"].as_f64().expect("fps") > 0.0);
        let tracks = read_mot(&out.join("tracks.txt")).expect("tracks");
        assert!(
            tracks.len() as i64 >= 2 * FRAMES - 2,
            "{} rows",
            tracks.len()
        );
        let overlays = std::fs::read_dir(out.join("overlays"))
            .expect("overlays")
            .count();
        assert_eq!(overlays as i64, FRAMES / 10);
        assert!(out.join("positions.png").metadata().expect("plot").len() > 0);
    }
}
