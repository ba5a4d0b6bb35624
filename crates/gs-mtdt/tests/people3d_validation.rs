//! Issue 13: the 3D people chain on the simulator's validation family (`validation_arc`,
//! `validation_group`: other rooms, furniture, clothes, builds, still people and tilted
//! moving cameras; diagnosed on since, a development set now) and its hold-out family
//! (`holdout_dolly`, `holdout_pan`: scored only). The floors sit below the measured figures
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

/// Scores each sequence's first `FRAMES` frames and holds them to the floors.
fn assert_scores(family: Vec<(&str, SimConfig)>, mota: f64, fp: f64, switches: u64) {
    for (name, sim) in family {
        let r = score_sequence(sim, FRAMES, People3dConfig::default(), Served::Confirmed);
        eprintln!("{name}: {}", r.line());
        assert!(r.mot.mota >= mota, "{name}: MOTA {}", r.mot.mota);
        assert!(
            r.fp_per_frame <= fp,
            "{name}: {} false people/frame",
            r.fp_per_frame
        );
        assert!(r.mot.motp <= MOTP_CEILING_M, "{name}: MOTP {}", r.mot.motp);
        assert!(
            r.mot.id_switches <= switches,
            "{name}: {} switches",
            r.mot.id_switches
        );
    }
}

#[test]
fn validation_family_scores_hold() {
    assert_scores(
        SimConfig::validation_family(),
        MOTA_FLOOR,
        FP_PER_FRAME_CEILING,
        SWITCHES_CEILING,
    );
}

/// Hold-out floors (first 150 frames, measured 2026-12-25: dolly MOTA 0.828, 0 switches,
/// 0.23 false people per frame; pan 0.843, 3 switches, 0.21): the hold-out family is scored
/// only, never tuned on; these floors catch a regression that shows there first.
const HOLDOUT_MOTA_FLOOR: f64 = 0.78;
/// Most false people per frame accepted on the hold-out (nearly all on barely seen people).
const HOLDOUT_FP_CEILING: f64 = 0.3;
/// Most identity switches accepted on the hold-out.
const HOLDOUT_SWITCHES_CEILING: u64 = 5;

#[test]
fn holdout_family_scores_hold() {
    assert_scores(
        SimConfig::holdout_family(),
        HOLDOUT_MOTA_FLOOR,
        HOLDOUT_FP_CEILING,
        HOLDOUT_SWITCHES_CEILING,
    );
}
