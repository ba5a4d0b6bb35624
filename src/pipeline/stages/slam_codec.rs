//! Byte forms of what the SLAM stage stores with a keyframe: colour JPEG, depth 16-bit PNG and
//! the features in a small versioned little-endian format (so a later process can reuse them
//! without re-extracting).
//!
//! Features format "GSF1": magic, kind (u8: 0 binary, 1 float), count (u32), descriptor
//! columns (u32), then per feature the keypoint (2 x f32) and camera-frame point (3 x f64),
//! then the descriptor rows (u8 or f32 each).

use gs_core::{ColorImage, DepthImage};
use gs_slam::features::{Descriptors, Features};
use image::codecs::jpeg::JpegEncoder;
use image::ImageFormat;
use nalgebra::{Point2, Point3};
use std::io::Cursor;

/// JPEG quality of stored keyframe colour images (high: the map's colours come from it).
pub const JPEG_QUALITY: u8 = 92;
/// Magic of the features format.
const MAGIC: &[u8; 4] = b"GSF1";
const KIND_BINARY: u8 = 0;
const KIND_FLOAT: u8 = 1;
/// Bytes of the header: magic, kind, count, columns.
const HEADER: usize = 4 + 1 + 4 + 4;
/// Bytes of one feature's keypoint and point.
const FEATURE_BYTES: usize = 2 * 4 + 3 * 8;

/// Encodes the colour image as JPEG.
pub fn color_jpeg(img: &ColorImage) -> Result<Vec<u8>, String> {
    let buf = image::RgbImage::from_raw(img.width, img.height, img.data.clone())
        .ok_or("colour buffer size")?;
    let mut out = Vec::new();
    JpegEncoder::new_with_quality(&mut out, JPEG_QUALITY)
        .encode_image(&buf)
        .map_err(|e| format!("JPEG encoding: {e}"))?;
    Ok(out)
}

/// Encodes the depth image as a 16-bit grey PNG (raw depth units).
pub fn depth_png(img: &DepthImage) -> Result<Vec<u8>, String> {
    let buf = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(
        img.width,
        img.height,
        img.data.clone(),
    )
    .ok_or("depth buffer size")?;
    let mut out = Cursor::new(Vec::new());
    buf.write_to(&mut out, ImageFormat::Png)
        .map_err(|e| format!("PNG encoding: {e}"))?;
    Ok(out.into_inner())
}

/// Decodes a stored keyframe colour JPEG.
pub fn decode_color(jpeg: &[u8]) -> Result<ColorImage, String> {
    let rgb = image::load_from_memory_with_format(jpeg, ImageFormat::Jpeg)
        .map_err(|e| format!("keyframe colour JPEG: {e}"))?
        .into_rgb8();
    let (w, h) = rgb.dimensions();
    ColorImage::new(w, h, rgb.into_raw()).map_err(|e| e.to_string())
}

/// Decodes a stored keyframe depth PNG with the session's depth scale.
pub fn decode_depth(png: &[u8], scale: f32) -> Result<DepthImage, String> {
    match image::load_from_memory_with_format(png, ImageFormat::Png)
        .map_err(|e| format!("keyframe depth PNG: {e}"))?
    {
        image::DynamicImage::ImageLuma16(b) => {
            let (w, h) = b.dimensions();
            DepthImage::new(w, h, b.into_raw(), scale).map_err(|e| e.to_string())
        }
        other => Err(format!(
            "keyframe depth PNG is {:?}, not 16-bit grey",
            other.color()
        )),
    }
}

/// Serializes features in the "GSF1" format.
pub fn encode_features(f: &Features) -> Vec<u8> {
    let n = f.keypoints.len().min(f.points.len());
    let (kind, cols) = match &f.descriptors {
        Descriptors::Binary { cols, .. } => (KIND_BINARY, *cols),
        Descriptors::Float { cols, .. } => (KIND_FLOAT, *cols),
    };
    let mut out = Vec::with_capacity(HEADER + n * (FEATURE_BYTES + cols * 4));
    out.extend_from_slice(MAGIC);
    out.push(kind);
    out.extend_from_slice(&(n as u32).to_le_bytes());
    out.extend_from_slice(&(cols as u32).to_le_bytes());
    for (k, p) in f.keypoints.iter().zip(&f.points).take(n) {
        for v in [k.x, k.y] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for v in [p.x, p.y, p.z] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    match &f.descriptors {
        Descriptors::Binary { data, .. } => {
            out.extend_from_slice(&data[..(n * cols).min(data.len())])
        }
        Descriptors::Float { data, .. } => {
            for v in data.iter().take(n * cols) {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    out
}

/// Reads little-endian values off a byte slice.
struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        if self.0.len() < N {
            return Err("features blob is truncated".into());
        }
        let (head, rest) = self.0.split_at(N);
        self.0 = rest;
        let mut a = [0u8; N];
        a.copy_from_slice(head);
        Ok(a)
    }
}

/// Parses features written by [`encode_features`].
pub fn decode_features(bytes: &[u8]) -> Result<Features, String> {
    let mut r = Reader(bytes);
    if &r.take::<4>()? != MAGIC {
        return Err("features blob has no GSF1 magic".into());
    }
    let [kind] = r.take::<1>()?;
    let n = u32::from_le_bytes(r.take()?) as usize;
    let cols = u32::from_le_bytes(r.take()?) as usize;
    let width = if kind == KIND_FLOAT { 4 } else { 1 };
    let need = n
        .checked_mul(FEATURE_BYTES + cols * width)
        .ok_or("features blob sizes overflow")?;
    if r.0.len() != need {
        return Err(format!(
            "features blob holds {} bytes, expected {need}",
            r.0.len()
        ));
    }
    let (mut keypoints, mut points) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for _ in 0..n {
        let x = f32::from_le_bytes(r.take()?);
        let y = f32::from_le_bytes(r.take()?);
        keypoints.push(Point2::new(x, y));
        let px = f64::from_le_bytes(r.take()?);
        let py = f64::from_le_bytes(r.take()?);
        let pz = f64::from_le_bytes(r.take()?);
        points.push(Point3::new(px, py, pz));
    }
    let descriptors = match kind {
        KIND_BINARY => Descriptors::Binary {
            cols,
            data: r.0.to_vec(),
        },
        KIND_FLOAT => Descriptors::Float {
            cols,
            data: r
                .0
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
        },
        other => return Err(format!("features blob has unknown kind {other}")),
    };
    Ok(Features {
        keypoints,
        points,
        descriptors,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn features(desc: Descriptors) -> Features {
        Features {
            keypoints: vec![Point2::new(1.5, 2.5), Point2::new(300.0, 200.25)],
            points: vec![Point3::new(0.1, -0.2, 1.5), Point3::new(1.0, 0.5, 3.25)],
            descriptors: desc,
        }
    }

    #[test]
    fn features_round_trip_for_both_descriptor_kinds() {
        for d in [
            Descriptors::Binary {
                cols: 3,
                data: vec![1, 2, 3, 250, 251, 252],
            },
            Descriptors::Float {
                cols: 2,
                data: vec![0.5, -1.0, 3.25, 7.0],
            },
        ] {
            let f = features(d);
            let back = decode_features(&encode_features(&f)).expect("decode");
            assert_eq!(back.keypoints, f.keypoints);
            assert_eq!(back.points, f.points);
            assert_eq!(back.descriptors, f.descriptors);
        }
    }

    #[test]
    fn truncated_or_foreign_blobs_are_refused() {
        let bytes = encode_features(&features(Descriptors::Binary {
            cols: 3,
            data: vec![0; 6],
        }));
        assert!(decode_features(&bytes[..bytes.len() - 1]).is_err());
        assert!(decode_features(b"PNG?....").is_err());
    }

    #[test]
    fn images_round_trip() {
        let depth =
            DepthImage::new(4, 2, vec![0, 1, 500, 1000, 5000, 65535, 7, 8], 5000.0).expect("depth");
        let back = decode_depth(&depth_png(&depth).expect("png"), 5000.0).expect("decode");
        assert_eq!(back.data, depth.data);
        let color = ColorImage::new(16, 8, vec![120; 16 * 8 * 3]).expect("colour");
        let back = decode_color(&color_jpeg(&color).expect("jpeg")).expect("decode");
        assert_eq!((back.width, back.height), (16, 8));
        assert!(back.data.iter().all(|&v| v.abs_diff(120) <= 2));
    }
}
