//! PETS09-S2L1 (shared data; skipped with a note when absent): the person pipeline beats the
//! classical blob pipeline on the first 100 frames, scored with gs-eval's CLEAR MOT.

mod support;

use gs_mtdt::Mtdt2dConfig;
use support::pets;

/// Frames of the slice (the first 40 train the background model).
const FRAMES: u64 = 100;
/// MOTA floor of the person pipeline on the slice (measured 0.51 with the defaults).
const MOTA_FLOOR: f64 = 0.4;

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
    assert!(person.metrics.mota > classical.metrics.mota + 0.3);
    assert!(person.metrics.idf1 > classical.metrics.idf1);
}
