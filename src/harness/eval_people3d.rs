//! `groundstation eval people3d --dataset DIR`: the 3D people stage over a TUM-layout folder
//! with the simulator's people.txt; 3D MOTA/MOTP (head within 0.5 m), IDF1, ID switches,
//! detection recall/precision, ms per frame, and a top-down plot of tracks against truth.

use anyhow::Context;
use clap::Args;
use groundstation::cli::detect_people::{read_color, read_depth};
use gs_core::Intrinsics;
use gs_eval::plots::{plot_tracks3d_topdown, Plane, Track3d};
use gs_eval::readers::{read_people, read_rgbd_folder};
use gs_eval::{evaluate_mot3d, Mot3dConfig, Point3Row};
use gs_mtdt::people3d::{People3d, People3dConfig, TrackStatus, Visibility};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Point3;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Default least visible fraction of a ground-truth person that must be detected.
const DEFAULT_MIN_VISIBILITY: f64 = 0.3;

/// Arguments of `eval people3d`.
#[derive(Debug, Args)]
pub struct EvalPeople3dArgs {
    /// TUM-layout folder with people.txt (and intrinsics.txt; Kinect defaults otherwise).
    #[arg(long)]
    pub dataset: PathBuf,
    /// Ground-truth people less visible than this fraction are not expected.
    #[arg(long, default_value_t = DEFAULT_MIN_VISIBILITY)]
    pub min_visibility: f64,
    /// Top-down plot (PNG); default DIR/people3d_topdown.png.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Only the first N frames.
    #[arg(long)]
    pub max_frames: Option<usize>,
    /// Use the fusion weights learnt by `fit_fusion` instead of the defaults.
    #[arg(long)]
    pub learnt_fusion: bool,
    /// First write this simulator preset into DIR (people-crossing, demo, loop-flight).
    #[arg(long, value_enum)]
    pub simulate: Option<SimPreset>,
}

/// The simulator's presets.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum SimPreset {
    /// Static camera, four people crossing and occluding each other.
    PeopleCrossing,
    /// A gliding camera and three people.
    Demo,
    /// A drone lap around the room meeting one walker.
    LoopFlight,
}

fn simulate(preset: SimPreset, dir: &Path) -> anyhow::Result<()> {
    let cfg = match preset {
        SimPreset::PeopleCrossing => gs_sim::SimConfig::people_crossing(),
        SimPreset::Demo => gs_sim::SimConfig::demo(),
        SimPreset::LoopFlight => gs_sim::SimConfig::loop_flight(),
    };
    let sim = gs_sim::Simulator::new(cfg)?;
    let bar = ProgressBar::new(sim.len() as u64);
    bar.set_style(ProgressStyle::with_template(
        "simulating {bar:40} {pos}/{len}",
    )?);
    gs_sim::write_tum(&sim, dir, |done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    Ok(())
}

/// Reads `intrinsics.txt` (`fx fy cx cy width height [depth_scale]`, as gs-sim writes it) if
/// present: the camera and the depth scale when the file gives one.
pub(crate) fn read_intrinsics(dir: &Path) -> anyhow::Result<Option<(Intrinsics, Option<f32>)>> {
    let path = dir.join("intrinsics.txt");
    if !path.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path)?;
    let line = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'))
        .with_context(|| format!("{} has no data line", path.display()))?;
    let v: Vec<f64> = line
        .split_whitespace()
        .map(|s| s.parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{}: bad number", path.display()))?;
    anyhow::ensure!(
        v.len() >= 6,
        "{}: expected at least 6 values",
        path.display()
    );
    let k = Intrinsics {
        fx: v[0],
        fy: v[1],
        cx: v[2],
        cy: v[3],
        width: v[4] as u32,
        height: v[5] as u32,
        distortion: None,
    };
    k.validate()?;
    Ok(Some((k, v.get(6).map(|&d| d as f32))))
}

/// Runs the evaluation and prints one JSON object.
pub fn run(a: EvalPeople3dArgs) -> anyhow::Result<()> {
    if let Some(p) = a.simulate {
        simulate(p, &a.dataset)?;
    }
    let seq = read_rgbd_folder(&a.dataset)?;
    let people = read_people(&a.dataset.join("people.txt"))?;
    let (intrinsics, depth_scale) = match read_intrinsics(&a.dataset)? {
        Some((k, d)) => (k, d.unwrap_or(seq.depth_scale as f32)),
        None => (Intrinsics::kinect(), seq.depth_scale as f32),
    };
    let n = a.max_frames.unwrap_or(usize::MAX).min(seq.frames.len());
    let cfg = if a.learnt_fusion {
        People3dConfig::default().with_learnt_fusion()
    } else {
        People3dConfig::default()
    };
    let mut mtdt = People3d::new(cfg)?;
    let bar = ProgressBar::new(n as u64);
    bar.set_style(ProgressStyle::with_template(
        "{bar:40} {pos}/{len} frames {eta}",
    )?);
    // people.txt is in the world frame when the folder has ground-truth poses.
    let world = seq.frames.iter().take(n).all(|f| f.gt_pose.is_some());
    let (mut hyp, mut ms) = (Vec::new(), Vec::new());
    for (i, f) in seq.frames.iter().take(n).enumerate() {
        let color = read_color(&f.rgb)?;
        let depth = read_depth(&f.depth, depth_scale)?;
        let t0 = Instant::now();
        let (_, tracks) = mtdt.process(&depth, Some(&color), &intrinsics)?;
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
        for t in tracks {
            if t.status != TrackStatus::Validated || t.visibility != Visibility::Visible {
                continue;
            }
            let head = match (world, f.gt_pose) {
                (true, Some(pose)) => pose * Point3::from(t.head),
                _ => Point3::from(t.head),
            };
            hyp.push(Point3Row {
                frame: i as i64,
                id: t.id.0 as i64,
                head,
            });
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let gt: Vec<Point3Row> = people
        .iter()
        .filter(|p| (p.frame as usize) < n && p.visibility >= a.min_visibility)
        .map(|p| p.to_point3())
        .collect();
    let m = evaluate_mot3d(&gt, &hyp, &Mot3dConfig::default())?;
    let plot = a
        .plot
        .clone()
        .unwrap_or_else(|| a.dataset.join("people3d_topdown.png"));
    let plane = if world { Plane::XY } else { Plane::XZ };
    plot_tracks3d_topdown(
        &plot,
        &by_id(&gt),
        &by_id(&hyp),
        plane,
        "3D people: tracks (solid) vs ground truth (dashed)",
    )?;
    ms.sort_by(f64::total_cmp);
    let pct = |q: f64| {
        ms.get(((ms.len() as f64 - 1.0) * q).round() as usize)
            .copied()
    };
    let mut out = serde_json::to_value(&m)?;
    if let Some(o) = out.as_object_mut() {
        o.insert("dataset".into(), json!(a.dataset));
        o.insert("frames".into(), json!(n));
        o.insert(
            "frame".into(),
            json!(if world { "world" } else { "camera" }),
        );
        o.insert("min_visibility".into(), json!(a.min_visibility));
        o.insert(
            "fusion".into(),
            json!(if a.learnt_fusion { "learnt" } else { "default" }),
        );
        o.insert(
            "ms_per_frame".into(),
            json!({
                "mean": ms.iter().sum::<f64>() / ms.len().max(1) as f64,
                "p50": pct(0.5),
                "p95": pct(0.95),
            }),
        );
        o.insert("plot".into(), json!(plot));
    }
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

fn by_id(rows: &[Point3Row]) -> Vec<Track3d> {
    let mut m: BTreeMap<i64, Vec<Point3<f64>>> = BTreeMap::new();
    for r in rows {
        m.entry(r.id).or_default().push(r.head);
    }
    m.into_iter()
        .map(|(id, points)| Track3d { id, points })
        .collect()
}
