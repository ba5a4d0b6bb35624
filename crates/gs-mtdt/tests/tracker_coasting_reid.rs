//! Re-identifying a coasting track while the camera moves (`ReidConfig::coasting`): a
//! person hidden behind someone for 1.5 s comes out where the drone's turn has moved them in
//! the image, far outside the track's gate. While the camera moves
//! the track takes them back (same id, still confirmed); from a still camera (the thesis's
//! tracker, PETS09) a new identity starts, as before.

use gs_core::{BBox, Detection2D, TrackId};
use gs_mtdt::appearance::Histogram;
use gs_mtdt::{Tracker2d, TrackerConfig};

/// Frames walking before the occlusion, and hidden (1.5 s at 30 frames/s).
const WALK: u32 = 30;
const HIDDEN: u32 = 45;
/// How far the camera's turn moved them in the image meanwhile, pixels.
const SHIFT_PX: f64 = 250.0;

fn at(x: f64) -> Detection2D {
    Detection2D {
        bbox: BBox::new(x, 140.0, 60.0, 175.0),
        score: 0.9,
        source: "test".into(),
    }
}

/// The person's clothes; what shows when they come out differs a little (a partial view).
fn look(shift: f32) -> Histogram {
    let mut v = vec![0.02f32; 16];
    v[3] = 0.4 - shift;
    v[9] = 0.32 + shift;
    let sum: f32 = v.iter().sum();
    Histogram(v.into_iter().map(|x| x / sum).collect())
}

/// Ids confirmed on the person before the occlusion and in the frame they come back.
fn run(moving: bool, gate: f64) -> (Vec<TrackId>, Vec<TrackId>) {
    let mut cfg = TrackerConfig {
        frame_rate: Some(30.0),
        ..TrackerConfig::default()
    };
    cfg.reid.coasting_gate = gate;
    let mut tr = Tracker2d::new(cfg);
    tr.set_camera_moving(moving);
    let confirmed = |s: &[gs_mtdt::TrackState]| -> Vec<TrackId> {
        s.iter()
            .filter(|t| t.confirmed && t.is_visible())
            .map(|t| t.id)
            .collect()
    };
    let mut before = Vec::new();
    let mut x = 100.0;
    for _ in 0..WALK {
        x += 8.0;
        let (s, _) = tr.update_with_appearance(&[at(x)], &[Some(look(0.0))]);
        before = confirmed(&s);
    }
    for _ in 0..HIDDEN {
        tr.update(&[]);
    }
    // Meanwhile the drone turned: they come out 250 px left of where the image last had them.
    let (s, _) = tr.update_with_appearance(&[at(x - SHIFT_PX)], &[Some(look(0.08))]);
    (before, confirmed(&s))
}

#[test]
fn a_person_back_where_they_hid_keeps_their_id_while_the_camera_moves() {
    let (before, after) = run(true, TrackerConfig::default().reid.coasting_gate);
    assert_eq!(before.len(), 1);
    assert_eq!(after, before, "same id, confirmed at once");
}

#[test]
fn from_a_still_camera_or_a_look_unlike_theirs_a_new_identity_starts() {
    let (before, after) = run(false, TrackerConfig::default().reid.coasting_gate);
    assert_eq!(before.len(), 1);
    assert!(
        after.is_empty(),
        "a new track starts unconfirmed: {after:?}"
    );
    // The gate matters: nothing is given back to a look this far off.
    let (_, after) = run(true, 0.01);
    assert!(after.is_empty(), "{after:?}");
}
