//! `groundstation eval ...`: offline evaluation (metrics as py-motmetrics and evo compute them).
//!
//! Adding a subcommand is a 2-line change here: one variant in [`EvalCommand`] whose args type
//! lives in the command's own module (e.g. `Mot(super::eval_mot::EvalMotArgs)`), and one arm in
//! [`run`] (e.g. `EvalCommand::Mot(a) => super::eval_mot::run(a)`), plus the `pub mod` line in
//! src/harness/mod.rs.

use anyhow::Context;
use clap::{Args, Subcommand};
use gs_eval::plots::{self, Plane};
use gs_eval::readers::{read_mot, read_tum};
use gs_eval::trajectory::{associate_and_align, TrajectoryConfig};
use gs_eval::{evaluate_mot_challenge, evaluate_trajectory, Mot2dConfig};
use std::path::PathBuf;

/// Arguments of `groundstation eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The evaluation to run.
    #[command(subcommand)]
    pub command: EvalCommand,
}

/// The evaluation subcommands.
#[derive(Debug, Subcommand)]
pub enum EvalCommand {
    /// ATE and RPE of a TUM trajectory against ground truth, as evo_ape/evo_rpe.
    Trajectory(TrajectoryArgs),
    /// CLEAR MOT + IDF1 of a MOTChallenge result file against ground truth, as py-motmetrics.
    MotMetrics(MotMetricsArgs),
    /// 3D people stage over a simulated TUM folder: 3D MOTA/MOTP, IDF1, switches, ms/frame.
    People3d(super::eval_people3d::EvalPeople3dArgs),
    /// 2D MTDT over a video against MOTChallenge gt: metrics.json, tracks.txt, overlays, plot.
    Mot(super::eval_mot::EvalMotArgs),
    /// RGB-D SLAM over a TUM or keyframe folder: metrics.json, trajectory.tum, plot, map.ply.
    Slam(super::eval_slam::EvalSlamArgs),
}

/// Runs one `eval` subcommand.
pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    match args.command {
        EvalCommand::Trajectory(a) => run_trajectory(a),
        EvalCommand::MotMetrics(a) => run_mot_metrics(a),
        EvalCommand::People3d(a) => super::eval_people3d::run(a),
        EvalCommand::Mot(a) => super::eval_mot::run(a),
        EvalCommand::Slam(a) => super::eval_slam::run(a),
    }
}

/// Arguments of `eval trajectory`.
#[derive(Debug, Args)]
pub struct TrajectoryArgs {
    /// Ground-truth trajectory (TUM: timestamp tx ty tz qx qy qz qw).
    #[arg(long)]
    pub gt: PathBuf,
    /// Estimated trajectory (TUM).
    #[arg(long)]
    pub est: PathBuf,
    /// Also write a top-down PNG of the aligned estimate against ground truth.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Largest timestamp difference of an associated pair, seconds.
    #[arg(long, default_value_t = TrajectoryConfig::default().max_time_diff)]
    pub max_time_diff: f64,
    /// Offset added to the estimate's timestamps, seconds.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub time_offset: f64,
    /// Do not align the estimate (ATE in the estimate's own frame).
    #[arg(long)]
    pub no_align: bool,
    /// Align with scale as well (Sim(3), for monocular estimates).
    #[arg(long)]
    pub correct_scale: bool,
    /// RPE step in associated poses.
    #[arg(long, default_value_t = TrajectoryConfig::default().rpe_delta)]
    pub delta: usize,
}

fn run_trajectory(a: TrajectoryArgs) -> anyhow::Result<()> {
    let gt = read_tum(&a.gt)?;
    let est = read_tum(&a.est)?;
    let cfg = TrajectoryConfig {
        max_time_diff: a.max_time_diff,
        time_offset: a.time_offset,
        align: !a.no_align,
        correct_scale: a.correct_scale,
        rpe_delta: a.delta,
    };
    let metrics = evaluate_trajectory(&gt, &est, &cfg)?;
    if let Some(plot) = &a.plot {
        let pair = associate_and_align(&gt, &est, &cfg)?;
        let g: Vec<_> = pair.gt.iter().map(|p| p.translation.vector).collect();
        let e: Vec<_> = pair.est.iter().map(|p| p.translation.vector).collect();
        let title = format!(
            "ATE RMSE {:.4} m over {} poses",
            metrics.ate_rmse, metrics.matched_poses
        );
        plots::plot_trajectory_topdown(plot, &g, &e, Plane::auto(&g), &title)
            .with_context(|| format!("writing {}", plot.display()))?;
    }
    println!("{}", serde_json::to_string(&metrics)?);
    Ok(())
}

/// Arguments of `eval mot-metrics`.
#[derive(Debug, Args)]
pub struct MotMetricsArgs {
    /// Ground truth (MOTChallenge gt.txt; rows with flag 0 are ignored).
    #[arg(long)]
    pub gt: PathBuf,
    /// Tracker output (MOTChallenge: frame,id,left,top,width,height,conf,...).
    #[arg(long)]
    pub tracks: PathBuf,
    /// Minimum IoU of a match.
    #[arg(long, default_value_t = Mot2dConfig::default().min_iou)]
    pub min_iou: f64,
    /// Also write the box-positions-over-time PNG of the tracks.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

fn run_mot_metrics(a: MotMetricsArgs) -> anyhow::Result<()> {
    let gt = read_mot(&a.gt)?;
    let tracks = read_mot(&a.tracks)?;
    let cfg = Mot2dConfig {
        min_iou: a.min_iou,
        ..Mot2dConfig::default()
    };
    let metrics = evaluate_mot_challenge(&gt, &tracks, &cfg)?;
    if let Some(plot) = &a.plot {
        let title = format!(
            "{}: MOTA {:.3}, IDF1 {:.3}",
            a.tracks.display(),
            metrics.mota,
            metrics.idf1
        );
        plots::plot_track_positions(plot, &plots::series_from_mot(&tracks), &title)
            .with_context(|| format!("writing {}", plot.display()))?;
    }
    println!("{}", serde_json::to_string(&metrics)?);
    Ok(())
}
