//! Issue 13: the 3D people chain on the simulator's validation family (`validation_arc`,
//! `validation_group`: other rooms, furniture, clothes, builds, still people and tilted
//! moving cameras), which nobody tuned on. The floors sit below the measured figures
//! (docs/BENCHMARKS.md) so that the test catches regressions, not noise; the full 300-frame
//! figures come from `cargo run -p gs-mtdt --example people3d_eval -- validation`.

mod support;

use gs_mtdt::people3d::People3dConfig;
use gs_sim::SimConfig;
use support::sim3d::{score_sequence, Served};

/// Lowest 3D MOTA accepted on each sequence's first 150 frames (measured 0.886 and 0.890).
const MOTA_FLOOR: f64 = 0.82;
/// Most false people per frame accepted.
const FP_PER_FRAME_CEILING: f64 = 0.3;
/// Largest mean head error, metres (the target 0.10 m).
const MOTP_CEILING_M: f64 = 0.10;
/// Most identity switches accepted.
const SWITCHES_CEILING: u64 = 4;

/// Frames of each sequence scored here (half of each, to keep the debug test short).
const FRAMES: usize = 150;

#[test]
fn validation_family_scores_hold() {
    for (name, sim) in SimConfig::validation_family() {
        let r = score_sequence(sim, FRAMES, People3dConfig::default(), Served::Confirmed);
        eprintln!("{name}: {}", r.line());
        assert!(r.mot.mota >= MOTA_FLOOR, "{name}: MOTA {}", r.mot.mota);
        assert!(
            r.fp_per_frame <= FP_PER_FRAME_CEILING,
            "{name}: {} false people/frame",
            r.fp_per_frame
        );
        assert!(r.mot.motp <= MOTP_CEILING_M, "{name}: MOTP {}", r.mot.motp);
        assert!(
            r.mot.id_switches <= SWITCHES_CEILING,
            "{name}: {} switches",
            r.mot.id_switches
        );
    }
}
