//! The simulator's loop flight: the loop is closed with edges that agree with the truth, and
//! the trajectory stays within centimetres with and without loop closure. (Loop closure
//! halved the ATE while tracking drifted 1.1 m over the lap; since the coarse pyramid levels
//! stopped taking the tilted floor for edges, tracking alone drifts millimetres.)

use gs_core::RgbdFrame;
use gs_eval::readers::StampedPose;
use gs_eval::{evaluate_trajectory, TrajectoryConfig};
use gs_sim::{SimConfig, Simulator};
use gs_slam::pose_graph::EdgeKind;
use gs_slam::{Slam, SlamConfig};

/// Every n-th frame of the 450 (keeps the debug test short; motion stays trackable).
const STEP: usize = 3;
/// At most 1 in this many frames may be lost.
const MAX_LOST_DEN: usize = 20;
/// Half resolution (320x240).
const SCALE: f64 = 0.5;

/// Largest ATE accepted, metres (measured 0.003-0.004 with and without loop closure).
const MAX_ATE: f64 = 0.02;
/// Largest error of a loop edge against the truth: translation (m), rotation (deg).
const MAX_LOOP_ERROR: (f64, f64) = (0.02, 1.0);

/// ATE, loops, lost frames and the worst loop edge's error against the truth.
fn run(frames: &[RgbdFrame], sim: &Simulator, cfg: &SlamConfig) -> (f64, usize, usize, (f64, f64)) {
    let mut slam = Slam::new(cfg, &sim.config().intrinsics).expect("slam");
    for f in frames {
        slam.process(f).expect("process");
    }
    let est: Vec<StampedPose> = StampedPose::tracked(slam.trajectory());
    let gt: Vec<StampedPose> = (0..sim.len())
        .step_by(STEP)
        .map(|i| StampedPose {
            timestamp: frames[i / STEP].timestamp_ns as f64 * 1e-9,
            pose: sim.pose(i),
        })
        .collect();
    let lost = gt.len() - est.len();
    let m = evaluate_trajectory(&gt, &est, &TrajectoryConfig::default()).expect("metrics");
    let seqs: Vec<u64> = slam.backend().keyframes().iter().map(|k| k.seq).collect();
    let mut worst = (0.0f64, 0.0f64);
    for e in slam
        .backend()
        .edges()
        .iter()
        .filter(|e| e.kind == EdgeKind::Loop)
    {
        // The simulator numbers frames from 1 (`seq = index + 1`).
        let pose = |kf: usize| sim.pose((seqs[kf] as usize).saturating_sub(1));
        let d = (pose(e.from).inverse() * pose(e.to)).inverse() * e.measurement;
        worst.0 = worst.0.max(d.translation.vector.norm());
        worst.1 = worst.1.max(d.rotation.angle().to_degrees());
    }
    (m.ate_rmse, slam.backend().loops(), lost, worst)
}

#[test]
fn the_loop_flight_closes_its_loop_correctly_and_stays_within_centimetres() {
    let sim = Simulator::new(SimConfig::loop_flight().scaled(SCALE)).expect("sim");
    let frames: Vec<RgbdFrame> = (0..sim.len())
        .step_by(STEP)
        .map(|i| sim.render(i).expect("render").frame)
        .collect();
    let on = SlamConfig::default();
    let mut off = on.clone();
    off.backend.loop_closure = false;
    let (ate_on, loops, lost, worst) = run(&frames, &sim, &on);
    let (ate_off, no_loops, _, _) = run(&frames, &sim, &off);
    eprintln!(
        "loop flight: ATE {ate_on:.4} m with loop closure ({loops} loops, {lost} lost, worst \
         loop edge {:.4} m {:.2} deg), {ate_off:.4} m without",
        worst.0, worst.1
    );
    // Frames facing the bare wall at the lap's far side were lost (7 of 150) until the floor
    // below it counted; the bound keeps a regression from going unnoticed.
    assert!(lost * MAX_LOST_DEN <= frames.len(), "{lost} lost frames");
    assert_eq!(no_loops, 0);
    assert!(loops > 0, "the loop was not closed");
    assert!(
        worst.0 <= MAX_LOOP_ERROR.0 && worst.1 <= MAX_LOOP_ERROR.1,
        "a loop edge is {worst:?} off the truth"
    );
    assert!(ate_on <= MAX_ATE, "ATE {ate_on} with loop closure");
    assert!(ate_off <= MAX_ATE, "ATE {ate_off} without");
}
