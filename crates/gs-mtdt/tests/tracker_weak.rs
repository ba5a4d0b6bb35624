//! Weak detections (ByteTrack's second association, `TrackerConfig::weak`): a person half
//! hidden behind someone scores under the bar for a new person; the weak box that overlaps
//! their track keeps it seen, while weak boxes elsewhere start nothing.

use gs_core::{BBox, Detection2D};
use gs_mtdt::weak::WeakConfig;
use gs_mtdt::{TrackState, Tracker2d, TrackerConfig};

/// Frames walking in the open, then half hidden.
const OPEN: u32 = 20;
const HALF_HIDDEN: u32 = 40;

fn person(x: f64, score: f64) -> Detection2D {
    Detection2D {
        bbox: BBox::new(x, 140.0, 60.0, 175.0),
        score,
        source: "test".into(),
    }
}

/// The tracker's states over the walk: strong boxes, then only weak ones (and a weak box of
/// nobody far away every frame).
fn walk(enabled: bool) -> Vec<Vec<TrackState>> {
    let cfg = TrackerConfig {
        frame_rate: Some(30.0),
        weak: WeakConfig {
            enabled,
            ..WeakConfig::default()
        },
        ..TrackerConfig::default()
    };
    let mut tr = Tracker2d::new(cfg);
    let mut x = 100.0;
    let mut out = Vec::new();
    for f in 0..OPEN + HALF_HIDDEN {
        x += 3.0;
        let strong = if f < OPEN {
            vec![person(x, 0.8)]
        } else {
            vec![]
        };
        let weak = vec![person(x, 0.15), person(500.0, 0.15)];
        let (s, _) = tr.update_with_weak(&strong, &[], &weak);
        out.push(s);
    }
    out
}

#[test]
fn a_half_hidden_person_keeps_their_track_on_weak_boxes() {
    let states = walk(true);
    let id = states[OPEN as usize - 1]
        .iter()
        .find(|t| t.confirmed)
        .map(|t| t.id)
        .expect("confirmed in the open");
    for (f, s) in states.iter().enumerate().skip(OPEN as usize) {
        let t = s.iter().find(|t| t.id == id);
        assert!(
            t.is_some_and(|t| t.confirmed && t.is_visible()),
            "frame {f}: the half-hidden person's track is {t:?}"
        );
        // The weak box of nobody never becomes a track.
        assert_eq!(s.len(), 1, "frame {f}: {s:?}");
    }
}

#[test]
fn without_weak_boxes_the_track_coasts_and_is_deleted() {
    let states = walk(false);
    let last = states.last().expect("frames");
    assert!(
        last.iter().all(|t| !t.is_visible()),
        "no detection was taken: {last:?}"
    );
    // 40 frames is within the deletion age (2 s, 60 frames at 30 frames/s): still coasting.
    assert!(last.iter().all(|t| t.consecutive_invisible >= HALF_HIDDEN));
}
