//! Where a colour camera looks: its attitude over the ground as gimbals report it, and its
//! height above the ground, for placing a person seen in the image on the ground.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Largest |pitch|, degrees (straight down or up).
const MAX_PITCH_DEG: f64 = 90.0;
/// Largest |roll|, degrees.
const MAX_ROLL_DEG: f64 = 180.0;
/// Largest |yaw|, degrees (a heading may be sent in [0, 360) or [-180, 180]).
const MAX_YAW_DEG: f64 = 360.0;
/// Lowest height above ground a drone may claim, metres (a camera below its take-off
/// point, e.g. flying down a slope, is negative; less than this is garbage).
pub const MIN_AGL_M: f64 = -500.0;
/// Highest height above ground a drone may claim, metres.
pub const MAX_AGL_M: f64 = 10_000.0;

/// The colour camera's orientation in the local East-North-Up frame, degrees, as a gimbal
/// reports it: `yaw` is the heading of the optical axis clockwise from true north (0 north,
/// 90 east), `pitch` its elevation above the horizon (0 level, -90 straight down), `roll` the
/// turn about the optical axis (positive: the image's right side down).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraAttitude {
    /// Heading, degrees clockwise from true north.
    pub yaw_deg: f64,
    /// Elevation of the optical axis, degrees (negative looks down).
    pub pitch_deg: f64,
    /// Roll about the optical axis, degrees.
    pub roll_deg: f64,
}

fn in_range(what: &str, v: f64, max: f64) -> Result<f64, crate::CoreError> {
    if v.is_finite() && v.abs() <= max {
        Ok(v)
    } else {
        Err(crate::CoreError::InvalidAttitude(format!(
            "{what} {v} is not in [-{max}, {max}] degrees"
        )))
    }
}

impl CameraAttitude {
    /// A checked attitude: finite, |pitch| <= 90, |roll| <= 180, |yaw| <= 360; the error says
    /// which value is wrong.
    pub fn new(yaw_deg: f64, pitch_deg: f64, roll_deg: f64) -> Result<Self, crate::CoreError> {
        Ok(Self {
            yaw_deg: in_range("yaw", yaw_deg, MAX_YAW_DEG)?,
            pitch_deg: in_range("pitch", pitch_deg, MAX_PITCH_DEG)?,
            roll_deg: in_range("roll", roll_deg, MAX_ROLL_DEG)?,
        })
    }

    /// The camera's optical frame (x right, y down, z forward) in ENU: R_enu_cam.
    pub fn rotation_enu(&self) -> UnitQuaternion<f64> {
        let (yaw, pitch, roll) = (
            self.yaw_deg.to_radians(),
            self.pitch_deg.to_radians(),
            self.roll_deg.to_radians(),
        );
        let forward = Vector3::new(
            yaw.sin() * pitch.cos(),
            yaw.cos() * pitch.cos(),
            pitch.sin(),
        );
        // Right of the heading, level; defined by yaw alone, so straight down has one.
        let right = Vector3::new(yaw.cos(), -yaw.sin(), 0.0);
        let down = forward.cross(&right);
        let (r, d) = (
            right * roll.cos() + down * roll.sin(),
            down * roll.cos() - right * roll.sin(),
        );
        let m = Matrix3::from_columns(&[r, d, forward]);
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
    }

    /// The attitude of a camera whose optical frame is `r` in ENU (the inverse of
    /// [`Self::rotation_enu`]; roll is 0 when the camera looks straight up or down).
    pub fn from_rotation_enu(r: &UnitQuaternion<f64>) -> Self {
        let f = r * Vector3::z();
        let x = r * Vector3::x();
        let pitch = f.z.clamp(-1.0, 1.0).asin();
        let level = f.xy().norm() > 1e-9;
        // Heading of the optical axis, or (looking straight down or up) of the image's top.
        let yaw = if level {
            f.x.atan2(f.y)
        } else {
            (-x.y).atan2(x.x)
        };
        let right = Vector3::new(yaw.cos(), -yaw.sin(), 0.0);
        let down = f.cross(&right);
        let roll = x.dot(&down).atan2(x.dot(&right));
        Self {
            yaw_deg: yaw.to_degrees().rem_euclid(360.0),
            pitch_deg: pitch.to_degrees(),
            roll_deg: roll.to_degrees(),
        }
    }
}

/// The camera's height above the ground under it, metres (barometer or rangefinder, as the
/// autopilot reports "relative altitude").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HeightAgl(pub f64);

impl HeightAgl {
    /// A checked height in [`MIN_AGL_M`, `MAX_AGL_M`].
    pub fn new(m: f64) -> Result<Self, crate::CoreError> {
        if m.is_finite() && (MIN_AGL_M..=MAX_AGL_M).contains(&m) {
            Ok(Self(m))
        } else {
            Err(crate::CoreError::InvalidAttitude(format!(
                "height above ground {m} m is not in [{MIN_AGL_M}, {MAX_AGL_M}] m"
            )))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn att(y: f64, p: f64, r: f64) -> CameraAttitude {
        CameraAttitude::new(y, p, r).expect("valid")
    }

    #[test]
    fn the_optical_axis_points_where_heading_and_pitch_say() {
        let close = |a: Vector3<f64>, b: Vector3<f64>| (a - b).norm() < 1e-9;
        // Level, heading east: forward is east, image right is south, image down is down.
        let r = att(90.0, 0.0, 0.0).rotation_enu();
        assert!(close(r * Vector3::z(), Vector3::x()));
        assert!(close(r * Vector3::x(), -Vector3::y()));
        assert!(close(r * Vector3::y(), -Vector3::z()));
        // Straight down, heading north: the image's top is north.
        let r = att(0.0, -90.0, 0.0).rotation_enu();
        assert!(close(r * Vector3::z(), -Vector3::z()));
        assert!(close(r * -Vector3::y(), Vector3::y()));
        // Roll right: the image's right side goes down.
        let r = att(0.0, 0.0, 30.0).rotation_enu();
        assert!((r * Vector3::x()).z < -0.49);
        // Round trip.
        for (y, p, ro) in [
            (30.0, -45.0, 5.0),
            (200.0, -60.0, -10.0),
            (350.0, 10.0, 0.0),
        ] {
            let back = CameraAttitude::from_rotation_enu(&att(y, p, ro).rotation_enu());
            assert!((back.yaw_deg - y).abs() < 1e-6, "{back:?}");
            assert!((back.pitch_deg - p).abs() < 1e-6, "{back:?}");
            assert!((back.roll_deg - ro).abs() < 1e-6, "{back:?}");
        }
    }

    #[test]
    fn attitudes_and_heights_out_of_range_are_refused_with_the_value() {
        let e = CameraAttitude::new(0.0, -95.0, 0.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("pitch") && e.contains("-95"), "{e}");
        assert!(CameraAttitude::new(f64::NAN, 0.0, 0.0).is_err());
        assert!(CameraAttitude::new(0.0, 0.0, 181.0).is_err());
        assert!(HeightAgl::new(25.0).is_ok());
        let e = HeightAgl::new(f64::INFINITY).unwrap_err().to_string();
        assert!(e.contains("inf"), "{e}");
        assert!(HeightAgl::new(-1e6).is_err());
    }
}
