//! One person, one track (module `people3d::same_person`): a standing person whose head
//! estimate drops to the shoulders in some frames (the head hidden behind someone) keeps
//! one id, two tracks that settle on one person become one, and two people standing
//! shoulder to shoulder stay two.

use gs_mtdt::people3d::appearance::Appearance;
use gs_mtdt::people3d::config::Tracker3dConfig;
use gs_mtdt::people3d::tracker3d::{Measurement3d, Tracker3d};
use nalgebra::Vector3;
use std::collections::BTreeSet;

/// Camera frame, y down: the floor is 1.5 m below the camera (n = -y, d = 1.5).
fn tracker(cfg: Tracker3dConfig) -> Tracker3d {
    let mut t = Tracker3d::new(cfg);
    t.set_floor(Vector3::new(0.0, -1.0, 0.0), 1.5);
    t
}

fn at(x: f64, height: f64, z: f64) -> Measurement3d {
    Measurement3d {
        head: Vector3::new(x, 1.5 - height, z),
        appearance: Appearance::from_colours(std::iter::once((&[40, 90, 170], 1.0))),
        confidence: 0.9,
    }
}

/// Confirmed ids over a standing person seen at the head, then at the head and (one frame
/// in three) only at the shoulders 0.35 m lower and 0.1 m aside.
fn dropping_head(cfg: Tracker3dConfig) -> (BTreeSet<u64>, usize) {
    let mut t = tracker(cfg);
    let (mut ids, mut unserved) = (BTreeSet::new(), 0);
    for f in 0..150 {
        let m = if f >= 30 && f % 3 == 0 {
            // What shows of a half-hidden person has other colours than the whole of them.
            Measurement3d {
                appearance: Appearance::from_colours(std::iter::once((&[200, 190, 60], 1.0))),
                ..at(0.1, 1.37, 3.0)
            }
        } else {
            at(0.0, 1.72, 3.0)
        };
        let out = t.update(&[m]);
        let served: Vec<_> = out.iter().filter(|s| s.confirmed).collect();
        ids.extend(served.iter().map(|s| s.id.0));
        if f >= 30 && served.is_empty() {
            unserved += 1;
        }
    }
    (ids, unserved)
}

#[test]
fn a_person_whose_head_estimate_drops_keeps_one_id_and_is_served_every_frame() {
    let (ids, unserved) = dropping_head(Tracker3dConfig::default());
    assert_eq!(ids.len(), 1, "{ids:?}");
    assert_eq!(unserved, 0);
    // Without the rule the shoulder frames leave the person unserved or start someone new.
    let off = Tracker3dConfig {
        same_person_radius: 0.0,
        ..Tracker3dConfig::default()
    };
    let (ids, unserved) = dropping_head(off);
    assert!(ids.len() > 1 || unserved >= 30, "{ids:?} {unserved}");
}

#[test]
fn two_tracks_settled_on_one_person_become_one() {
    let cfg = Tracker3dConfig::default();
    let frames = cfg.same_person_frames as usize;
    let mut t = tracker(cfg);
    // Head and shoulders of one person detected in every frame: both validate at first.
    let mut live = 0;
    for _ in 0..3 * frames {
        let out = t.update(&[at(0.0, 1.72, 3.0), at(0.06, 1.40, 3.0)]);
        live = out.iter().filter(|s| s.confirmed).count();
    }
    assert_eq!(live, 1, "one person, one served track");
}

#[test]
fn two_people_shoulder_to_shoulder_stay_two() {
    let mut t = tracker(Tracker3dConfig::default());
    let mut ids = BTreeSet::new();
    let mut served = Vec::new();
    for _ in 0..100 {
        // Heads 0.30 m apart across the floor, one 0.15 m shorter.
        let out = t.update(&[at(-0.15, 1.76, 3.0), at(0.15, 1.61, 3.0)]);
        let s: Vec<u64> = out.iter().filter(|s| s.confirmed).map(|s| s.id.0).collect();
        served.push(s.len());
        ids.extend(s);
    }
    assert_eq!(ids.len(), 2, "{ids:?}");
    assert!(served[10..].iter().all(|n| *n == 2), "{served:?}");
}

/// Most confirmed tracks at once over a person detected at the head and, in every frame, a
/// second time at the shoulder 0.18 m aside and 0.32 m lower.
fn most_tracks_at_once(one_head_per_spot: bool) -> usize {
    let mut t = tracker(Tracker3dConfig {
        one_head_per_spot,
        ..Tracker3dConfig::default()
    });
    (0..60)
        .map(|_| {
            let out = t.update(&[at(0.0, 1.72, 3.0), at(0.12, 1.40, 3.13)]);
            out.iter().filter(|s| s.confirmed).count()
        })
        .max()
        .unwrap_or(0)
}

#[test]
fn a_second_piece_under_a_head_never_becomes_a_person() {
    assert_eq!(most_tracks_at_once(true), 1);
    // Without the rule the shoulder is a second person until the two tracks merge.
    assert!(most_tracks_at_once(false) > 1);
}
