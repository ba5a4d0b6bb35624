//! Hostile input through the entry points the service's SLAM stage calls (`Frontend::new`,
//! `Frontend::track`, `Backend::add_keyframe`, `Frontend::apply_update`): any size from 1x1,
//! degenerate depth and any finite intrinsics give an error or a result, never a panic.

use gs_core::hostile::{frame_spec, intrinsics, next_frame, DepthFill, FrameSpec};
use gs_core::Pose;
use gs_core::{ColorImage, DepthImage, Intrinsics, RgbdFrame};
use gs_slam::backend::Backend;
use gs_slam::config::DenseConfig;
use gs_slam::dense::align;
use gs_slam::frontend::Frontend;
use gs_slam::pyramid::{DepthJump, Pyramid};
use gs_slam::SlamConfig;
use nalgebra::Vector3;
use proptest::prelude::*;

/// Runs a session of `frames` through the frontend and, like the stage, the keyframes it
/// makes through the backend and its updates back; errors are fine, panics are not.
fn session(k: &Intrinsics, frames: &[RgbdFrame]) {
    let cfg = SlamConfig::default();
    let Ok(mut front) = Frontend::new(&cfg, k) else {
        return;
    };
    let mut back = Backend::new(&cfg);
    for f in frames {
        let Ok(out) = front.track(f) else {
            continue;
        };
        if let Some(kf) = out.new_keyframe {
            if let Ok(up) = back.add_keyframe(kf) {
                let _ = front.apply_update(&up);
            }
        }
    }
}

/// A frame, the intrinsics of its size, and two more frames of the same size.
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

proptest! {
    #![proptest_config(ProptestConfig { cases: 160, ..ProptestConfig::default() })]

    #[test]
    fn any_frames_and_intrinsics_never_panic((k, specs) in case()) {
        let frames: Vec<RgbdFrame> = specs.iter().zip(1..).map(|(s, i)| s.frame(i)).collect();
        session(&k, &frames);
    }

    #[test]
    fn ordinary_camera_any_size_never_panics(spec in frame_spec()) {
        let mut k = Intrinsics::kinect();
        (k.width, k.height) = (spec.width, spec.height);
        (k.cx, k.cy) = (f64::from(spec.width) / 2.0, f64::from(spec.height) / 2.0);
        let slope = FrameSpec { depth: DepthFill::Slope, scale: 5000.0, ..spec };
        session(&k, &[slope.frame(1), slope.frame(2), spec.frame(3)]);
    }
}

fn flat(width: u32, height: u32, depth: u16) -> RgbdFrame {
    let n = (width * height) as usize;
    let bars = (0..n).flat_map(|i| {
        let v = if (i % width as usize / 4).is_multiple_of(2) {
            40
        } else {
            200
        };
        [v, v, v]
    });
    RgbdFrame {
        seq: 1,
        timestamp_ns: 0,
        color: ColorImage::new(width, height, bars.collect()).expect("rgb"),
        depth: Some(DepthImage::new(width, height, vec![depth; n], 5000.0).expect("depth")),
        pose_hint: None,
        gps: None,
        attitude: None,
        height_agl: None,
    }
}

/// Reported: 3x400 and 640x1 frames indexed past a freed pyramid level (dense.rs:58).
#[test]
fn strips_of_one_to_three_pixels_track_without_panicking() {
    for (w, h) in [(3, 400), (640, 1), (1, 1), (1, 480), (7, 7)] {
        let k = Intrinsics {
            width: w,
            height: h,
            cx: f64::from(w) / 2.0,
            cy: f64::from(h) / 2.0,
            ..Intrinsics::kinect()
        };
        let mut front = Frontend::new(&SlamConfig::default(), &k).expect("frontend");
        for seq in 1..=3 {
            let mut f = flat(w, h, 10_000);
            f.seq = seq;
            let _ = front.track(&f);
        }
    }
}

/// Reported: cx = 1e300 overflowed the bilinear sample's index (pyramid.rs:80): a moved
/// pose projects the pixels to huge or NaN coordinates.
#[test]
fn principal_point_far_outside_the_image_aligns_without_panicking() {
    let f = flat(640, 480, 10_000);
    let depth = f.depth.as_ref().expect("depth");
    let cfg = DenseConfig::default();
    for (cx, cy) in [(1e300, 239.5), (319.5, -1e300), (f64::MAX, f64::MAX)] {
        let k = Intrinsics {
            cx,
            cy,
            ..Intrinsics::kinect()
        };
        let p = Pyramid::new(&f.color, depth, &k, &cfg).expect("pyramid");
        let moved = Pose::new(
            Vector3::new(0.1, -0.05, 0.02),
            Vector3::new(0.03, 0.02, -0.01),
        );
        assert!(align(&p, &p, &moved, &cfg).is_err());
        let finest = &p.levels[cfg.finest_level];
        for (x, y) in [
            (1e300, 3.0),
            (3.0, f64::MAX),
            (f64::NAN, 1.0),
            (-1e300, 2.0),
        ] {
            assert!(finest.sample(x, y, DepthJump::fixed(1.0)).is_none());
        }
    }
}

/// The same cameras through the frontend.
#[test]
fn principal_point_far_outside_the_image_tracks_without_panicking() {
    for (cx, cy) in [(1e300, 239.5), (319.5, -1e300), (f64::MAX, f64::MAX)] {
        let k = Intrinsics {
            cx,
            cy,
            ..Intrinsics::kinect()
        };
        let mut front = Frontend::new(&SlamConfig::default(), &k).expect("frontend");
        for seq in 1..=3 {
            let mut f = flat(640, 480, 10_000);
            f.seq = seq;
            let _ = front.track(&f);
        }
    }
}
