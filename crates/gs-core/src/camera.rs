//! The pinhole camera with the thesis distortion model (eq. 2.5-2.7, Bouguet's convention):
//! radial k1, k2, k5 and tangential k3, k4 on normalised image coordinates.

use crate::CoreError;
use nalgebra::{Point2, Point3};
use serde::{Deserialize, Serialize};

/// Fixed-point iterations used to invert the distortion; converges to well under 1e-9 for
/// the distortion magnitudes of real lenses.
const UNDISTORT_ITERATIONS: usize = 30;

/// Lens distortion coefficients, thesis order.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Distortion {
    /// Radial, r^2.
    pub k1: f64,
    /// Radial, r^4.
    pub k2: f64,
    /// Tangential (p1 in OpenCV's naming).
    pub k3: f64,
    /// Tangential (p2 in OpenCV's naming).
    pub k4: f64,
    /// Radial, r^6.
    pub k5: f64,
}

impl Distortion {
    /// Reads `[k1, k2, k3, k4, k5]`; shorter lists pad with zeros, empty means none.
    pub fn from_slice(c: &[f64]) -> Result<Option<Self>, CoreError> {
        if c.is_empty() {
            return Ok(None);
        }
        if c.len() > 5 {
            return Err(CoreError::InvalidIntrinsics(format!(
                "distortion has {} coefficients, at most 5 (k1, k2, k3, k4, k5)",
                c.len()
            )));
        }
        if c.iter().any(|v| !v.is_finite()) {
            return Err(CoreError::InvalidIntrinsics(
                "distortion coefficient is not finite".into(),
            ));
        }
        let g = |i: usize| c.get(i).copied().unwrap_or(0.0);
        Ok(Some(Self {
            k1: g(0),
            k2: g(1),
            k3: g(2),
            k4: g(3),
            k5: g(4),
        }))
    }

    /// The coefficients as `[k1, k2, k3, k4, k5]`.
    pub fn to_vec(&self) -> Vec<f64> {
        vec![self.k1, self.k2, self.k3, self.k4, self.k5]
    }

    /// Applies the distortion to normalised coordinates (eq. 2.6-2.7).
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let r2 = x * x + y * y;
        let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2 + self.k5 * r2 * r2 * r2;
        let dx = 2.0 * self.k3 * x * y + self.k4 * (r2 + 2.0 * x * x);
        let dy = self.k3 * (r2 + 2.0 * y * y) + 2.0 * self.k4 * x * y;
        (radial * x + dx, radial * y + dy)
    }

    /// Inverts [`Distortion::distort`] by fixed-point iteration.
    pub fn undistort(&self, xd: f64, yd: f64) -> (f64, f64) {
        let (mut x, mut y) = (xd, yd);
        for _ in 0..UNDISTORT_ITERATIONS {
            let r2 = x * x + y * y;
            let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2 + self.k5 * r2 * r2 * r2;
            let dx = 2.0 * self.k3 * x * y + self.k4 * (r2 + 2.0 * x * x);
            let dy = self.k3 * (r2 + 2.0 * y * y) + 2.0 * self.k4 * x * y;
            x = (xd - dx) / radial;
            y = (yd - dy) / radial;
        }
        (x, y)
    }
}

/// Camera intrinsics: focal lengths and principal point in pixels, image size, distortion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Lens distortion; `None` is an ideal pinhole.
    pub distortion: Option<Distortion>,
}

impl Intrinsics {
    /// The Kinect defaults of the thesis (fx = fy = 525, cx = 319.5, cy = 239.5, 640x480).
    pub fn kinect() -> Self {
        Self {
            fx: 525.0,
            fy: 525.0,
            cx: 319.5,
            cy: 239.5,
            width: 640,
            height: 480,
            distortion: None,
        }
    }

    /// Checks that the values describe a camera: finite, positive focal lengths and size.
    pub fn validate(&self) -> Result<(), CoreError> {
        let named = [
            ("fx", self.fx),
            ("fy", self.fy),
            ("cx", self.cx),
            ("cy", self.cy),
        ];
        for (name, v) in named {
            if !v.is_finite() {
                return Err(CoreError::InvalidIntrinsics(format!(
                    "{name} is not finite ({v})"
                )));
            }
        }
        if self.fx <= 0.0 || self.fy <= 0.0 {
            return Err(CoreError::InvalidIntrinsics(format!(
                "focal lengths must be positive (fx={}, fy={})",
                self.fx, self.fy
            )));
        }
        if self.width == 0 || self.height == 0 {
            return Err(CoreError::InvalidIntrinsics(format!(
                "image size must be positive ({}x{})",
                self.width, self.height
            )));
        }
        if let Some(d) = &self.distortion {
            Distortion::from_slice(&d.to_vec())?;
        }
        Ok(())
    }

    /// Projects a camera-frame point (z forward) to pixels; `None` behind the camera.
    pub fn project(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        if p.z <= 0.0 || !p.z.is_finite() {
            return None;
        }
        let (mut x, mut y) = (p.x / p.z, p.y / p.z);
        if let Some(d) = &self.distortion {
            (x, y) = d.distort(x, y);
        }
        Some(Point2::new(self.fx * x + self.cx, self.fy * y + self.cy))
    }

    /// Back-projects pixel (u, v) at depth z (metres along the optical axis).
    pub fn back_project(&self, u: f64, v: f64, z: f64) -> Point3<f64> {
        let (x, y) = self.normalize(u, v);
        Point3::new(x * z, y * z, z)
    }

    /// Pixel to undistorted normalised coordinates (x/z, y/z).
    pub fn normalize(&self, u: f64, v: f64) -> (f64, f64) {
        let (xd, yd) = ((u - self.cx) / self.fx, (v - self.cy) / self.fy);
        match &self.distortion {
            Some(d) => d.undistort(xd, yd),
            None => (xd, yd),
        }
    }

    /// True when the pixel lies inside the image.
    pub fn contains(&self, p: &Point2<f64>) -> bool {
        p.x >= 0.0 && p.y >= 0.0 && p.x < self.width as f64 && p.y < self.height as f64
    }

    /// The same camera for an image scaled by `s` (e.g. 0.5 for half resolution).
    pub fn scaled(&self, s: f64) -> Self {
        Self {
            fx: self.fx * s,
            fy: self.fy * s,
            cx: (self.cx + 0.5) * s - 0.5,
            cy: (self.cy + 0.5) * s - 0.5,
            width: (self.width as f64 * s).round() as u32,
            height: (self.height as f64 * s).round() as u32,
            distortion: self.distortion,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn distorted() -> Intrinsics {
        Intrinsics {
            distortion: Some(Distortion {
                k1: -0.28,
                k2: 0.07,
                k3: 0.001,
                k4: -0.002,
                k5: 0.01,
            }),
            ..Intrinsics::kinect()
        }
    }

    #[test]
    fn pinhole_projection_round_trips() {
        let k = Intrinsics::kinect();
        let p = Point3::new(0.3, -0.2, 2.0);
        let px = k.project(&p).expect("in front");
        assert!((px.x - (525.0 * 0.15 + 319.5)).abs() < 1e-12);
        let q = k.back_project(px.x, px.y, 2.0);
        assert!((q - p).norm() < 1e-12);
    }

    #[test]
    fn distortion_moves_points_and_round_trips() {
        let k = distorted();
        let p = Point3::new(0.8, 0.5, 2.0);
        let px = k.project(&p).expect("in front");
        let ideal = Intrinsics::kinect().project(&p).expect("in front");
        // Barrel distortion (k1 < 0) pulls the corner towards the centre.
        assert!((px - ideal).norm() > 1.0);
        let q = k.back_project(px.x, px.y, 2.0);
        assert!((q - p).norm() < 1e-9, "round trip error {}", (q - p).norm());
    }

    #[test]
    fn tangential_terms_follow_eq_2_7() {
        let d = Distortion {
            k3: 0.01,
            k4: 0.02,
            ..Default::default()
        };
        let (x, y) = (0.3, 0.2);
        let r2 = x * x + y * y;
        let (xd, yd) = d.distort(x, y);
        assert!((xd - (x + 2.0 * 0.01 * x * y + 0.02 * (r2 + 2.0 * x * x))).abs() < 1e-15);
        assert!((yd - (y + 0.01 * (r2 + 2.0 * y * y) + 2.0 * 0.02 * x * y)).abs() < 1e-15);
    }

    #[test]
    fn invalid_intrinsics_are_refused_with_reason() {
        let mut k = Intrinsics::kinect();
        k.fx = f64::NAN;
        assert!(k.validate().unwrap_err().to_string().contains("fx"));
        let mut k = Intrinsics::kinect();
        k.fy = -1.0;
        assert!(k.validate().is_err());
        let mut k = Intrinsics::kinect();
        k.width = 0;
        assert!(k.validate().is_err());
        assert!(Distortion::from_slice(&[0.0; 6]).is_err());
        assert!(Distortion::from_slice(&[f64::INFINITY]).is_err());
        assert_eq!(Distortion::from_slice(&[]).expect("empty ok"), None);
    }

    #[test]
    fn behind_camera_does_not_project() {
        assert!(Intrinsics::kinect()
            .project(&Point3::new(0.0, 0.0, -1.0))
            .is_none());
    }
}
