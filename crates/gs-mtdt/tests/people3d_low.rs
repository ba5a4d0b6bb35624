//! Sitting and lying people kept by the 3D chain (issue 13 item 5, issue 12 item 5): low
//! clusters that the pose network finds a body in become people with their posture.
//!
//!     cargo test --release -p gs-mtdt --test people3d_low -- --nocapture

mod support;

use gs_mtdt::skeleton::PoseNet;
use support::low3d::score;

fn net() -> PoseNet {
    support::pose_net()
}

/// Passes over each posture scene (2 s of panning camera, 1.5 s of still camera).
const LOOPS: usize = 3;

fn report(name: &str, passes: &[support::low3d::LowScore]) {
    for (i, p) in passes.iter().enumerate() {
        eprintln!("{name} pass {}: {}", i + 1, p.line());
    }
}

#[test]
fn sitting_and_lying_people_are_kept_with_their_posture() {
    let without = score(gs_sim::SimConfig::postures_a(), 1, None);
    report("postures_a (tuning), no pose net", &without);
    let a = score(gs_sim::SimConfig::postures_a(), LOOPS, Some(net()));
    report("postures_a (tuning)", &a);
    let b = score(gs_sim::SimConfig::postures_b(), LOOPS, Some(net()));
    report("postures_b (validation)", &b);
    // Without the network no one low is found; standing people are found either way.
    assert_eq!(
        without[0].recall("lying") + without[0].recall("sitting"),
        0.0
    );
    // Floors on the last pass, once every place had its first checks (measured 2026-12-18:
    // A, tuned on, lying 1.000 / sitting 1.000; B, never tuned on, 1.000 / 0.800; every
    // posture served labelled right).
    for (passes, floor) in [(&a, FLOOR_A), (&b, FLOOR_B)] {
        let last = passes.last().expect("passes");
        for p in ["lying", "sitting"] {
            assert!(last.recall(p) >= floor, "{p}: {}", last.line());
            assert!(last.labelled(p) >= LABELLED_FLOOR, "{p}: {}", last.line());
        }
        assert!(last.recall("standing") >= 0.9, "{}", last.line());
        // Nothing far from every person is taken for one.
        assert!(passes.iter().all(|p| p.objects == 0), "{}", last.line());
    }
}

/// Floor of the share of frames a low person is served on, tuned family.
const FLOOR_A: f64 = 0.9;
/// See [`FLOOR_A`], validation family.
const FLOOR_B: f64 = 0.7;
/// Floor of the share of served low people labelled with their true posture.
const LABELLED_FLOOR: f64 = 0.9;
