//! A drone flying forth and back over one stretch of path: the map grows with the ground it
//! sees, not with the flight time. Tracking comes back to the keyframes of the first pass
//! instead of making new ones next to them.

use gs_eval::readers::StampedPose;
use gs_eval::{evaluate_trajectory, TrajectoryConfig};
use gs_sim::{SimConfig, Simulator};
use gs_slam::{Slam, SlamConfig};

/// Frames of one pass (2 s of the loop flight at 30 fps).
const PASS: usize = 60;
/// Passes flown (forth, back, forth).
const PASSES: usize = 3;
/// Half resolution keeps the debug test short (the keyframe rules are metric).
const SCALE: f64 = 0.5;

/// Keyframes after each pass, and the ATE over the whole flight.
fn fly(cfg: &SlamConfig) -> (Vec<usize>, f64) {
    let sim = Simulator::new(SimConfig::loop_flight().scaled(SCALE)).expect("sim");
    let mut slam = Slam::new(cfg, &sim.config().intrinsics).expect("slam");
    let (period, mut gt, mut per_pass) = (2 * PASS - 2, Vec::new(), Vec::new());
    for k in 0..PASSES * PASS {
        let i = if k % period < PASS {
            k % period
        } else {
            period - k % period
        };
        let mut f = sim.render(i).expect("render").frame;
        f.seq = k as u64;
        f.timestamp_ns = (k as f64 * 1e9 / 30.0) as i64;
        gt.push(StampedPose {
            timestamp: f.timestamp_ns as f64 * 1e-9,
            pose: sim.pose(i),
        });
        slam.process(&f).expect("process");
        if (k + 1) % PASS == 0 {
            per_pass.push(slam.backend().keyframes().len());
        }
    }
    let est = StampedPose::tracked(slam.trajectory());
    assert_eq!(est.len(), gt.len(), "frames lost");
    let m = evaluate_trajectory(&gt, &est, &TrajectoryConfig::default()).expect("metrics");
    (per_pass, m.ate_rmse)
}

#[test]
fn flying_over_mapped_ground_reuses_its_keyframes() {
    let (kfs, ate) = fly(&SlamConfig::default());
    let mut never = SlamConfig::default();
    never.frontend.reuse_candidates = 0;
    let (kfs_new, ate_new) = fly(&never);
    eprintln!("revisit: keyframes {kfs:?} ATE {ate:.4} m; without reuse {kfs_new:?} {ate_new:.4}");
    // The second and third passes add at most a tenth of the first pass's keyframes ...
    let first = kfs[0];
    assert!(
        kfs[PASSES - 1] * 10 <= first * 11,
        "keyframes per pass {kfs:?}"
    );
    // ... where making a new one each time grows the map with every pass.
    assert!(kfs_new[PASSES - 1] >= 2 * kfs_new[0], "{kfs_new:?}");
    // Accuracy holds: within a centimetre, and no worse than without reuse by more than 1 mm.
    assert!(ate <= 0.01, "ATE {ate}");
    assert!(ate <= ate_new + 0.001, "ATE {ate} vs {ate_new}");
}
