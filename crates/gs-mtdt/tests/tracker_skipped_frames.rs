//! The 2D tracker when its stage skips frames under load: told how many stream frames went
//! by unseen (`skip_frames`), it predicts across them and deletes a lost person after the
//! same time as when it sees every frame.

use gs_core::{BBox, Detection2D};
use gs_mtdt::{TrackEventKind, Tracker2d, TrackerConfig};

/// The stream's declared rate.
const FPS: f64 = 30.0;
/// The walker's speed, pixels per stream frame (120 px/s at 30 frames/s).
const VX: f64 = 4.0;
/// Frames skipped before each processed one: the irregular pattern of a busy stage.
const GAPS: [u32; 7] = [0, 2, 0, 3, 1, 0, 4];

fn at_30() -> TrackerConfig {
    TrackerConfig {
        frame_rate: Some(FPS),
        ..TrackerConfig::default()
    }
}

/// The walker's box at stream frame `f`, with a detector's pixel of jitter.
fn walker(f: u32) -> Detection2D {
    let j = f64::from(f % 3) - 1.0;
    Detection2D {
        bbox: BBox::new(40.0 + VX * f64::from(f) + j, 150.0 - j, 50.0, 150.0),
        score: 0.9,
        source: "test".into(),
    }
}

/// Mean distance (px) from the track's predicted centre to the walker's true centre, over
/// frames processed with the irregular gaps after a warm-up; `tell` says whether the
/// tracker is told of the skipped frames.
fn prediction_error(tell: bool) -> f64 {
    let mut tr = Tracker2d::new(at_30());
    let mut f = 0;
    let mut errors = Vec::new();
    for i in 0..70 {
        let gap = GAPS[i % GAPS.len()];
        f += gap + 1;
        if tell {
            tr.skip_frames(gap);
        }
        let predicted = tr.predicted_tracks();
        if i >= 20 {
            let (_, b) = predicted.first().copied().expect("one track");
            let (cx, _) = b.center();
            let tx = 40.0 + VX * f64::from(f) + 25.0;
            errors.push((cx - tx).abs());
        }
        let (states, _) = tr.update(&[walker(f)]);
        assert_eq!(states.len(), 1, "one walker, one track (frame {f})");
    }
    errors.iter().sum::<f64>() / errors.len() as f64
}

#[test]
fn told_of_the_skipped_frames_the_tracker_predicts_a_walker_across_them() {
    let told = prediction_error(true);
    let blind = prediction_error(false);
    eprintln!("prediction error: told {told:.2} px, not told {blind:.2} px");
    assert!(told < 1.5, "told of the gaps: {told:.2} px");
    assert!(blind > 3.0 * told.max(0.5), "not told: {blind:.2} px");
}

/// Processed updates between losing a confirmed person and its deletion, processing every
/// third frame; `tell` says whether the tracker is told of the two frames skipped each time.
fn updates_until_deleted(tell: bool) -> Option<u32> {
    let mut tr = Tracker2d::new(at_30());
    for f in 0..30 {
        tr.update(&[walker(f)]);
    }
    for k in 1..=200 {
        if tell {
            tr.skip_frames(2);
        }
        let (_, events) = tr.update(&[]);
        if events.iter().any(|e| e.kind == TrackEventKind::Deleted) {
            return Some(k);
        }
    }
    None
}

#[test]
fn a_lost_person_is_deleted_after_the_same_time_however_many_frames_were_processed() {
    let (_, frames) = at_30().at_frame_rate();
    // Every third frame processed: the deletion age is a third as many updates.
    assert_eq!(updates_until_deleted(true), Some(frames / 3));
    assert_eq!(updates_until_deleted(false), Some(frames));
}

#[test]
fn a_huge_skip_ends_every_track_without_overflowing() {
    let mut tr = Tracker2d::new(at_30());
    for f in 0..30 {
        tr.update(&[walker(f)]);
    }
    tr.skip_frames(u32::MAX);
    tr.skip_frames(u32::MAX);
    let (states, events) = tr.update(&[]);
    assert!(states.is_empty(), "{states:?}");
    assert!(events.iter().any(|e| e.kind == TrackEventKind::Deleted));
    // The next person is tracked afresh.
    let (states, _) = tr.update(&[walker(0)]);
    assert_eq!(states.len(), 1);
}
