//! Property tests of the door (issue 11): random OpenSession requests through `open_request`
//! and the intrinsics and drone_id checks, random frames (sizes, encodings, garbage and real
//! image bytes, seqs, poses, box lists) through `check_frame` and `decode_frame`. Thousands of
//! cases, no panic; what passes the door has the session's size.

use super::decode::{check_frame, decode_frame, FrameSpec};
use super::{open_request, synth};
use crate::config::IngestConfig;
use crate::proto;
use gs_core::Intrinsics;
use proptest::prelude::*;

/// Any f64, the hostile ones often.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(1e300),
        Just(-1e300),
        -1e4..1e4f64,
        any::<f64>(),
    ]
}

/// Any u32, small sizes and the extremes often.
fn any_dim() -> impl Strategy<Value = u32> {
    prop_oneof![Just(0u32), 1..8u32, 8..800u32, Just(u32::MAX), any::<u32>()]
}

fn open_req() -> impl Strategy<Value = proto::OpenSessionRequest> {
    (
        prop_oneof![".{0,40}", "[a-z0-9.:_-]{1,20}", Just("x".repeat(300))],
        (any_f64(), any_f64(), any_f64(), any_f64()),
        (any_dim(), any_dim()),
        prop::collection::vec(any_f64(), 0..10),
        prop::collection::vec(-2..8i32, 0..5),
        (any::<f32>(), any::<f32>(), -2..6i32),
    )
        .prop_map(
            |(drone, (fx, fy, cx, cy), (w, h), dist, pipelines, (ds, fr, det))| {
                proto::OpenSessionRequest {
                    drone_id: drone,
                    intrinsics: Some(proto::CameraIntrinsics {
                        fx,
                        fy,
                        cx,
                        cy,
                        width: w,
                        height: h,
                        distortion: dist,
                    }),
                    depth_scale: ds,
                    frame_rate: fr,
                    pipelines,
                    detector_2d: det,
                    ..Default::default()
                }
            },
        )
}

/// An image: garbage bytes under any encoding, or a real one of some size and encoding.
fn image(depth: bool) -> impl Strategy<Value = Option<proto::Image>> {
    let garbage = (
        -1..6i32,
        any_dim(),
        any_dim(),
        prop::collection::vec(any::<u8>(), 0..600),
    )
        .prop_map(|(encoding, width, height, data)| {
            Some(proto::Image {
                encoding,
                width,
                height,
                data,
            })
        });
    let real = (1..40u32, 1..40u32, any::<bool>(), any::<u8>()).prop_map(move |(w, h, raw, v)| {
        let n = (w * h) as usize;
        match (raw, depth) {
            (true, false) => Some(proto::Image {
                encoding: proto::Encoding::RawRgb8 as i32,
                width: w,
                height: h,
                data: vec![v; n * 3],
            }),
            (true, true) => Some(proto::Image {
                encoding: proto::Encoding::RawU16 as i32,
                width: w,
                height: h,
                data: vec![v; n * 2],
            }),
            (false, _) => {
                let f = synth::rgbd_frame("s", u64::from(v) + 1, w, h);
                if depth {
                    f.depth
                } else {
                    f.color
                }
            }
        }
    });
    prop_oneof![Just(None), garbage, real]
}

fn frame() -> impl Strategy<Value = proto::Frame> {
    (
        any::<u64>(),
        image(false),
        image(true),
        prop::option::of((any_f64(), any_f64(), any_f64(), any_f64())),
        prop::collection::vec(
            (any::<f32>(), any::<f32>(), any::<f32>(), any::<f32>()),
            0..20,
        ),
    )
        .prop_map(|(seq, color, depth, pose, boxes)| proto::Frame {
            session_id: "s".into(),
            seq,
            timestamp_ns: seq as i64,
            color,
            depth,
            pose_hint: pose.map(|(tx, qx, qy, qw)| proto::Pose {
                tx,
                qx,
                qy,
                qw,
                ..Default::default()
            }),
            detections: boxes
                .into_iter()
                .map(|(left, top, width, height)| proto::BoxDetection {
                    left,
                    top,
                    width,
                    height,
                    confidence: 0.5,
                })
                .collect(),
            ..Default::default()
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    /// OpenSession's conversion and checks never panic; what they accept is physical.
    #[test]
    fn open_requests_never_panic(r in open_req()) {
        if let Ok(id) = crate::service::limits::check_drone_id(r.drone_id.trim()).map(|_| r.drone_id.trim().to_string()) {
            prop_assert!(!id.is_empty() && id.len() <= 128, "{id:?}");
        }
        if let Ok(req) = open_request(r) {
            if let Ok(k) = crate::service::open::intrinsics(&req, IngestConfig::default().max_pixels) {
                prop_assert!(k.fx.is_finite() && k.fx > 0.0 && k.width > 0 && k.height > 0);
            }
        }
    }

    /// Every frame gets an answer from the door; a decoded one has the session's size.
    #[test]
    fn frames_never_panic_the_door(f in frame(), w in 1..40u32, h in 1..40u32, store in any::<bool>()) {
        let spec = FrameSpec {
            intrinsics: Intrinsics { width: w, height: h, ..Intrinsics::kinect() },
            depth_scale: 5000.0,
            store_frames: store,
        };
        let lim = IngestConfig::default();
        if check_frame(&f, &spec, &lim).is_ok() {
            if let Ok(d) = decode_frame(&f, &spec, &lim) {
                prop_assert_eq!((d.frame.color.width, d.frame.color.height), (w, h));
                if let Some(dm) = d.frame.depth {
                    prop_assert_eq!((dm.width, dm.height), (w, h));
                }
            }
        }
    }
}
