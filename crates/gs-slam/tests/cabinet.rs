//! Frontend + backend over the real TUM fr3/cabinet keyframes: ATE against ground truth.

use gs_core::{ColorImage, DepthImage, Intrinsics, RgbdFrame};
use gs_eval::readers::{read_rgbd_folder, StampedPose};
use gs_eval::{evaluate_trajectory, TrajectoryConfig};
use gs_slam::{Slam, SlamConfig, TrackingState};
use std::path::PathBuf;

fn data_dir() -> PathBuf {
    let base = std::env::var("GS_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|_| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        });
    base.join("tum-fr3-cabinet-keyframes")
}

fn fr3() -> Intrinsics {
    Intrinsics {
        fx: 535.4,
        fy: 539.2,
        cx: 320.1,
        cy: 247.6,
        width: 640,
        height: 480,
        distortion: None,
    }
}

#[test]
fn cabinet_keyframes_ate_below_target() {
    let dir = data_dir();
    if !dir.is_dir() {
        eprintln!("skipping: {} not found", dir.display());
        return;
    }
    let seq = read_rgbd_folder(&dir).expect("dataset");
    let mut slam = Slam::new(&SlamConfig::default(), &fr3()).expect("slam");
    let mut gt = Vec::new();
    let mut front = Vec::new();
    let mut lost = Vec::new();
    for (i, f) in seq.frames.iter().enumerate() {
        let rgb = image::open(&f.rgb).expect("rgb").into_rgb8();
        let d = image::open(&f.depth).expect("depth").into_luma16();
        let (w, h) = rgb.dimensions();
        let frame = RgbdFrame {
            seq: i as u64,
            timestamp_ns: (f.timestamp * 1e9).round() as i64,
            color: ColorImage::new(w, h, rgb.into_raw()).expect("rgb"),
            depth: Some(
                DepthImage::new(w, h, d.into_raw(), seq.depth_scale as f32).expect("depth"),
            ),
            pose_hint: None,
            gps: None,
            attitude: None,
            height_agl: None,
        };
        let out = slam.process(&frame).expect("process");

        if out.state == TrackingState::Lost {
            lost.push(i);
        }
        if let Some(p) = out.pose {
            front.push(StampedPose {
                timestamp: f.timestamp,
                pose: p,
            });
        }
        if let Some(p) = f.gt_pose {
            gt.push(StampedPose {
                timestamp: f.timestamp,
                pose: p,
            });
        }
    }
    let est: Vec<StampedPose> = StampedPose::tracked(slam.trajectory());
    let m = evaluate_trajectory(&gt, &est, &TrajectoryConfig::default()).expect("metrics");
    let mf = evaluate_trajectory(&gt, &front, &TrajectoryConfig::default()).expect("metrics");
    eprintln!(
        "frontend only: ATE {:.4} m, RPE {:.4} m {:.3} deg",
        mf.ate_rmse, mf.rpe_trans_rmse, mf.rpe_rot_rmse_deg
    );
    eprintln!(
        "cabinet: ATE {:.4} m, RPE {:.4} m {:.3} deg, {} poses, {} loops, {} keyframes",
        m.ate_rmse,
        m.rpe_trans_rmse,
        m.rpe_rot_rmse_deg,
        m.matched_poses,
        slam.backend().loops(),
        slam.backend().keyframes().len()
    );
    assert!(lost.is_empty(), "lost frames {lost:?}");
    assert_eq!(m.matched_poses, seq.frames.len());
    // Issue 5's targets: ATE <= 0.15 m (stretch 0.05 m), RPE <= 0.03 m and 1.5 deg.
    assert!(m.ate_rmse < 0.05, "ATE {}", m.ate_rmse);
    assert!(m.rpe_trans_rmse <= 0.03, "RPE {} m", m.rpe_trans_rmse);
    assert!(m.rpe_rot_rmse_deg <= 1.5, "RPE {} deg", m.rpe_rot_rmse_deg);
}
