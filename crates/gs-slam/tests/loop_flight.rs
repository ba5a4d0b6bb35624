//! The simulator's loop flight: the loop is closed, and loop closure at least halves the ATE.

use gs_core::RgbdFrame;
use gs_eval::readers::StampedPose;
use gs_eval::{evaluate_trajectory, TrajectoryConfig};
use gs_sim::{SimConfig, Simulator};
use gs_slam::{Slam, SlamConfig};

/// Every n-th frame of the 450 (keeps the debug test short; motion stays trackable).
const STEP: usize = 3;
/// At most 1 in this many frames may be lost.
const MAX_LOST_DEN: usize = 20;
/// Half resolution (320x240).
const SCALE: f64 = 0.5;

fn run(frames: &[RgbdFrame], sim: &Simulator, cfg: &SlamConfig) -> (f64, usize, usize) {
    let mut slam = Slam::new(cfg, &sim.config().intrinsics).expect("slam");
    for f in frames {
        slam.process(f).expect("process");
    }
    let est: Vec<StampedPose> = slam
        .trajectory()
        .into_iter()
        .filter_map(|(t, p)| {
            p.map(|pose| StampedPose {
                timestamp: t as f64 * 1e-9,
                pose,
            })
        })
        .collect();
    let gt: Vec<StampedPose> = (0..sim.len())
        .step_by(STEP)
        .map(|i| StampedPose {
            timestamp: frames[i / STEP].timestamp_ns as f64 * 1e-9,
            pose: sim.pose(i),
        })
        .collect();
    let lost = gt.len() - est.len();
    let m = evaluate_trajectory(&gt, &est, &TrajectoryConfig::default()).expect("metrics");
    (m.ate_rmse, slam.backend().loops(), lost)
}

#[test]
fn loop_closure_halves_the_loop_flight_ate() {
    let sim = Simulator::new(SimConfig::loop_flight().scaled(SCALE)).expect("sim");
    let frames: Vec<RgbdFrame> = (0..sim.len())
        .step_by(STEP)
        .map(|i| sim.render(i).expect("render").frame)
        .collect();
    let on = SlamConfig::default();
    let mut off = on.clone();
    off.backend.loop_closure = false;
    let (ate_on, loops, lost) = run(&frames, &sim, &on);
    let (ate_off, no_loops, _) = run(&frames, &sim, &off);
    eprintln!(
        "loop flight: ATE {ate_on:.4} m with loop closure ({loops} loops, {lost} lost), \
         {ate_off:.4} m without"
    );
    // Known gap: a few frames facing a bare wall at the lap's far side are lost (reported, and
    // recovered by relocalisation); the bound keeps that from growing unnoticed.
    assert!(lost * MAX_LOST_DEN <= frames.len(), "{lost} lost frames");
    assert_eq!(no_loops, 0);
    assert!(loops > 0, "the loop was not closed");
    assert!(
        ate_on <= 0.5 * ate_off,
        "ATE {ate_on} with vs {ate_off} without"
    );
}
