//! The keyframe layout of ../shared/data/tum-fr3-cabinet-keyframes: `raw_imgs/NNNN_rgb_raw.jpg`,
//! `depth_imgs/NNNN_depth_raw.png` (value / 5000 = metres) and `truth_cam_poses.txt`, whose
//! line N (TUM order, tab-separated) is the T_world_cam of image N.

use super::tum::read_tum;
use super::tum_rgbd::{RgbdFrameRef, RgbdSequence, TUM_DEPTH_SCALE};
use crate::{EvalError, Result};
use std::path::Path;

/// Ground-truth file of the layout.
pub const POSES_FILE: &str = "truth_cam_poses.txt";

/// Reads a keyframe folder; every pose line must have its two images.
pub fn read_keyframe_folder(dir: &Path) -> Result<RgbdSequence> {
    let poses_path = dir.join(POSES_FILE);
    let poses = read_tum(&poses_path)?;
    let frames = poses
        .iter()
        .enumerate()
        .map(|(n, p)| {
            let rgb = dir.join("raw_imgs").join(format!("{n:04}_rgb_raw.jpg"));
            let depth = dir.join("depth_imgs").join(format!("{n:04}_depth_raw.png"));
            if !rgb.is_file() || !depth.is_file() {
                return Err(EvalError::Invalid(format!(
                    "{}: keyframe {n} lacks {} or {}",
                    dir.display(),
                    rgb.display(),
                    depth.display()
                )));
            }
            Ok(RgbdFrameRef {
                timestamp: p.timestamp,
                rgb,
                depth,
                gt_pose: Some(p.pose),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(RgbdSequence {
        frames,
        depth_scale: TUM_DEPTH_SCALE,
        groundtruth: Some(poses_path),
    })
}
