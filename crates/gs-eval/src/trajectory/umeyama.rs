//! Least-squares similarity / rigid alignment of point sets (Umeyama 1991), as evo's
//! `geometry.umeyama_alignment`: finds (R, t, c) minimising Σ ||y_i - (c R x_i + t)||².

use crate::{EvalError, Result};
use gs_core::Pose;
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// Fewest points an alignment accepts.
pub const MIN_POINTS: usize = 3;

/// The alignment: y ≈ scale * rotation * x + translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// Rotation.
    pub rotation: Rotation3<f64>,
    /// Translation.
    pub translation: Vector3<f64>,
    /// Scale (1 for a rigid alignment).
    pub scale: f64,
}

impl Similarity {
    /// Applies the alignment to a pose as evo's `transform` + `scale` do:
    /// position -> c R p + t, orientation -> R q.
    pub fn apply(&self, p: &Pose) -> Pose {
        let rot = UnitQuaternion::from_rotation_matrix(&self.rotation);
        let t = self.rotation * p.translation.vector * self.scale + self.translation;
        Pose::from_parts(Translation3::from(t), rot * p.rotation)
    }
}

/// Aligns points `x` onto `y` (same length, at least 3, not all collinear).
pub fn umeyama(x: &[Vector3<f64>], y: &[Vector3<f64>], with_scale: bool) -> Result<Similarity> {
    if x.len() != y.len() || x.len() < MIN_POINTS {
        return Err(EvalError::Invalid(format!(
            "Umeyama needs two equal sets of >= {MIN_POINTS} points, got {} and {}",
            x.len(),
            y.len()
        )));
    }
    let n = x.len() as f64;
    let mean_x = x.iter().sum::<Vector3<f64>>() / n;
    let mean_y = y.iter().sum::<Vector3<f64>>() / n;
    let sigma_x = x.iter().map(|p| (p - mean_x).norm_squared()).sum::<f64>() / n;
    let cov = x
        .iter()
        .zip(y)
        .map(|(px, py)| (py - mean_y) * (px - mean_x).transpose())
        .sum::<Matrix3<f64>>()
        / n;
    let svd = cov.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(EvalError::Invalid("SVD failed".into()));
    };
    let d = svd.singular_values;
    if d.iter().filter(|s| **s > f64::EPSILON).count() < 2 {
        return Err(EvalError::Invalid(
            "degenerate point set (collinear or coincident)".into(),
        ));
    }
    // Kabsch: flip the axis of the smallest singular value when the fit would be a reflection.
    let mut s = Matrix3::identity();
    if u.determinant() * v_t.determinant() < 0.0 {
        let k = d.imin();
        s[(k, k)] = -1.0;
    }
    let r = u * s * v_t;
    let scale = if with_scale {
        (Matrix3::from_diagonal(&d) * s).trace() / sigma_x
    } else {
        1.0
    };
    let translation = mean_y - scale * r * mean_x;
    Ok(Similarity {
        rotation: Rotation3::from_matrix_unchecked(r),
        translation,
        scale,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_similarity() {
        let rot = Rotation3::from_euler_angles(0.3, -0.2, 1.1);
        let t = Vector3::new(1.0, -2.0, 0.5);
        let x: Vec<Vector3<f64>> = (0..20)
            .map(|i| {
                let f = i as f64;
                Vector3::new(f.sin(), (0.7 * f).cos(), 0.1 * f)
            })
            .collect();
        let y: Vec<_> = x.iter().map(|p| rot * p * 2.0 + t).collect();
        let s = umeyama(&x, &y, true).expect("fits");
        assert!((s.scale - 2.0).abs() < 1e-9);
        assert!((s.rotation.matrix() - rot.matrix()).norm() < 1e-9);
        assert!((s.translation - t).norm() < 1e-9);
        let rigid = umeyama(&x, &y, false).expect("fits");
        assert_eq!(rigid.scale, 1.0);
        assert!((rigid.rotation.matrix() - rot.matrix()).norm() < 1e-9);
    }

    #[test]
    fn refuses_degenerate_sets() {
        let line: Vec<_> = (0..5).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        assert!(umeyama(&line, &line, false).is_err());
        assert!(umeyama(&line[..2], &line[..2], false).is_err());
        let point = vec![Vector3::new(1.0, 1.0, 1.0); 4];
        assert!(umeyama(&point, &point, false).is_err());
    }
}
