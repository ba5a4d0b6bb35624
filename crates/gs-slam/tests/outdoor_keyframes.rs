//! Bench finds' open-air yard, the stretch of drone A's lap where much of the view is far
//! ground: beyond the depth range, holes and edges lose a sixth of the pixels from every
//! alignment whatever the motion, so an overlap read as a share of all pixels fell below 0.7 a
//! frame after each keyframe and made a keyframe of every frame. Read as a share of what the
//! keyframe can match (`overlap_of_samplable`), only the drone's motion makes them.

use gs_eval::readers::StampedPose;
use gs_eval::{evaluate_trajectory, TrajectoryConfig};
use gs_sim::{SimConfig, Simulator};
use gs_slam::{Slam, SlamConfig};

/// The frames flown: the lap's far-ground stretch.
const FRAMES: std::ops::Range<usize> = 70..130;

/// Keyframes made, and the ATE, over `FRAMES`.
fn fly(cfg: &SlamConfig) -> (usize, f64) {
    let sim = Simulator::new(SimConfig::field_search()).expect("sim");
    let mut slam = Slam::new(cfg, &sim.config().intrinsics).expect("slam");
    let (mut keyframes, mut gt) = (0, Vec::new());
    for i in FRAMES {
        let f = sim.render(i).expect("render").frame;
        gt.push(StampedPose {
            timestamp: f.timestamp_ns as f64 * 1e-9,
            pose: sim.pose(i),
        });
        let out = slam.process(&f).expect("process");
        keyframes += usize::from(out.new_keyframe.is_some());
    }
    let est = StampedPose::tracked(slam.trajectory());
    let ate = evaluate_trajectory(&gt, &est, &TrajectoryConfig::default())
        .map_or(f64::INFINITY, |m| m.ate_rmse);
    (keyframes, ate)
}

#[test]
fn far_ground_does_not_make_every_frame_a_keyframe() {
    let (on, ate_on) = fly(&SlamConfig::default());
    let mut cfg = SlamConfig::default();
    cfg.frontend.overlap_of_samplable = false;
    let (off, ate_off) = fly(&cfg);
    eprintln!("yard keyframes: {on} (ATE {ate_on:.3} m) against what can match, {off} (ATE {ate_off:.3} m) against all pixels");
    assert!(on < off, "{on} keyframes with the ceiling, {off} without");
    assert!(
        ate_on <= ate_off.max(0.3),
        "ATE {ate_on} with the ceiling, {ate_off} without"
    );
}
