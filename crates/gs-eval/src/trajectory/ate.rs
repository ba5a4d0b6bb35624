//! Absolute trajectory error, evo's APE with `translation_part`:
//! APE_i = ||trans(Q_i^-1 P_i)|| = ||t(P_i) - t(Q_i)|| for aligned estimate P and reference Q.

use gs_core::Pose;

/// Per-pose translation errors, metres.
pub fn ape_translation(gt: &[Pose], est: &[Pose]) -> Vec<f64> {
    gt.iter()
        .zip(est)
        .map(|(q, p)| (q.inverse() * p).translation.vector.norm())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn ape_is_the_position_difference() {
        let rot = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let q = Pose::from_parts(Translation3::new(1.0, 2.0, 3.0), rot);
        let p = Pose::from_parts(Translation3::new(1.0, 2.0, 3.5), UnitQuaternion::identity());
        let e = ape_translation(&[q, q], &[p, q]);
        assert!((e[0] - 0.5).abs() < 1e-12);
        assert!(e[1].abs() < 1e-12);
    }
}
