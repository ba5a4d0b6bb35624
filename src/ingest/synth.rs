//! Synthetic drone frames (textured colour + smooth depth) for benchmarks, tests and the
//! fallback demo: real JPEG and 16-bit PNG encodings, deterministic per seq.

use crate::ingest::decode::encode_png;
use crate::proto::{self, Encoding};
use image::{DynamicImage, ImageBuffer, Luma, RgbImage};
use std::io::Cursor;

/// JPEG quality of the synthetic colour images (a typical drone encoder setting).
pub const JPEG_QUALITY: u8 = 85;
/// Depth units per metre of the synthetic depth (TUM convention).
pub const SYNTH_DEPTH_SCALE: f32 = 5000.0;

/// A camera model as OpenSession sends it.
pub fn proto_intrinsics(k: &gs_core::Intrinsics) -> proto::CameraIntrinsics {
    proto::CameraIntrinsics {
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
        width: k.width,
        height: k.height,
        distortion: k.distortion.map(|d| d.to_vec()).unwrap_or_default(),
    }
}

/// The camera the synthetic frames are rendered for (Kinect defaults at `w` x `h`).
pub fn intrinsics(w: u32, h: u32) -> proto::CameraIntrinsics {
    let k = gs_core::Intrinsics::kinect();
    proto::CameraIntrinsics {
        fx: k.fx,
        fy: k.fy,
        cx: (w as f64 - 1.0) / 2.0,
        cy: (h as f64 - 1.0) / 2.0,
        width: w,
        height: h,
        distortion: vec![],
    }
}

/// A textured colour image; the pattern shifts with `seq` like a moving camera.
pub fn color_rgb(w: u32, h: u32, seq: u64) -> RgbImage {
    let s = seq as u32;
    RgbImage::from_fn(w, h, |x, y| {
        let u = x.wrapping_add(s * 3);
        let v = y.wrapping_add(s);
        // Checkerboard plus gradients: corners and texture for feature detectors.
        let check = if ((u / 16) + (v / 16)) % 2 == 0 {
            60
        } else {
            0
        };
        image::Rgb([
            ((u * 255 / w.max(1)) % 256) as u8 / 2 + check,
            ((v * 255 / h.max(1)) % 256) as u8 / 2 + check,
            (((u ^ v) & 0x7f) as u8) + check,
        ])
    })
}

/// A depth ramp between 1 and 4 m (a tilted floor), in TUM units.
pub fn depth_u16(w: u32, h: u32, seq: u64) -> Vec<u16> {
    let mut d = Vec::with_capacity(w as usize * h as usize);
    for y in 0..h {
        for x in 0..w {
            let m = 1.0 + 3.0 * y as f32 / h.max(1) as f32 + 0.001 * ((x as f32) + seq as f32);
            d.push((m * SYNTH_DEPTH_SCALE) as u16);
        }
    }
    d
}

/// Encodes an RGB image as JPEG.
pub fn encode_jpeg(img: &RgbImage) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, JPEG_QUALITY);
    // Encoding an in-memory RGB buffer cannot fail short of a bug.
    if img.write_with_encoder(enc).is_err() {
        return Vec::new();
    }
    out.into_inner()
}

/// Encodes depth as a 16-bit grayscale PNG.
pub fn encode_depth_png(w: u32, h: u32, d: Vec<u16>) -> Vec<u8> {
    ImageBuffer::<Luma<u16>, _>::from_raw(w, h, d)
        .and_then(|b| encode_png(DynamicImage::ImageLuma16(b)).ok())
        .unwrap_or_default()
}

/// A JPEG colour + 16-bit PNG depth frame of `w` x `h` for `session_id`.
pub fn rgbd_frame(session_id: &str, seq: u64, w: u32, h: u32) -> proto::Frame {
    proto::Frame {
        session_id: session_id.into(),
        seq,
        timestamp_ns: seq as i64 * 33_333_333,
        color: Some(proto::Image {
            encoding: Encoding::Jpeg as i32,
            width: w,
            height: h,
            data: encode_jpeg(&color_rgb(w, h, seq)),
        }),
        depth: Some(proto::Image {
            encoding: Encoding::Png as i32,
            width: w,
            height: h,
            data: encode_depth_png(w, h, depth_u16(w, h, seq)),
        }),
        ..Default::default()
    }
}

/// Encodes a decoded RGB-D frame (e.g. from the simulator) as a JPEG + 16-bit PNG proto frame.
pub fn encode_rgbd(f: &gs_core::RgbdFrame) -> proto::Frame {
    let (w, h) = (f.color.width, f.color.height);
    let color = RgbImage::from_raw(w, h, f.color.data.clone())
        .map(|i| encode_jpeg(&i))
        .unwrap_or_default();
    proto::Frame {
        seq: f.seq,
        timestamp_ns: f.timestamp_ns,
        color: Some(proto::Image {
            encoding: Encoding::Jpeg as i32,
            width: w,
            height: h,
            data: color,
        }),
        depth: f.depth.as_ref().map(|d| proto::Image {
            encoding: Encoding::Png as i32,
            width: d.width,
            height: d.height,
            data: encode_depth_png(d.width, d.height, d.data.clone()),
        }),
        pose_hint: f
            .pose_hint
            .as_ref()
            .map(crate::pipeline::stages::slam_convert::proto_pose),
        gps: f.gps.map(|g| proto::Gps {
            lat: g.lat,
            lon: g.lon,
            alt: g.alt,
        }),
        camera_attitude: f.attitude.map(|a| proto::CameraAttitude {
            yaw_deg: a.yaw_deg,
            pitch_deg: a.pitch_deg,
            roll_deg: a.roll_deg,
        }),
        height_above_ground_m: f.height_agl.map(|h| h.0),
        ..Default::default()
    }
}

/// The drone's own detector's boxes (left, top, width, height; score) as `Frame.detections`.
pub fn proto_boxes(boxes: &[(gs_core::BBox, f64)]) -> Vec<proto::BoxDetection> {
    boxes
        .iter()
        .map(|(b, score)| proto::BoxDetection {
            left: b.x as f32,
            top: b.y as f32,
            width: b.w as f32,
            height: b.h as f32,
            confidence: *score as f32,
        })
        .collect()
}

/// A simulated colour-only drone's frame: the render without its depth, sent with the onboard
/// detector's boxes for frame `index`.
pub fn colour_only_frame(
    f: &mut gs_sim::SimFrame,
    det: &gs_sim::OnboardDetector,
    index: usize,
) -> proto::Frame {
    f.frame.depth = None;
    let mut frame = encode_rgbd(&f.frame);
    frame.detections = proto_boxes(&det.detect(f, index));
    frame
}
