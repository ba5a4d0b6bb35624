//! PETS09-S2L1 (shared data; skipped with a note when absent), scored with gs-eval's CLEAR MOT
//! and IDF1: the person pipeline beats the classical blob pipeline on a slice, and the tracker
//! on det.txt alone reaches the targets over the whole sequence, thanks to appearance.

mod support;

use gs_mtdt::appearance::AppearanceConfig;
use gs_mtdt::Mtdt2dConfig;
use support::pets;

/// Frames of the slice (the first 40 train the background model).
const FRAMES: u64 = 150;
/// MOTA floor of the person pipeline on the slice (measured 0.709 with the defaults).
const MOTA_FLOOR: f64 = 0.65;
/// IDF1 floor of the person pipeline on the slice (measured 0.782 with the defaults).
const IDF1_FLOOR: f64 = 0.7;
/// The targets for tracking on det.txt alone (measured 0.677 / 0.619).
const EXTERNAL_MOTA: f64 = 0.65;
/// See [`EXTERNAL_MOTA`].
const EXTERNAL_IDF1: f64 = 0.60;

#[test]
fn person_pipeline_beats_classical_on_pets09_slice() {
    let Some(dir) = pets::pets_dir() else { return };
    let person = pets::run(&dir, Mtdt2dConfig::default(), FRAMES);
    let classical = pets::run(&dir, Mtdt2dConfig::classical(), FRAMES);
    assert_eq!(person.frames, FRAMES);
    eprintln!(
        "person MOTA {:.3} IDF1 {:.3} ({} rows); classical MOTA {:.3} IDF1 {:.3}",
        person.metrics.mota,
        person.metrics.idf1,
        person.rows.len(),
        classical.metrics.mota,
        classical.metrics.idf1
    );
    assert!(
        person.metrics.mota >= MOTA_FLOOR,
        "MOTA {}",
        person.metrics.mota
    );
    assert!(
        person.metrics.idf1 >= IDF1_FLOOR,
        "IDF1 {}",
        person.metrics.idf1
    );
    assert!(person.metrics.mota > classical.metrics.mota + 0.3);
    assert!(person.metrics.idf1 > classical.metrics.idf1);
}

#[test]
fn tracker_on_det_txt_reaches_the_targets_with_appearance() {
    let Some(dir) = pets::pets_dir() else { return };
    let with = pets::run(&dir, Mtdt2dConfig::external(), u64::MAX);
    let without = pets::run(
        &dir,
        Mtdt2dConfig {
            appearance: AppearanceConfig {
                enabled: false,
                ..AppearanceConfig::default()
            },
            ..Mtdt2dConfig::external()
        },
        u64::MAX,
    );
    eprintln!(
        "det.txt with appearance MOTA {:.3} IDF1 {:.3} IDSW {}; without MOTA {:.3} IDF1 {:.3} IDSW {}",
        with.metrics.mota,
        with.metrics.idf1,
        with.metrics.id_switches,
        without.metrics.mota,
        without.metrics.idf1,
        without.metrics.id_switches
    );
    assert!(with.metrics.mota >= EXTERNAL_MOTA, "{:?}", with.metrics);
    assert!(with.metrics.idf1 >= EXTERNAL_IDF1, "{:?}", with.metrics);
    assert!(with.metrics.idf1 > without.metrics.idf1 + 0.1);
    assert!(with.metrics.id_switches < without.metrics.id_switches);
}
