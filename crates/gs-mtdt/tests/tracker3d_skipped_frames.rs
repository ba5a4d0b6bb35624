//! The 3D tracker when its stage skips frames: told how many stream frames went by unseen,
//! it predicts a walker across them and removes a lost person after the same time.

use gs_mtdt::people3d::appearance::Appearance;
use gs_mtdt::people3d::config::Tracker3dConfig;
use gs_mtdt::people3d::tracker3d::{Measurement3d, TrackStatus, Tracker3d};
use nalgebra::Vector3;

/// Walking speed, metres per stream frame (1.5 m/s at 30 frames/s).
const STEP_M: f64 = 0.05;

fn walker(f: u32) -> Measurement3d {
    Measurement3d {
        head: Vector3::new(-1.5 + STEP_M * f64::from(f), -0.3, 3.0),
        appearance: Appearance::from_colours(std::iter::once((&[200, 30, 30], 1.0))),
        confidence: 0.9,
    }
}

/// Processes every frame for a second, then every fourth one; `tell` says whether the
/// tracker is told of the three skipped each time. Returns how many tracks the walker got
/// and the last velocity (m/s).
fn walk(tell: bool) -> (usize, f64) {
    let mut tr = Tracker3d::new(Tracker3dConfig::default());
    let mut ids = std::collections::BTreeSet::new();
    let mut vx = 0.0;
    for f in (0..30).chain((33..90).step_by(4)) {
        if tell && f > 30 {
            tr.skip_frames(3);
        }
        let out = tr.update(&[walker(f)]);
        for s in out.iter().filter(|s| s.detection.is_some()) {
            ids.insert(s.id);
            vx = s.velocity.x;
        }
    }
    (ids.len(), vx)
}

#[test]
fn told_of_the_skipped_frames_a_walker_keeps_one_id_and_its_speed() {
    let (ids, vx) = walk(true);
    assert_eq!(ids, 1, "one walker, one id");
    assert!((vx - 1.5).abs() < 0.15, "velocity {vx} m/s");
    // Not told, the 0.2 m steps look like 4x the speed and outrun the gate.
    let (ids, vx) = walk(false);
    eprintln!("not told: {ids} ids, {vx:.2} m/s");
    assert!(
        ids > 1 || (vx - 1.5).abs() > 0.5,
        "not told: {ids} ids, {vx} m/s"
    );
}

#[test]
fn a_lost_person_is_removed_after_the_same_number_of_stream_frames() {
    let cfg = Tracker3dConfig::default();
    let remove_after = cfg.remove_after;
    let mut tr = Tracker3d::new(cfg);
    for f in 0..30 {
        tr.update(&[walker(f)]);
    }
    let out = tr.update(&[]);
    assert_eq!(out.first().map(|s| s.status), Some(TrackStatus::Validated));
    // One frame in three processed: removed once the stream frames unseen pass the age,
    // after a third as many updates.
    let mut unseen = 1;
    loop {
        tr.skip_frames(2);
        unseen += 3;
        if tr.update(&[]).is_empty() {
            break;
        }
        assert!(unseen <= remove_after, "kept {unseen} frames unseen");
    }
    assert!(
        unseen > remove_after && unseen <= remove_after + 3,
        "removed after {unseen}"
    );
}

#[test]
fn a_huge_skip_ends_every_track_without_overflowing() {
    let mut tr = Tracker3d::new(Tracker3dConfig::default());
    for f in 0..30 {
        tr.update(&[walker(f)]);
    }
    tr.skip_frames(u32::MAX);
    tr.skip_frames(u32::MAX);
    assert!(tr.update(&[]).is_empty());
    assert_eq!(tr.update(&[walker(0)]).len(), 1);
}
