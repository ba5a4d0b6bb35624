//! Depth image to a subsampled, coloured point cloud in the camera frame.

use super::config::CloudConfig;
use crate::{MtdtError, Result};
use gs_core::{ColorImage, DepthImage, Intrinsics};
use nalgebra::Vector3;

/// One measured point: camera-frame position (metres) and its colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudPoint {
    /// Position in the camera frame (x right, y down, z forward).
    pub p: Vector3<f32>,
    /// RGB colour of the pixel (grey when there is no colour image).
    pub rgb: [u8; 3],
}

/// Largest |x/z| or |y/z| of a usable ray (89.94 degrees off axis): extreme intrinsics give
/// rays beyond it or NaN, whose points would land at voxel keys near the i32 limits.
const MAX_RAY_SLOPE: f32 = 1e3;

/// Normalised rays of the sampled pixels, computed once per camera (undistortion is costly).
#[derive(Debug, Clone)]
pub struct RayTable {
    intrinsics: Intrinsics,
    stride: u32,
    cols: u32,
    rows: u32,
    /// (x/z, y/z) per sampled pixel, row-major.
    rays: Vec<(f32, f32)>,
}

impl RayTable {
    /// The rays of every `stride`-th pixel of `intrinsics`' image.
    pub fn new(intrinsics: &Intrinsics, stride: u32) -> Self {
        let stride = stride.max(1);
        let cols = intrinsics.width.div_ceil(stride);
        let rows = intrinsics.height.div_ceil(stride);
        let mut rays = Vec::with_capacity((cols * rows) as usize);
        for r in 0..rows {
            for c in 0..cols {
                let (x, y) = intrinsics.normalize((c * stride) as f64, (r * stride) as f64);
                rays.push((x as f32, y as f32));
            }
        }
        Self {
            intrinsics: intrinsics.clone(),
            stride,
            cols,
            rows,
            rays,
        }
    }

    /// True when this table was built for the same camera and stride.
    pub fn matches(&self, intrinsics: &Intrinsics, stride: u32) -> bool {
        self.stride == stride.max(1) && &self.intrinsics == intrinsics
    }
}

/// Back-projects every sampled pixel with a valid depth into the camera frame.
pub fn depth_to_cloud(
    depth: &DepthImage,
    color: Option<&ColorImage>,
    rays: &RayTable,
    cfg: &CloudConfig,
) -> Result<Vec<CloudPoint>> {
    if depth.width != rays.intrinsics.width || depth.height != rays.intrinsics.height {
        return Err(MtdtError::InvalidInput(format!(
            "depth is {}x{}, intrinsics say {}x{}",
            depth.width, depth.height, rays.intrinsics.width, rays.intrinsics.height
        )));
    }
    if let Some(c) = color {
        if c.width != depth.width || c.height != depth.height {
            return Err(MtdtError::InvalidInput(format!(
                "colour is {}x{}, depth is {}x{}; they must be registered",
                c.width, c.height, depth.width, depth.height
            )));
        }
    }
    let inv_scale = 1.0 / depth.scale;
    let w = depth.width as usize;
    let mut out = Vec::with_capacity(rays.rays.len());
    for r in 0..rays.rows {
        let v = (r * rays.stride) as usize;
        for c in 0..rays.cols {
            let u = (c * rays.stride) as usize;
            let raw = depth.data[v * w + u];
            if raw == 0 {
                continue;
            }
            let z = raw as f32 * inv_scale;
            if z < cfg.min_depth || z > cfg.max_depth {
                continue;
            }
            let (x, y) = rays.rays[(r * rays.cols + c) as usize];
            // Written so that NaN fails it too.
            if !(x.abs() <= MAX_RAY_SLOPE && y.abs() <= MAX_RAY_SLOPE) {
                continue;
            }
            let rgb = match color {
                Some(img) => {
                    let i = (v * w + u) * 3;
                    [img.data[i], img.data[i + 1], img.data[i + 2]]
                }
                None => [128, 128, 128],
            };
            out.push(CloudPoint {
                p: Vector3::new(x * z, y * z, z),
                rgb,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_wall_back_projects_to_its_depth() {
        let k = Intrinsics::kinect();
        let depth = DepthImage::new(640, 480, vec![10000; 640 * 480], 5000.0).expect("depth");
        let rays = RayTable::new(&k, 4);
        let cloud = depth_to_cloud(&depth, None, &rays, &CloudConfig::default()).expect("cloud");
        assert_eq!(cloud.len(), 160 * 120);
        assert!(cloud.iter().all(|p| (p.p.z - 2.0).abs() < 1e-6));
        // Pixel (0, 0) looks left and up.
        let first = cloud[0].p;
        assert!((first.x - (-319.5 / 525.0 * 2.0)).abs() < 1e-4);
        assert!(first.y < 0.0);
    }

    #[test]
    fn missing_and_far_depth_is_dropped_and_sizes_are_checked() {
        let k = Intrinsics::kinect();
        let mut data = vec![0u16; 640 * 480];
        data[0] = 1000; // 1 m
        data[2] = 60000; // 12 m: beyond max_depth
        let depth = DepthImage::new(640, 480, data, 1000.0).expect("depth");
        let rays = RayTable::new(&k, 2);
        let cloud = depth_to_cloud(&depth, None, &rays, &CloudConfig::default()).expect("cloud");
        assert_eq!(cloud.len(), 1);
        let small = DepthImage::new(2, 2, vec![1; 4], 1000.0).expect("depth");
        assert!(depth_to_cloud(&small, None, &rays, &CloudConfig::default()).is_err());
    }
}
