//! A camera tilted down over a hall whose walls are beyond the depth range: most of what it
//! sees with depth is floor at grazing angles. The coarse pyramid levels took that floor for
//! depth edges and every frame was lost from the second on; it must track.

use gs_eval::readers::StampedPose;
use gs_eval::{evaluate_trajectory, TrajectoryConfig};
use gs_sim::{SimConfig, Simulator};
use gs_slam::{Slam, SlamConfig};

/// Frames of the validation hall flown (every frame: 1 s at 30 fps).
const FRAMES: usize = 30;

fn fly(cfg: &SlamConfig) -> (usize, Option<f64>) {
    let sim = Simulator::new(SimConfig::validation_group()).expect("sim");
    let mut slam = Slam::new(cfg, &sim.config().intrinsics).expect("slam");
    let mut gt = Vec::new();
    let mut lost = 0;
    for i in 0..FRAMES {
        let f = sim.render(i).expect("render").frame;
        gt.push(StampedPose {
            timestamp: f.timestamp_ns as f64 * 1e-9,
            pose: sim.pose(i),
        });
        lost += usize::from(slam.process(&f).expect("process").pose.is_none());
    }
    let est: Vec<StampedPose> = StampedPose::tracked(slam.trajectory());
    let ate = evaluate_trajectory(&gt, &est, &TrajectoryConfig::default())
        .ok()
        .map(|m| m.ate_rmse);
    (lost, ate)
}

#[test]
fn a_camera_tilted_over_a_far_floor_tracks() {
    let (lost, ate) = fly(&SlamConfig::default());
    eprintln!("tilted floor: {lost} of {FRAMES} lost, ATE {ate:?}");
    assert_eq!(lost, 0, "frames lost");
    assert!(ate.is_some_and(|a| a < 0.05), "ATE {ate:?}");
}
