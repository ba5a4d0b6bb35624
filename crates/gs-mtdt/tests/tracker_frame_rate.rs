//! The 2D tracker at a stream's frame rate: the thesis's per-frame motion noise and deletion
//! age hold at 10 frames/s; at 30 frames/s a person standing behind a passer-by for 0.8 s
//! keeps their id only when the tracker knows the rate.

use gs_core::{BBox, Detection2D, TrackId};
use gs_mtdt::{Tracker2d, TrackerConfig, REFERENCE_FPS};

/// Frames seen before and after the occlusion.
const SEEN: u32 = 30;
/// Frames hidden: 0.83 s at 30 frames/s.
const HIDDEN: u32 = 25;

/// A standing person's box with a detector's few pixels of jitter.
fn person(f: u32) -> Detection2D {
    let j = f64::from(f % 5) - 2.0;
    Detection2D {
        bbox: BBox::new(200.0 + j, 140.0 - j, 60.0, 175.0),
        score: 0.9,
        source: "test".into(),
    }
}

/// The ids visible on the person after `SEEN` frames of them.
fn watch(tr: &mut Tracker2d) -> Vec<TrackId> {
    let mut ids = Vec::new();
    for f in 0..SEEN {
        let (states, _) = tr.update(&[person(f)]);
        ids = states
            .iter()
            .filter(|s| s.is_visible())
            .map(|s| s.id)
            .collect();
    }
    ids
}

/// The person's ids before and after the occlusion.
fn ids_after_occlusion(cfg: TrackerConfig) -> (Vec<TrackId>, Vec<TrackId>) {
    let mut tr = Tracker2d::new(cfg);
    let before = watch(&mut tr);
    for _ in 0..HIDDEN {
        tr.update(&[]);
    }
    (before, watch(&mut tr))
}

#[test]
fn at_thirty_frames_a_second_a_person_hidden_for_most_of_a_second_keeps_their_id() {
    let at_30 = TrackerConfig {
        frame_rate: Some(30.0),
        ..TrackerConfig::default()
    };
    let (before, after) = ids_after_occlusion(at_30);
    assert_eq!(before.len(), 1);
    assert_eq!(after, before, "one identity through the occlusion");
    // The per-frame values as set (the thesis's 10 frames/s) lose them: a new identity.
    let (before, after) = ids_after_occlusion(TrackerConfig::default());
    assert_eq!(after.len(), 1);
    assert_ne!(after, before, "without the rate the person is someone new");
}

#[test]
fn the_reference_rate_changes_nothing_and_thirty_scales_noise_and_age() {
    let base = TrackerConfig::default();
    let at = |f| {
        TrackerConfig {
            frame_rate: Some(f),
            ..base.clone()
        }
        .at_frame_rate()
    };
    assert_eq!(
        at(REFERENCE_FPS),
        (base.kalman, base.invisible_for_too_long)
    );
    let (k, frames) = at(30.0);
    assert_eq!(frames, 3 * base.invisible_for_too_long);
    // Per second as uncertain as at 10 frames/s: position x 1/3, velocity x 1/27.
    assert!((k.motion_noise[0] * 3.0 - base.kalman.motion_noise[0]).abs() < 1e-9);
    assert!((k.motion_noise[1] * 27.0 - base.kalman.motion_noise[1]).abs() < 1e-9);
    assert_eq!(k.measurement_noise, base.kalman.measurement_noise);
    // A rate that is not one (0, NaN) leaves the values as set.
    assert_eq!(at(0.0), (base.kalman, base.invisible_for_too_long));
    assert_eq!(at(f64::NAN), (base.kalman, base.invisible_for_too_long));
}
