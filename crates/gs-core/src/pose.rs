//! Rigid poses (SE(3)) and the TUM text convention (tx ty tz qx qy qz qw).

use crate::CoreError;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

/// A rigid transform; by convention `T_world_cam` (camera-to-world) unless named otherwise.
pub type Pose = Isometry3<f64>;

/// Builds a pose from TUM order: translation then quaternion (x, y, z, w).
pub fn pose_from_tum(t: [f64; 3], q: [f64; 4]) -> Result<Pose, CoreError> {
    if t.iter().chain(q.iter()).any(|v| !v.is_finite()) {
        return Err(CoreError::InvalidPose("non-finite value".into()));
    }
    let quat = Quaternion::new(q[3], q[0], q[1], q[2]);
    if quat.norm() < 1e-9 {
        return Err(CoreError::InvalidPose("zero quaternion".into()));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_quaternion(quat),
    ))
}

/// A pose in TUM order: `[tx, ty, tz, qx, qy, qz, qw]`.
pub fn pose_to_tum(p: &Pose) -> [f64; 7] {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    [t.x, t.y, t.z, q.i, q.j, q.k, q.w]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tum_round_trip() {
        let p = pose_from_tum([1.0, 2.0, 3.0], [0.1, 0.2, 0.3, 0.9]).expect("valid");
        let back = pose_from_tum([1.0, 2.0, 3.0], {
            let v = pose_to_tum(&p);
            [v[3], v[4], v[5], v[6]]
        })
        .expect("valid");
        assert!((p.to_matrix() - back.to_matrix()).norm() < 1e-12);
        assert!(pose_from_tum([0.0; 3], [0.0; 4]).is_err());
        assert!(pose_from_tum([f64::NAN, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]).is_err());
    }
}
