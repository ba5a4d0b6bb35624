//! Thesis track management of the 2D tracker (scripted detections): confirmation after more
//! than 8 visible frames, deletion after 20 invisible frames or when young and rarely visible,
//! new tracks for far detections and ids kept through a short occlusion.

use gs_core::{BBox, Detection2D, TrackId};
use gs_mtdt::{TrackEventKind, Tracker2d, TrackerConfig};

fn det(x: f64, y: f64) -> Detection2D {
    Detection2D {
        bbox: BBox::new(x, y, 20.0, 50.0),
        score: 1.0,
        source: "test".into(),
    }
}

#[test]
fn confirmed_after_more_than_min_visible_frames() {
    let mut tr = Tracker2d::new(TrackerConfig::default());
    for f in 1..=9u32 {
        let (states, events) = tr.update(&[det(10.0 + f as f64, 10.0)]);
        assert_eq!(states.len(), 1);
        assert_eq!(states[0].confirmed, f > 8, "frame {f}");
        assert_eq!(
            events.iter().any(|e| e.kind == TrackEventKind::Created),
            f == 9
        );
    }
}

#[test]
fn deleted_after_twenty_invisible_frames() {
    let mut tr = Tracker2d::new(TrackerConfig::default());
    for f in 0..10 {
        tr.update(&[det(100.0 + f as f64, 50.0)]);
    }
    let mut deleted_at = None;
    for k in 1..=25u32 {
        let (states, events) = tr.update(&[]);
        if k == 1 {
            assert!(events.iter().any(|e| e.kind == TrackEventKind::Lost));
        }
        if events.iter().any(|e| e.kind == TrackEventKind::Deleted) {
            assert!(states.is_empty());
            deleted_at = Some(k);
            break;
        }
        assert_eq!(states[0].consecutive_invisible, k);
    }
    assert_eq!(deleted_at, Some(20));
}

#[test]
fn young_rarely_visible_track_is_deleted() {
    let mut tr = Tracker2d::new(TrackerConfig::default());
    tr.update(&[det(10.0, 10.0)]); // age 1, visible 1
    let (states, _) = tr.update(&[]); // age 2, visible 1: 0.5 < 0.6 -> deleted
    assert!(states.is_empty());
    // A track seen 2 of 3 frames (0.67) survives.
    let mut tr = Tracker2d::new(TrackerConfig::default());
    tr.update(&[det(10.0, 10.0)]);
    tr.update(&[det(11.0, 10.0)]);
    let (states, _) = tr.update(&[]);
    assert_eq!(states.len(), 1);
}

#[test]
fn far_detection_starts_a_new_track() {
    let mut tr = Tracker2d::new(TrackerConfig::default());
    for f in 0..5 {
        tr.update(&[det(10.0 + f as f64, 10.0)]);
    }
    let (states, _) = tr.update(&[det(400.0, 300.0)]);
    assert_eq!(states.len(), 2);
    assert_eq!(states[0].consecutive_invisible, 1);
    assert_eq!(states[1].id, TrackId(2));
}

#[test]
fn keeps_ids_through_a_short_occlusion() {
    let mut tr = Tracker2d::new(TrackerConfig::default());
    // Two people walking towards each other on separate rows; B hidden for 5 frames.
    let mut ids_a = Vec::new();
    let mut ids_b = Vec::new();
    for f in 0..40 {
        let a = det(50.0 + 4.0 * f as f64, 100.0);
        let b = det(300.0 - 4.0 * f as f64, 200.0);
        let hidden = (15..20).contains(&f);
        let dets = if hidden { vec![a] } else { vec![a, b] };
        let (states, _) = tr.update(&dets);
        for s in states.iter().filter(|s| s.is_visible()) {
            if (s.bbox.center().1 - 125.0).abs() < 10.0 {
                ids_a.push(s.id);
            } else {
                ids_b.push(s.id);
            }
        }
    }
    ids_a.dedup();
    ids_b.dedup();
    assert_eq!(ids_a.len(), 1, "{ids_a:?}");
    assert_eq!(ids_b.len(), 1, "{ids_b:?}");
    assert_ne!(ids_a[0], ids_b[0]);
}

#[test]
fn a_still_person_keeps_their_id_through_a_fast_pan_when_the_tracks_follow_the_image() {
    use gs_mtdt::tracker2d::ImageMotion;
    // A person standing at x = 100 while the camera pans: the image moves 150 px a frame, more
    // than the association gate allows a constant-velocity prediction that learnt no motion.
    let pan = ImageMotion {
        centre: (320.0, 240.0),
        dx: 150.0,
        dy: 0.0,
        scale: 1.0,
    };
    let run = |compensate: bool| {
        let mut tr = Tracker2d::new(TrackerConfig::default());
        for _ in 0..10 {
            tr.update(&[det(100.0, 50.0)]);
        }
        let first = tr.update(&[det(100.0, 50.0)]).0[0].id;
        let mut ids = Vec::new();
        for k in 1..=5 {
            if compensate {
                tr.compensate(&pan);
            }
            let (states, _) = tr.update(&[det(100.0 + 150.0 * k as f64, 50.0)]);
            ids.extend(states.iter().filter(|s| s.is_visible()).map(|s| s.id));
        }
        (first, ids)
    };
    let (first, ids) = run(true);
    assert_eq!(ids, vec![first; 5], "compensated: one id all along");
    let (first, ids) = run(false);
    assert!(ids.iter().any(|id| *id != first), "uncompensated: {ids:?}");
}

/// A person of `h` px tall (width h / 2.5) at `x`.
fn person(x: f64, h: f64) -> Detection2D {
    Detection2D {
        bbox: BBox::new(x, 100.0, h / 2.5, h),
        score: 1.0,
        source: "test".into(),
    }
}

/// Whether the track of a person `h` px tall, seen 20 frames and then missed, takes the box
/// of someone else `gap` px away that appears as they vanish.
fn takes_the_neighbours_box(cfg: &TrackerConfig, h: f64, gap: f64) -> bool {
    let mut tr = Tracker2d::new(cfg.clone());
    let mut first = None;
    for _ in 0..20 {
        let (states, _) = tr.update(&[person(100.0, h)]);
        first = states.first().map(|s| s.id);
    }
    let (states, _) = tr.update(&[person(100.0 + gap, h)]);
    states.iter().any(|s| Some(s.id) == first && s.is_visible())
}

#[test]
fn a_small_persons_track_does_not_jump_several_of_their_heights() {
    let scaled = TrackerConfig {
        noise_ref_height_px: Some(80.0),
        ..TrackerConfig::default()
    };
    // A 10 px person (a drone 40 m up) and a box 25 px away: someone else.
    assert!(!takes_the_neighbours_box(&scaled, 10.0, 25.0));
    // The thesis's pixel noises (set for PETS09's 80 px people) take it.
    assert!(takes_the_neighbours_box(
        &TrackerConfig::default(),
        10.0,
        25.0
    ));
    // An 80 px person moving 25 px in a frame is still followed (the noises are unscaled).
    assert!(takes_the_neighbours_box(&scaled, 80.0, 25.0));
    // A small person's own small step is followed.
    assert!(takes_the_neighbours_box(&scaled, 10.0, 2.0));
}
