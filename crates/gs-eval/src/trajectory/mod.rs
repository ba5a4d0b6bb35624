//! Trajectory accuracy as evo computes it: timestamp association (`sync.associate_trajectories`),
//! SE(3) Umeyama alignment, absolute (ATE) and relative (RPE) pose errors.

pub mod associate;
pub mod ate;
pub mod rpe;
pub mod umeyama;

use crate::readers::StampedPose;
use crate::stats::ErrorStats;
use crate::{EvalError, Result};
use gs_core::Pose;
use serde::Serialize;

/// Parameters (defaults: `evo_ape tum --align` and `evo_rpe --delta 1 --delta_unit f`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryConfig {
    /// Largest |Δt| of an associated pair, seconds (evo's `--t_max_diff`).
    pub max_time_diff: f64,
    /// Added to the estimate's timestamps before association (evo's `--t_offset`).
    pub time_offset: f64,
    /// Align the estimate to the ground truth with Umeyama before ATE (`--align`).
    pub align: bool,
    /// Also estimate a scale (`--correct_scale`, Sim(3)).
    pub correct_scale: bool,
    /// RPE step in associated poses (`--delta N --delta_unit f`).
    pub rpe_delta: usize,
}

impl Default for TrajectoryConfig {
    fn default() -> Self {
        Self {
            max_time_diff: 0.01,
            time_offset: 0.0,
            align: true,
            correct_scale: false,
            rpe_delta: 1,
        }
    }
}

/// Everything `eval trajectory` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrajectoryMetrics {
    /// ATE RMSE, metres.
    pub ate_rmse: f64,
    /// RPE translation RMSE, metres.
    pub rpe_trans_rmse: f64,
    /// RPE rotation RMSE, degrees.
    pub rpe_rot_rmse_deg: f64,
    /// Associated pose pairs.
    pub matched_poses: usize,
    /// Full ATE statistics, metres.
    pub ate: ErrorStats,
    /// Full RPE translation statistics, metres.
    pub rpe_trans: ErrorStats,
    /// Full RPE rotation statistics, degrees.
    pub rpe_rot_deg: ErrorStats,
    /// Scale of the alignment (1 without `correct_scale`).
    pub alignment_scale: f64,
}

/// Ground-truth and estimated poses paired by timestamp, estimate aligned when asked.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignedPair {
    /// Ground-truth poses of the pairs.
    pub gt: Vec<Pose>,
    /// Estimated poses of the pairs, after alignment.
    pub est: Vec<Pose>,
    /// Alignment scale.
    pub scale: f64,
}

/// Associates and (optionally) aligns; fails when fewer than 3 pairs match.
pub fn associate_and_align(
    gt: &[StampedPose],
    est: &[StampedPose],
    cfg: &TrajectoryConfig,
) -> Result<AlignedPair> {
    let pairs = associate::associate_trajectories(gt, est, cfg.max_time_diff, cfg.time_offset);
    if pairs.len() < umeyama::MIN_POINTS {
        return Err(EvalError::Invalid(format!(
            "only {} poses associated within {} s (need {})",
            pairs.len(),
            cfg.max_time_diff,
            umeyama::MIN_POINTS
        )));
    }
    let gt_p: Vec<Pose> = pairs.iter().map(|&(i, _)| gt[i].pose).collect();
    let mut est_p: Vec<Pose> = pairs.iter().map(|&(_, j)| est[j].pose).collect();
    let mut scale = 1.0;
    if cfg.align {
        let x: Vec<_> = est_p.iter().map(|p| p.translation.vector).collect();
        let y: Vec<_> = gt_p.iter().map(|p| p.translation.vector).collect();
        let s = umeyama::umeyama(&x, &y, cfg.correct_scale)?;
        scale = s.scale;
        est_p = est_p.iter().map(|p| s.apply(p)).collect();
    }
    Ok(AlignedPair {
        gt: gt_p,
        est: est_p,
        scale,
    })
}

/// ATE and RPE of `est` against `gt`.
pub fn evaluate_trajectory(
    gt: &[StampedPose],
    est: &[StampedPose],
    cfg: &TrajectoryConfig,
) -> Result<TrajectoryMetrics> {
    let pair = associate_and_align(gt, est, cfg)?;
    let no_stats = |what: &str| EvalError::Invalid(format!("no finite {what} errors"));
    let ate = ErrorStats::from_values(&ate::ape_translation(&pair.gt, &pair.est))
        .ok_or_else(|| no_stats("ATE"))?;
    let rel = rpe::rpe(&pair.gt, &pair.est, cfg.rpe_delta);
    let trans: Vec<f64> = rel.iter().map(|e| e.translation).collect();
    let rot: Vec<f64> = rel.iter().map(|e| e.rotation_deg).collect();
    let rpe_trans = ErrorStats::from_values(&trans).ok_or_else(|| no_stats("RPE"))?;
    let rpe_rot_deg = ErrorStats::from_values(&rot).ok_or_else(|| no_stats("RPE"))?;
    Ok(TrajectoryMetrics {
        ate_rmse: ate.rmse,
        rpe_trans_rmse: rpe_trans.rmse,
        rpe_rot_rmse_deg: rpe_rot_deg.rmse,
        matched_poses: pair.gt.len(),
        ate,
        rpe_trans,
        rpe_rot_deg,
        alignment_scale: pair.scale,
    })
}
