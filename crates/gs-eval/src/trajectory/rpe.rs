//! Relative pose error, evo's RPE over consecutive pairs (0, d), (d, 2d), ... of associated poses:
//! E_i = (Q_i^-1 Q_{i+d})^-1 (P_i^-1 P_{i+d}); translation error ||trans(E_i)||, rotation error
//! the angle of rot(E_i) in degrees. Invariant to a rigid alignment of the estimate.

use gs_core::Pose;

/// One relative error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeError {
    /// Index of the first pose of the pair.
    pub index: usize,
    /// Translation error, metres.
    pub translation: f64,
    /// Rotation error, degrees.
    pub rotation_deg: f64,
}

/// Relative errors for consecutive pose pairs `delta` apart, stepping by `delta` as evo's
/// `filter_pairs_by_index` (nothing when `delta` is 0).
pub fn rpe(gt: &[Pose], est: &[Pose], delta: usize) -> Vec<RelativeError> {
    let n = gt.len().min(est.len());
    if delta == 0 || n <= delta {
        return Vec::new();
    }
    (0..n - delta)
        .step_by(delta)
        .map(|i| {
            let q_rel = gt[i].inverse() * gt[i + delta];
            let p_rel = est[i].inverse() * est[i + delta];
            let e = q_rel.inverse() * p_rel;
            RelativeError {
                index: i,
                translation: e.translation.vector.norm(),
                rotation_deg: e.rotation.angle().to_degrees(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    #[test]
    fn constant_offset_has_zero_rpe_and_known_drift_is_found() {
        let gt: Vec<Pose> = (0..5)
            .map(|i| {
                Pose::from_parts(
                    Translation3::new(i as f64, 0.0, 0.0),
                    UnitQuaternion::identity(),
                )
            })
            .collect();
        let offset = Pose::from_parts(
            Translation3::new(3.0, -1.0, 2.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.7),
        );
        let shifted: Vec<Pose> = gt.iter().map(|p| offset * p).collect();
        assert!(rpe(&gt, &shifted, 1)
            .iter()
            .all(|e| e.translation < 1e-12 && e.rotation_deg < 1e-6));
        // Each estimated step is 1.1 m and turns 2 degrees against a straight 1 m step.
        let step = Pose::from_parts(
            Translation3::new(1.1, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 2f64.to_radians()),
        );
        let mut est = vec![Pose::identity()];
        for i in 0..4 {
            est.push(est[i] * step);
        }
        let errs = rpe(&gt, &est, 1);
        assert_eq!(errs.len(), 4);
        for e in &errs {
            assert!((e.translation - 0.1).abs() < 1e-12);
            assert!((e.rotation_deg - 2.0).abs() < 1e-9);
        }
        assert_eq!(
            rpe(&gt, &est, 2)
                .iter()
                .map(|e| e.index)
                .collect::<Vec<_>>(),
            vec![0, 2]
        );
        assert!(rpe(&gt, &est, 0).is_empty());
    }
}
