//! Decoded images and RGB-D frames as plain buffers (row-major, no padding).

use crate::{CoreError, Pose};

/// An 8-bit RGB image.
#[derive(Debug, Clone, PartialEq)]
pub struct ColorImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGB bytes, `width * height * 3`.
    pub data: Vec<u8>,
}

impl ColorImage {
    /// Wraps a buffer after checking its length.
    pub fn new(width: u32, height: u32, data: Vec<u8>) -> Result<Self, CoreError> {
        let want = width as usize * height as usize * 3;
        if data.len() != want {
            return Err(CoreError::InvalidImage(format!(
                "RGB8 {width}x{height} needs {want} bytes, got {}",
                data.len()
            )));
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// The RGB value at (x, y); callers keep x, y inside the image.
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }
}

/// A 16-bit depth image; `0` means no measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Raw depth values, `width * height`.
    pub data: Vec<u16>,
    /// Units per metre (5000 for TUM, 1000 for millimetres).
    pub scale: f32,
}

impl DepthImage {
    /// Wraps a buffer after checking its length and scale.
    pub fn new(width: u32, height: u32, data: Vec<u16>, scale: f32) -> Result<Self, CoreError> {
        let want = width as usize * height as usize;
        if data.len() != want {
            return Err(CoreError::InvalidImage(format!(
                "depth {width}x{height} needs {want} values, got {}",
                data.len()
            )));
        }
        if !(scale.is_finite() && scale > 0.0) {
            return Err(CoreError::InvalidImage(format!(
                "depth scale must be positive, got {scale}"
            )));
        }
        Ok(Self {
            width,
            height,
            data,
            scale,
        })
    }

    /// Depth in metres at (x, y), `None` where there is no measurement.
    pub fn metres(&self, x: u32, y: u32) -> Option<f32> {
        let v = self.data[y as usize * self.width as usize + x as usize];
        (v != 0).then(|| v as f32 / self.scale)
    }
}

/// One frame as the pipeline sees it: colour, optional registered depth, and hints.
#[derive(Debug, Clone)]
pub struct RgbdFrame {
    /// Sequence number, increasing per session.
    pub seq: u64,
    /// Capture time, nanoseconds since the Unix epoch (or the dataset's clock).
    pub timestamp_ns: i64,
    /// Colour image.
    pub color: ColorImage,
    /// Depth registered to the colour image, if the drone has a depth camera.
    pub depth: Option<DepthImage>,
    /// Odometry hint (camera-to-world), if the drone sent one.
    pub pose_hint: Option<Pose>,
    /// GNSS fix taken with this frame, if the drone sent one (not every frame has one).
    pub gps: Option<crate::GeoFix>,
    /// The colour camera's attitude in local ENU, if the drone sent it (gimbal or autopilot).
    pub attitude: Option<crate::CameraAttitude>,
    /// The camera's height above the ground, if the drone sent it.
    pub height_agl: Option<crate::HeightAgl>,
}
