//! `groundstation eval slam --dataset DIR --out DIR`: the SLAM system over a TUM-layout folder
//! (rgb.txt, depth.txt, groundtruth.txt, optional intrinsics.txt) or the cabinet keyframe
//! layout; writes metrics.json, trajectory.tum, a top-down plot and map.ply.

use anyhow::Context;
use clap::Args;
use groundstation::cli::detect_people::{read_color, read_depth};
use gs_core::{Intrinsics, RgbdFrame};
use gs_eval::evaluate_trajectory;
use gs_eval::plots::{plot_trajectory_topdown, Plane};
use gs_eval::readers::{read_rgbd_folder, write_tum, RgbdFrameRef, StampedPose};
use gs_eval::trajectory::{associate_and_align, TrajectoryConfig};
use gs_slam::map::{fuse_keyframes, to_ply};
use gs_slam::{BackendSync, SlamConfig, ThreadedSlam, TrackingState};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// TUM fr3 factory intrinsics (the cabinet keyframes' camera), as replay sends them.
use groundstation::cli::replay::source::FR3_INTRINSICS as FR3;

/// Arguments of `eval slam`.
#[derive(Debug, Args)]
pub struct EvalSlamArgs {
    /// TUM-layout folder or keyframe folder (raw_imgs/, depth_imgs/, truth_cam_poses.txt).
    #[arg(long)]
    pub dataset: PathBuf,
    /// Output folder (created): metrics.json, trajectory.tum, trajectory_topdown.png, map.ply.
    #[arg(long)]
    pub out: PathBuf,
    /// Only the first N frames.
    #[arg(long)]
    pub max_frames: Option<usize>,
    /// Switch loop closure off.
    #[arg(long)]
    pub no_loop_closure: bool,
}

/// intrinsics.txt (`fx fy cx cy width height [depth_scale]`), else fr3 for the keyframe layout,
/// else the Kinect defaults.
fn intrinsics(dir: &Path, w: u32, h: u32) -> anyhow::Result<Intrinsics> {
    if let Some((k, _)) = crate::harness::eval_people3d::read_intrinsics(dir)? {
        return Ok(k);
    }
    if dir.join("truth_cam_poses.txt").is_file() {
        return Ok(Intrinsics {
            fx: FR3[0],
            fy: FR3[1],
            cx: FR3[2],
            cy: FR3[3],
            width: w,
            height: h,
            distortion: None,
        });
    }
    Ok(Intrinsics::kinect())
}

/// Reads frame `i` of a folder listing (colour, depth in `depth_scale` units per metre).
pub fn read_frame(f: &RgbdFrameRef, i: usize, depth_scale: f64) -> anyhow::Result<RgbdFrame> {
    Ok(RgbdFrame {
        seq: i as u64,
        timestamp_ns: (f.timestamp * 1e9).round() as i64,
        color: read_color(&f.rgb)?,
        depth: Some(read_depth(&f.depth, depth_scale as f32)?),
        pose_hint: None,
        gps: None,
        attitude: None,
        height_agl: None,
    })
}

/// Runs the evaluation, writes the files and prints metrics.json's content.
pub fn run(a: EvalSlamArgs) -> anyhow::Result<()> {
    let seq = read_rgbd_folder(&a.dataset)?;
    let n = a.max_frames.unwrap_or(usize::MAX).min(seq.frames.len());
    anyhow::ensure!(n > 0, "{}: no frames", a.dataset.display());
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let first = read_color(&seq.frames[0].rgb)?;
    let k = intrinsics(&a.dataset, first.width, first.height)?;
    let mut cfg = SlamConfig::default();
    cfg.backend.loop_closure = !a.no_loop_closure;
    // The service's SLAM in lockstep: each keyframe mapped before the next frame, as in a
    // replayed session, so the figures do not depend on this machine's timing.
    let mut slam = ThreadedSlam::new(&cfg, &k, BackendSync::Lockstep, "gs-map-eval".into())?
        .record_trajectory();
    let bar = ProgressBar::new(n as u64);
    bar.set_style(ProgressStyle::with_template(
        "slam {bar:40} {pos}/{len} frames {eta}",
    )?);
    let (mut front_ms, mut back_ms, mut keyframes, mut failed) = (0.0, 0.0, 0usize, Vec::new());
    let mut gt = Vec::new();
    for (i, f) in seq.frames.iter().take(n).enumerate() {
        let frame = read_frame(f, i, seq.depth_scale)?;
        let t0 = Instant::now();
        let step = slam.track(&frame)?;
        // The call waits for the backend in lockstep: its own timing is taken out.
        let back: f64 = step.updates.iter().map(|u| u.timing.total() * 1e3).sum();
        front_ms += (t0.elapsed().as_secs_f64() * 1e3 - back).max(0.0);
        back_ms += back;
        if step.out.state == TrackingState::Lost {
            failed.push(i);
        }
        keyframes += usize::from(step.out.new_keyframe.is_some());
        if let Some(p) = f.gt_pose {
            gt.push(StampedPose {
                timestamp: f.timestamp,
                pose: p,
            });
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let trajectory = slam.trajectory();
    // Timestamps from the frames (ns) back to the dataset's seconds.
    let est: Vec<StampedPose> = trajectory
        .into_iter()
        .zip(seq.frames.iter())
        .filter_map(|((_, p), f)| {
            p.map(|pose| StampedPose {
                timestamp: f.timestamp,
                pose,
            })
        })
        .collect();
    write_tum(&a.out.join("trajectory.tum"), &est)?;
    let (_, backend) = slam.finish(None)?;
    let backend = backend.context("the SLAM backend stopped")?;
    let ply = to_ply(&fuse_keyframes(backend.keyframes(), &cfg.map));
    std::fs::write(a.out.join("map.ply"), ply)?;
    let mut metrics = json!({
        "frames": n,
        "matched_poses": 0,
        "failed_frames": failed.len(),
        "failed": failed,
        "keyframes": keyframes,
        "loop_closures": backend.loops(),
        "frontend_ms_per_frame": front_ms / n as f64,
        "backend_ms_per_keyframe": back_ms / keyframes.max(1) as f64,
    });
    if gt.len() >= 3 && est.len() >= 3 {
        let tc = TrajectoryConfig::default();
        let m = evaluate_trajectory(&gt, &est, &tc)?;
        metrics["ate_rmse"] = json!(m.ate_rmse);
        metrics["rpe_trans_rmse"] = json!(m.rpe_trans_rmse);
        metrics["rpe_rot_rmse_deg"] = json!(m.rpe_rot_rmse_deg);
        metrics["matched_poses"] = json!(m.matched_poses);
        let pair = associate_and_align(&gt, &est, &tc)?;
        let g: Vec<_> = pair.gt.iter().map(|p| p.translation.vector).collect();
        let e: Vec<_> = pair.est.iter().map(|p| p.translation.vector).collect();
        let title = format!(
            "SLAM: ATE RMSE {:.4} m over {} poses",
            m.ate_rmse, m.matched_poses
        );
        let plot = a.out.join("trajectory_topdown.png");
        plot_trajectory_topdown(&plot, &g, &e, Plane::auto(&g), &title)
            .with_context(|| format!("writing {}", plot.display()))?;
    }
    let text = serde_json::to_string_pretty(&metrics)?;
    std::fs::write(a.out.join("metrics.json"), &text)?;
    println!("{text}");
    Ok(())
}
