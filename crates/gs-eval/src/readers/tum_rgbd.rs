//! TUM RGB-D folders (`rgb.txt`, `depth.txt`, optional `groundtruth.txt`), with the colour/depth
//! association of TUM's `associate.py` (pairs closer than 0.02 s, closest first, each used once),
//! and a loader that also accepts the keyframe layout.

use super::text::{data_lines, read_text};
use super::tum::{read_tum, StampedPose};
use crate::trajectory::associate::associate;
use crate::{EvalError, Result};
use gs_core::Pose;
use std::path::{Path, PathBuf};

/// associate.py's default `--max_difference`, seconds.
pub const RGB_DEPTH_MAX_DT: f64 = 0.02;
/// evo's default association window for ground truth, seconds.
pub const GT_MAX_DT: f64 = 0.01;
/// Depth scale of TUM RGB-D PNGs (value / 5000 = metres).
pub const TUM_DEPTH_SCALE: f64 = 5000.0;

/// One RGB-D frame on disk.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbdFrameRef {
    /// Timestamp of the colour image, seconds.
    pub timestamp: f64,
    /// Colour image file.
    pub rgb: PathBuf,
    /// Depth image file (16-bit PNG).
    pub depth: PathBuf,
    /// Ground-truth T_world_cam, when the folder has one near this timestamp.
    pub gt_pose: Option<Pose>,
}

/// An RGB-D sequence on disk.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbdSequence {
    /// Frames in time order.
    pub frames: Vec<RgbdFrameRef>,
    /// Depth value per metre.
    pub depth_scale: f64,
    /// The ground-truth trajectory file, when there is one.
    pub groundtruth: Option<PathBuf>,
}

/// Reads a `timestamp filename` list (rgb.txt / depth.txt).
fn read_list(dir: &Path, name: &str) -> Result<Vec<(f64, PathBuf)>> {
    let path = dir.join(name);
    let text = read_text(&path)?;
    data_lines(&text)
        .map(|(line, f)| {
            if f.len() < 2 {
                return Err(EvalError::parse(
                    &path,
                    line,
                    "expected `timestamp filename`",
                ));
            }
            let t = f[0]
                .parse::<f64>()
                .map_err(|_| EvalError::parse(&path, line, "bad timestamp"))?;
            Ok((t, dir.join(f[1])))
        })
        .collect()
}

/// Greedy closest-first one-to-one association of two time lists within `max_dt`
/// (associate.py); returns index pairs sorted by the first list.
pub fn associate_unique(a: &[f64], b: &[f64], max_dt: f64) -> Vec<(usize, usize)> {
    let mut sorted_b: Vec<(f64, usize)> = b.iter().copied().zip(0..).collect();
    sorted_b.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut candidates = Vec::new();
    for (i, &ta) in a.iter().enumerate() {
        let lo = sorted_b.partition_point(|(t, _)| *t < ta - max_dt);
        for &(tb, j) in sorted_b[lo..].iter().take_while(|(t, _)| *t <= ta + max_dt) {
            if (ta - tb).abs() < max_dt {
                candidates.push(((ta - tb).abs(), i, j));
            }
        }
    }
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
    let (mut used_a, mut used_b) = (vec![false; a.len()], vec![false; b.len()]);
    let mut pairs = Vec::new();
    for (_, i, j) in candidates {
        if !used_a[i] && !used_b[j] {
            used_a[i] = true;
            used_b[j] = true;
            pairs.push((i, j));
        }
    }
    pairs.sort_unstable();
    pairs
}

/// Reads a TUM RGB-D folder: associated colour/depth pairs, ground truth attached (nearest
/// within 0.01 s) when `groundtruth.txt` exists.
pub fn read_tum_rgbd_folder(dir: &Path) -> Result<RgbdSequence> {
    let rgb = read_list(dir, "rgb.txt")?;
    let depth = read_list(dir, "depth.txt")?;
    let ta: Vec<f64> = rgb.iter().map(|r| r.0).collect();
    let tb: Vec<f64> = depth.iter().map(|d| d.0).collect();
    let mut frames: Vec<RgbdFrameRef> = associate_unique(&ta, &tb, RGB_DEPTH_MAX_DT)
        .into_iter()
        .map(|(i, j)| RgbdFrameRef {
            timestamp: rgb[i].0,
            rgb: rgb[i].1.clone(),
            depth: depth[j].1.clone(),
            gt_pose: None,
        })
        .collect();
    let gt_path = dir.join("groundtruth.txt");
    let groundtruth = if gt_path.is_file() {
        let gt: Vec<StampedPose> = read_tum(&gt_path)?;
        let stamps: Vec<f64> = frames.iter().map(|f| f.timestamp).collect();
        let gt_stamps: Vec<f64> = gt.iter().map(|p| p.timestamp).collect();
        for (i, j) in associate(&stamps, &gt_stamps, GT_MAX_DT, 0.0) {
            frames[i].gt_pose = Some(gt[j].pose);
        }
        Some(gt_path)
    } else {
        None
    };
    Ok(RgbdSequence {
        frames,
        depth_scale: TUM_DEPTH_SCALE,
        groundtruth,
    })
}

/// Reads either layout: a TUM RGB-D folder (has rgb.txt) or the keyframe layout
/// (raw_imgs/, depth_imgs/, truth_cam_poses.txt).
pub fn read_rgbd_folder(dir: &Path) -> Result<RgbdSequence> {
    if dir.join("rgb.txt").is_file() {
        read_tum_rgbd_folder(dir)
    } else if dir.join("truth_cam_poses.txt").is_file() || dir.join("raw_imgs").is_dir() {
        super::keyframes::read_keyframe_folder(dir)
    } else {
        Err(EvalError::Invalid(format!(
            "{}: neither a TUM RGB-D folder (rgb.txt) nor a keyframe folder (raw_imgs/)",
            dir.display()
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unique_association_takes_closest_pairs_first() {
        let a = [1.0, 1.012, 2.0, 3.0];
        let b = [1.005, 2.03, 2.999];
        // 1.012 loses 1.005 to the closer 1.0; 2.0 has nothing within 0.02 s.
        assert_eq!(associate_unique(&a, &b, 0.02), vec![(0, 0), (3, 2)]);
    }

    #[test]
    fn reads_a_tum_folder_with_ground_truth() {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = dir.path();
        std::fs::write(d.join("rgb.txt"), "# rgb\n1.00 rgb/1.png\n2.00 rgb/2.png\n").expect("w");
        std::fs::write(d.join("depth.txt"), "1.01 depth/1.png\n2.5 depth/2.png\n").expect("w");
        std::fs::write(d.join("groundtruth.txt"), "1.005 1 2 3 0 0 0 1\n").expect("w");
        let seq = read_rgbd_folder(d).expect("reads");
        assert_eq!(seq.frames.len(), 1);
        assert_eq!(seq.frames[0].depth, d.join("depth/1.png"));
        let gt = seq.frames[0].gt_pose.expect("gt attached");
        assert_eq!(gt.translation.vector.z, 3.0);
        assert!(read_rgbd_folder(&d.join("nope")).is_err());
    }
}
