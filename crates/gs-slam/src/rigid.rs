//! Closed-form rigid fit (Umeyama 1991, no scale) and 3-point RANSAC over 3D-3D matches.

use crate::config::RansacConfig;
use crate::{Result, SlamError};
use gs_core::Pose;
use nalgebra::{Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Points needed for a rigid hypothesis.
const MIN_POINTS: usize = 3;
/// Relative size of the second singular value below which a set counts as collinear.
const COLLINEAR_RATIO: f64 = 1e-6;

/// The rigid transform `T` minimising `sum |T * src_i - dst_i|^2`.
pub fn umeyama(src: &[Point3<f64>], dst: &[Point3<f64>]) -> Result<Pose> {
    if src.len() != dst.len() {
        return Err(SlamError::InvalidInput(format!(
            "{} source vs {} target points",
            src.len(),
            dst.len()
        )));
    }
    if src.len() < MIN_POINTS {
        return Err(SlamError::Degenerate(format!(
            "{} points, need {MIN_POINTS}",
            src.len()
        )));
    }
    let n = src.len() as f64;
    let mu_s = src.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let mu_d = dst.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let mut cov = Matrix3::zeros();
    let mut spread = Matrix3::zeros();
    for (s, d) in src.iter().zip(dst) {
        let (a, b) = (s.coords - mu_s, d.coords - mu_d);
        cov += b * a.transpose();
        spread += a * a.transpose();
    }
    // Collinear (or coincident) sources leave the rotation about their line undetermined.
    let sv = spread.symmetric_eigenvalues();
    let mut sorted = [sv[0], sv[1], sv[2]];
    sorted.sort_by(|a, b| b.total_cmp(a));
    if sorted[0] <= f64::EPSILON || sorted[1] < COLLINEAR_RATIO * sorted[0] {
        return Err(SlamError::Degenerate("points are collinear".into()));
    }
    let svd = cov.svd(true, true);
    let (u, v_t) = match (svd.u, svd.v_t) {
        (Some(u), Some(v)) => (u, v),
        _ => return Err(SlamError::Degenerate("SVD failed".into())),
    };
    let mut s = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        s[(2, 2)] = -1.0;
    }
    let r = u * s * v_t;
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = mu_d - rot * mu_s;
    Ok(Pose::from_parts(Translation3::from(t), rot))
}

/// A RANSAC fit: the pose refitted on all inliers, and the inlier indices.
#[derive(Debug, Clone)]
pub struct RansacFit {
    /// `T_dst_src`.
    pub pose: Pose,
    /// Indices into the match list.
    pub inliers: Vec<usize>,
}

/// 3-point RANSAC: hypotheses from minimal samples, scored by inlier count, refitted.
pub fn ransac(src: &[Point3<f64>], dst: &[Point3<f64>], cfg: &RansacConfig) -> Result<RansacFit> {
    if src.len() != dst.len() {
        return Err(SlamError::InvalidInput(
            "match lists differ in length".into(),
        ));
    }
    let n = src.len();
    if n < cfg.min_inliers.max(MIN_POINTS) {
        return Err(SlamError::NotEnough(format!("{n} matches")));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let thr2 = cfg.inlier_threshold * cfg.inlier_threshold;
    let count = |pose: &Pose| -> Vec<usize> {
        (0..n)
            .filter(|&i| (pose * src[i] - dst[i]).norm_squared() <= thr2)
            .collect()
    };
    let mut best: Vec<usize> = Vec::new();
    for _ in 0..cfg.iterations {
        let (a, b, c) = (
            rng.random_range(0..n),
            rng.random_range(0..n),
            rng.random_range(0..n),
        );
        if a == b || b == c || a == c {
            continue;
        }
        let Ok(pose) = umeyama(&[src[a], src[b], src[c]], &[dst[a], dst[b], dst[c]]) else {
            continue;
        };
        let inl = count(&pose);
        if inl.len() > best.len() {
            best = inl;
        }
    }
    if best.len() < cfg.min_inliers {
        return Err(SlamError::NotEnough(format!(
            "{} RANSAC inliers, need {}",
            best.len(),
            cfg.min_inliers
        )));
    }
    // Refit on the inliers, then once more on the refit's inliers.
    let pick = |idx: &[usize]| -> (Vec<Point3<f64>>, Vec<Point3<f64>>) {
        (
            idx.iter().map(|&i| src[i]).collect(),
            idx.iter().map(|&i| dst[i]).collect(),
        )
    };
    let (s, d) = pick(&best);
    let mut pose = umeyama(&s, &d)?;
    let refined = count(&pose);
    if refined.len() >= best.len() {
        let (s, d) = pick(&refined);
        pose = umeyama(&s, &d)?;
        best = refined;
    }
    Ok(RansacFit {
        pose,
        inliers: best,
    })
}

impl RansacFit {
    /// The inlier pairs of `src` and `dst`.
    pub fn inlier_points(
        &self,
        src: &[Point3<f64>],
        dst: &[Point3<f64>],
    ) -> (Vec<Point3<f64>>, Vec<Point3<f64>>) {
        self.inliers.iter().map(|&i| (src[i], dst[i])).unzip()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn cloud(n: usize, seed: u64) -> Vec<Point3<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                Point3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(1.0..3.0),
                )
            })
            .collect()
    }

    fn truth() -> Pose {
        Pose::new(Vector3::new(0.3, -0.1, 0.25), Vector3::new(0.1, -0.2, 0.15))
    }

    #[test]
    fn umeyama_recovers_noise_free_transform() {
        let src = cloud(20, 1);
        let dst: Vec<_> = src.iter().map(|p| truth() * p).collect();
        let est = umeyama(&src, &dst).expect("fit");
        assert!((est.to_matrix() - truth().to_matrix()).norm() < 1e-9);
    }

    #[test]
    fn degenerate_sets_are_refused() {
        let line: Vec<_> = (0..5)
            .map(|i| Point3::new(i as f64, 2.0 * i as f64, 1.0))
            .collect();
        assert!(matches!(
            umeyama(&line, &line),
            Err(SlamError::Degenerate(_))
        ));
        let two = vec![Point3::origin(), Point3::new(1.0, 0.0, 0.0)];
        assert!(matches!(umeyama(&two, &two), Err(SlamError::Degenerate(_))));
        let same = vec![Point3::new(1.0, 1.0, 1.0); 4];
        assert!(umeyama(&same, &same).is_err());
    }

    #[test]
    fn ransac_survives_forty_percent_outliers() {
        let src = cloud(100, 2);
        let mut dst: Vec<_> = src.iter().map(|p| truth() * p).collect();
        let junk = cloud(40, 3);
        for (i, j) in junk.iter().enumerate() {
            dst[i * 2] = *j + Vector3::new(0.5, 0.5, 0.5);
        }
        let fit = ransac(&src, &dst, &RansacConfig::default()).expect("fit");
        assert!((fit.pose.to_matrix() - truth().to_matrix()).norm() < 1e-6);
        assert_eq!(fit.inliers.len(), 60);
        assert!(fit.inliers.iter().all(|i| i % 2 == 1 || *i >= 80));
    }
}
