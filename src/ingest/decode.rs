//! Frame validation and decoding: proto `Frame` -> `gs_core::RgbdFrame`, with a reason that
//! names the problem for every refusal (it becomes the `ACK_REJECTED` reason).
//!
//! Cheap checks ([`check_frame`]) run on the stream task; decoding ([`decode_frame`]) is CPU
//! work and runs on the session's pipeline thread.

use super::limits::{check_boxes, check_seq};
use crate::config::IngestConfig;
use crate::proto::{self, Encoding};
use crate::store::Blob;
use gs_core::{ColorImage, DepthImage, Intrinsics, RgbdFrame};
use image::{DynamicImage, ImageFormat};
use std::io::Cursor;

/// Bytes per raw RGB8 pixel.
const RGB8_BYTES: u64 = 3;
/// Bytes per raw u16 depth pixel (little endian).
const U16_BYTES: u64 = 2;

/// What a session fixes for all its frames.
#[derive(Debug, Clone)]
pub struct FrameSpec {
    /// The session's camera: colour and depth must have its size.
    pub intrinsics: Intrinsics,
    /// Depth units per metre.
    pub depth_scale: f32,
    /// Keep the encoded images as blobs.
    pub store_frames: bool,
}

/// A decoded frame plus the blobs to store with it.
#[derive(Debug, Clone)]
pub struct Decoded {
    /// The frame as the stages see it.
    pub frame: RgbdFrame,
    /// Encoded colour to store (when the session stores frames).
    pub color_blob: Option<Blob>,
    /// Encoded depth to store (when the session stores frames).
    pub depth_blob: Option<Blob>,
    /// What was left out of a frame that is still valid (a gps fix outside the Earth: the
    /// images are worth keeping), for the ack's reason.
    pub note: Option<String>,
}

fn encoding_name(e: i32) -> String {
    Encoding::try_from(e)
        .map(|e| e.as_str_name().to_string())
        .unwrap_or_else(|_| format!("unknown encoding {e}"))
}

/// Checks everything that needs no decoding: seq, drone boxes, presence, encodings, declared
/// sizes, limits.
pub fn check_frame(f: &proto::Frame, spec: &FrameSpec, lim: &IngestConfig) -> Result<(), String> {
    check_seq(f.seq)?;
    check_boxes(&f.detections, lim.max_drone_boxes)?;
    let color = f.color.as_ref().ok_or("frame has no colour image")?;
    let bytes = color.data.len() as u64 + f.depth.as_ref().map_or(0, |d| d.data.len() as u64);
    if bytes > lim.max_frame_bytes {
        return Err(format!(
            "frame is {bytes} bytes, over the limit of {} bytes",
            lim.max_frame_bytes
        ));
    }
    check_image("colour", color, spec, lim)?;
    match Encoding::try_from(color.encoding) {
        Ok(Encoding::Jpeg | Encoding::Png) => {}
        Ok(Encoding::RawRgb8) => check_raw_len("colour", color, RGB8_BYTES)?,
        _ => {
            return Err(format!(
                "wrong encoding for colour: {} (JPEG, PNG or RAW_RGB8)",
                encoding_name(color.encoding)
            ))
        }
    }
    if let Some(depth) = &f.depth {
        check_image("depth", depth, spec, lim)?;
        match Encoding::try_from(depth.encoding) {
            Ok(Encoding::Png) => {}
            Ok(Encoding::RawU16) => check_raw_len("depth", depth, U16_BYTES)?,
            _ => {
                return Err(format!(
                    "wrong encoding for depth: {} (16-bit PNG or RAW_U16)",
                    encoding_name(depth.encoding)
                ))
            }
        }
    }
    Ok(())
}

fn check_image(
    what: &str,
    img: &proto::Image,
    spec: &FrameSpec,
    lim: &IngestConfig,
) -> Result<(), String> {
    if img.data.is_empty() {
        return Err(format!("{what} image has empty data"));
    }
    // A declared size of 0x0 means "read it from the encoded image".
    if img.width != 0 || img.height != 0 {
        check_pixels(what, img.width, img.height, lim)?;
        check_size(what, img.width, img.height, &spec.intrinsics)?;
    }
    Ok(())
}

fn check_pixels(what: &str, w: u32, h: u32, lim: &IngestConfig) -> Result<(), String> {
    let px = w as u64 * h as u64;
    if px > lim.max_pixels {
        return Err(format!(
            "{what} image {w}x{h} has {px} pixels, over the limit of {}",
            lim.max_pixels
        ));
    }
    Ok(())
}

fn check_size(what: &str, w: u32, h: u32, k: &Intrinsics) -> Result<(), String> {
    if (w, h) != (k.width, k.height) {
        return Err(format!(
            "{what} size {w}x{h} does not match the session intrinsics {}x{}",
            k.width, k.height
        ));
    }
    Ok(())
}

fn check_raw_len(what: &str, img: &proto::Image, bytes_per_px: u64) -> Result<(), String> {
    if img.width == 0 || img.height == 0 {
        return Err(format!("raw {what} image needs its width and height"));
    }
    let want = img.width as u64 * img.height as u64 * bytes_per_px;
    if img.data.len() as u64 != want {
        return Err(format!(
            "raw {what} {}x{} needs {want} bytes, got {}",
            img.width,
            img.height,
            img.data.len()
        ));
    }
    Ok(())
}

/// Reads the size from the header and refuses oversize images before decoding (no
/// decompression bombs), then decodes.
fn decode_encoded(
    what: &str,
    img: &proto::Image,
    fmt: ImageFormat,
    spec: &FrameSpec,
    lim: &IngestConfig,
) -> Result<DynamicImage, String> {
    let name = if fmt == ImageFormat::Jpeg {
        "JPEG"
    } else {
        "PNG"
    };
    let reader = image::ImageReader::with_format(Cursor::new(&img.data), fmt);
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| format!("undecodable {what} {name}: {e}"))?;
    check_pixels(what, w, h, lim)?;
    // A frame of another size than the session's is refused before it costs a decode.
    check_size(what, w, h, &spec.intrinsics)?;
    image::load_from_memory_with_format(&img.data, fmt)
        .map_err(|e| format!("undecodable {what} {name}: {e}"))
}

fn decode_color(
    img: &proto::Image,
    spec: &FrameSpec,
    lim: &IngestConfig,
) -> Result<ColorImage, String> {
    let rgb = match Encoding::try_from(img.encoding) {
        Ok(Encoding::RawRgb8) => {
            return ColorImage::new(img.width, img.height, img.data.clone())
                .map_err(|e| e.to_string())
        }
        Ok(Encoding::Jpeg) => {
            decode_encoded("colour", img, ImageFormat::Jpeg, spec, lim)?.into_rgb8()
        }
        Ok(Encoding::Png) => {
            decode_encoded("colour", img, ImageFormat::Png, spec, lim)?.into_rgb8()
        }
        _ => {
            return Err(format!(
                "wrong encoding for colour: {}",
                encoding_name(img.encoding)
            ))
        }
    };
    let (w, h) = rgb.dimensions();
    ColorImage::new(w, h, rgb.into_raw()).map_err(|e| e.to_string())
}

fn decode_depth(
    img: &proto::Image,
    spec: &FrameSpec,
    lim: &IngestConfig,
) -> Result<DepthImage, String> {
    let (w, h, data) = match Encoding::try_from(img.encoding) {
        Ok(Encoding::RawU16) => {
            let v = img
                .data
                .chunks_exact(U16_BYTES as usize)
                .map(|c| u16::from_le_bytes([c[0], c[1]]))
                .collect();
            (img.width, img.height, v)
        }
        Ok(Encoding::Png) => match decode_encoded("depth", img, ImageFormat::Png, spec, lim)? {
            DynamicImage::ImageLuma16(b) => (b.width(), b.height(), b.into_raw()),
            other => {
                return Err(format!(
                    "wrong encoding for depth: PNG is {:?}, depth needs 16-bit grayscale",
                    other.color()
                ))
            }
        },
        _ => {
            return Err(format!(
                "wrong encoding for depth: {}",
                encoding_name(img.encoding)
            ))
        }
    };
    DepthImage::new(w, h, data, spec.depth_scale).map_err(|e| e.to_string())
}

/// Decodes colour and depth, checks decoded sizes against the declared ones and the session
/// camera, and prepares the blobs to store.
pub fn decode_frame(
    f: &proto::Frame,
    spec: &FrameSpec,
    lim: &IngestConfig,
) -> Result<Decoded, String> {
    let cimg = f.color.as_ref().ok_or("frame has no colour image")?;
    let color = decode_color(cimg, spec, lim)?;
    check_declared("colour", cimg, color.width, color.height)?;
    check_size("colour", color.width, color.height, &spec.intrinsics)?;
    let depth = match &f.depth {
        Some(d) => {
            let depth = decode_depth(d, spec, lim)?;
            check_declared("depth", d, depth.width, depth.height)?;
            check_size("depth", depth.width, depth.height, &spec.intrinsics)?;
            Some(depth)
        }
        None => None,
    };
    let pose_hint = match &f.pose_hint {
        Some(p) => Some(
            gs_core::pose::pose_from_tum([p.tx, p.ty, p.tz], [p.qx, p.qy, p.qz, p.qw])
                .map_err(|e| format!("pose_hint: {e}"))?,
        ),
        None => None,
    };
    // A GNSS receiver without a fix sends zeros or NaN: the frame is kept, the fix is not.
    let (gps, note) = match &f.gps {
        Some(g) => match gs_core::GeoFix::new(g.lat, g.lon, g.alt) {
            Ok(fix) => (Some(fix), None),
            Err(e) => (None, Some(format!("stored without its gps: {e}"))),
        },
        None => (None, None),
    };
    let mut notes: Vec<String> = note.into_iter().collect();
    let attitude = f.camera_attitude.as_ref().and_then(|a| {
        gs_core::CameraAttitude::new(a.yaw_deg, a.pitch_deg, a.roll_deg)
            .map_err(|e| notes.push(format!("stored without its camera_attitude: {e}")))
            .ok()
    });
    let height_agl = f.height_above_ground_m.and_then(|m| {
        gs_core::HeightAgl::new(m)
            .map_err(|e| notes.push(format!("stored without its height_above_ground_m: {e}")))
            .ok()
    });
    let note = (!notes.is_empty()).then(|| notes.join("; "));
    let (color_blob, depth_blob) = if spec.store_frames {
        (
            Some(color_blob(cimg, &color)?),
            match (&f.depth, &depth) {
                (Some(d), Some(dm)) => Some(depth_blob(d, dm)?),
                _ => None,
            },
        )
    } else {
        (None, None)
    };
    Ok(Decoded {
        frame: RgbdFrame {
            seq: f.seq,
            timestamp_ns: f.timestamp_ns,
            color,
            depth,
            pose_hint,
            gps,
            attitude,
            height_agl,
        },
        color_blob,
        depth_blob,
        note,
    })
}

fn check_declared(what: &str, img: &proto::Image, w: u32, h: u32) -> Result<(), String> {
    if (img.width != 0 || img.height != 0) && (img.width, img.height) != (w, h) {
        return Err(format!(
            "{what} declared {}x{} but decodes to {w}x{h}",
            img.width, img.height
        ));
    }
    Ok(())
}

fn color_blob(img: &proto::Image, c: &ColorImage) -> Result<Blob, String> {
    match Encoding::try_from(img.encoding) {
        Ok(Encoding::Jpeg) => Ok(Blob {
            mime: "image/jpeg".into(),
            data: img.data.clone(),
        }),
        Ok(Encoding::Png) => Ok(Blob {
            mime: "image/png".into(),
            data: img.data.clone(),
        }),
        _ => {
            let buf = image::RgbImage::from_raw(c.width, c.height, c.data.clone())
                .ok_or("colour buffer size")?;
            Ok(Blob {
                mime: "image/png".into(),
                data: encode_png(DynamicImage::ImageRgb8(buf))?,
            })
        }
    }
}

fn depth_blob(img: &proto::Image, d: &DepthImage) -> Result<Blob, String> {
    if Encoding::try_from(img.encoding) == Ok(Encoding::Png) {
        return Ok(Blob {
            mime: "image/png".into(),
            data: img.data.clone(),
        });
    }
    let buf =
        image::ImageBuffer::<image::Luma<u16>, _>::from_raw(d.width, d.height, d.data.clone())
            .ok_or("depth buffer size")?;
    Ok(Blob {
        mime: "image/png".into(),
        data: encode_png(DynamicImage::ImageLuma16(buf))?,
    })
}

/// Encodes an image as PNG (8-bit RGB or 16-bit grayscale).
pub fn encode_png(img: DynamicImage) -> Result<Vec<u8>, String> {
    let mut out = Cursor::new(Vec::new());
    img.write_to(&mut out, ImageFormat::Png)
        .map_err(|e| format!("PNG encoding: {e}"))?;
    Ok(out.into_inner())
}

#[cfg(test)]
#[path = "decode_tests.rs"]
mod tests;
