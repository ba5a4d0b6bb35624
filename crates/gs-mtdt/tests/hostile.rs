//! Hostile input through the entry points the service's 2D and 3D stages call
//! (`Mtdt2d::process` with any detector and drone boxes, `PeopleDetector::detect`,
//! `Tracker3d::update`): any size from 1x1, degenerate depth, any finite intrinsics and any
//! boxes give an error or a result, never a panic.

use gs_core::hostile::{detections, frame_spec, intrinsics, next_frame, FrameSpec};
use gs_core::{BBox, Detection2D, Intrinsics};
use gs_mtdt::people3d::{Measurement3d, People3dConfig, PeopleDetector, Tracker3d};
use gs_mtdt::{DetectorKind, Mtdt2d, Mtdt2dConfig, Tracker2d, TrackerConfig};
use proptest::prelude::*;

/// Frames of one size with the intrinsics of that size.
fn case() -> impl Strategy<Value = (Intrinsics, [FrameSpec; 3])> {
    frame_spec().prop_flat_map(|s| {
        (
            intrinsics(s.width, s.height),
            Just(s),
            next_frame(s),
            next_frame(s),
        )
            .prop_map(|(k, a, b, c)| (k, [a, b, c]))
    })
}

fn detector_kind() -> impl Strategy<Value = DetectorKind> {
    prop_oneof![
        Just(DetectorKind::MotionHog),
        Just(DetectorKind::Classical),
        Just(DetectorKind::UpperBody),
        Just(DetectorKind::External),
    ]
}

/// The 3D stage: detection on each frame, its people through the tracker.
fn people_session(k: &Intrinsics, specs: &[FrameSpec]) {
    let cfg = People3dConfig::default();
    let mut tracker = Tracker3d::new(cfg.tracker.clone());
    let Ok(mut det) = PeopleDetector::new(cfg) else {
        return;
    };
    for s in specs {
        let (color, depth) = (s.color_image(), s.depth_image());
        let Ok(out) = det.detect(&depth, Some(&color), k) else {
            continue;
        };
        let meas: Vec<Measurement3d> = out
            .people
            .iter()
            .map(|p| Measurement3d {
                head: p.head,
                appearance: p.appearance.clone(),
                confidence: p.confidence,
            })
            .collect();
        tracker.update(&meas);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn people3d_never_panics((k, specs) in case()) {
        people_session(&k, &specs);
    }

    #[test]
    fn mtdt2d_never_panics(
        kind in detector_kind(),
        (_, specs) in case(),
        boxes in proptest::collection::vec(detections(40), 3),
    ) {
        let Ok(mut m) = Mtdt2d::new(Mtdt2dConfig { detector: kind, ..Mtdt2dConfig::default() })
        else {
            return Ok(());
        };
        for (s, b) in specs.iter().zip(&boxes) {
            let _ = m.process(&s.color_image(), b);
        }
    }

    #[test]
    fn tracker2d_takes_any_boxes(frames in proptest::collection::vec(detections(60), 1..12)) {
        let mut t = Tracker2d::new(TrackerConfig::default());
        for d in &frames {
            let (tracks, _) = t.update(d);
            prop_assert!(tracks.iter().all(|s| s.bbox.x.is_finite() || s.bbox.w.is_finite()));
        }
    }
}

fn boxes(n: usize) -> Vec<Detection2D> {
    (0..n)
        .map(|i| Detection2D {
            bbox: BBox::new((i % 640) as f64, (i / 640 % 480) as f64, 20.0, 40.0),
            score: (i % 100) as f64 / 100.0,
            source: "external".into(),
        })
        .collect()
}

/// Reported: 50,000 drone boxes in one frame grew a dense assignment matrix to gigabytes.
/// The tracker keeps the strongest `max_detections` and at most `max_tracks` tracks.
#[test]
fn a_flood_of_boxes_is_capped() {
    let cfg = TrackerConfig::default();
    let mut t = Tracker2d::new(cfg.clone());
    let flood = boxes(50_000);
    for _ in 0..3 {
        let (tracks, _) = t.update(&flood);
        assert!(tracks.len() <= cfg.max_tracks, "{} tracks", tracks.len());
    }
    let mut m = Mtdt2d::new(Mtdt2dConfig::external()).expect("external");
    let img = gs_core::ColorImage::new(8, 8, vec![0; 192]).expect("img");
    let out = m.process(&img, &flood).expect("process");
    assert!(out.tracks.len() <= cfg.max_tracks);
}
