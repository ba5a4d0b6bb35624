//! Generalised ICP (Segal, Haehnel, Thrun 2009): plane-to-plane alignment of two clouds with
//! per-point plane covariances, Gauss-Newton on SE(3), coarse-to-fine correspondence gates.

use crate::cloud::Cloud;
use crate::config::IcpConfig;
use crate::{Result, SlamError};
use gs_core::Pose;
use nalgebra::{Matrix3, Matrix6, Point3, Vector3, Vector6};

/// The outcome of one alignment.
#[derive(Debug, Clone)]
pub struct IcpResult {
    /// `T_target_source`.
    pub pose: Pose,
    /// Fraction of source points with a correspondence inside the finest gate.
    pub fitness: f64,
    /// RMSE of the correspondence distances inside the finest gate, metres.
    pub rmse: f64,
    /// Correspondences in the final iteration.
    pub correspondences: usize,
    /// Information of the pose (left perturbation, [translation, rotation]).
    pub information: Matrix6<f64>,
}

/// Skew-symmetric cross-product matrix.
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The SE(3) retraction used throughout: translation and rotation vector, applied on the left.
pub fn exp_left(delta: &Vector6<f64>) -> Pose {
    Pose::new(
        Vector3::new(delta[0], delta[1], delta[2]),
        Vector3::new(delta[3], delta[4], delta[5]),
    )
}

/// `pose` with its quaternion renormalised. nalgebra's products of unit quaternions do not
/// renormalise and inverses are conjugates, so the norm error of poses chained frame after
/// frame (and through the keyframe hand-off) grows geometrically until poses explode.
pub fn renormalise(pose: &Pose) -> Pose {
    Pose::from_parts(
        pose.translation,
        nalgebra::UnitQuaternion::new_normalize(pose.rotation.into_inner()),
    )
}

/// The inverse of [`exp_left`] (to first order): [translation, rotation vector].
pub fn log_pose(p: &Pose) -> Vector6<f64> {
    let t = p.translation.vector;
    let r = p.rotation.scaled_axis();
    Vector6::new(t.x, t.y, t.z, r.x, r.y, r.z)
}

struct Linearised {
    h: Matrix6<f64>,
    g: Vector6<f64>,
    count: usize,
    sq_sum: f64,
}

/// Feature correspondences added to the GICP cost: (source point, target point) pairs, each
/// weighted as an isotropic point-to-point term (they pin the directions planes leave free).
#[derive(Debug, Clone, Copy, Default)]
pub struct Anchors<'a> {
    /// Source-frame points.
    pub source: &'a [Point3<f64>],
    /// Target-frame points.
    pub target: &'a [Point3<f64>],
    /// Weight (inverse variance in the GICP covariance units).
    pub weight: f64,
}

fn add_anchors(out: &mut Linearised, anchors: &Anchors, pose: &Pose, gate: f64) {
    let m = Matrix3::identity() * anchors.weight;
    for (p, t) in anchors.source.iter().zip(anchors.target) {
        let q = pose * p;
        let d = q - t;
        if d.norm() > gate {
            continue;
        }
        let mut jac = nalgebra::Matrix3x6::zeros();
        jac.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Matrix3::identity());
        jac.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-skew(&q.coords)));
        let jtm = jac.transpose() * m;
        out.h += jtm * jac;
        out.g += jtm * d;
    }
}

fn linearise(source: &Cloud, target: &Cloud, pose: &Pose, gate: f64) -> Linearised {
    let rot = pose.rotation.to_rotation_matrix().into_inner();
    let gate2 = gate * gate;
    let mut out = Linearised {
        h: Matrix6::zeros(),
        g: Vector6::zeros(),
        count: 0,
        sq_sum: 0.0,
    };
    for (p, cs) in source.points.iter().zip(&source.covs) {
        let q = pose * p;
        let (j, d2) = target.nearest(&q);
        if d2 > gate2 {
            continue;
        }
        let d = q - target.points[j];
        let c = target.covs[j] + rot * cs * rot.transpose();
        let Some(m) = c.try_inverse() else { continue };
        let mut jac = nalgebra::Matrix3x6::zeros();
        jac.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Matrix3::identity());
        jac.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-skew(&q.coords)));
        let jtm = jac.transpose() * m;
        out.h += jtm * jac;
        out.g += jtm * d;
        out.count += 1;
        out.sq_sum += d2;
    }
    out
}

/// Aligns `source` onto `target` starting from `init` (`T_target_source`).
pub fn gicp(source: &Cloud, target: &Cloud, init: &Pose, cfg: &IcpConfig) -> Result<IcpResult> {
    gicp_anchored(source, target, init, &Anchors::default(), cfg)
}

/// [`gicp`] with feature correspondences in the cost as well.
pub fn gicp_anchored(
    source: &Cloud,
    target: &Cloud,
    init: &Pose,
    anchors: &Anchors,
    cfg: &IcpConfig,
) -> Result<IcpResult> {
    let mut pose = *init;
    for &gate in &cfg.max_distances {
        for _ in 0..cfg.iterations.max(1) {
            let mut lin = linearise(source, target, &pose, gate);
            add_anchors(&mut lin, anchors, &pose, gate);
            if lin.count < cfg.min_correspondences {
                return Err(SlamError::NotEnough(format!(
                    "{} GICP correspondences, need {}",
                    lin.count, cfg.min_correspondences
                )));
            }
            let Some(delta) = lin.h.cholesky().map(|c| -c.solve(&lin.g)) else {
                return Err(SlamError::Degenerate(
                    "GICP normal equations singular".into(),
                ));
            };
            pose = renormalise(&(exp_left(&delta) * pose));
            let small = delta.norm() < cfg.convergence;
            if small {
                break;
            }
        }
    }
    let gate = cfg.max_distances.last().copied().unwrap_or(0.05);
    let fin = linearise(source, target, &pose, gate);
    if fin.count < cfg.min_correspondences {
        return Err(SlamError::NotEnough(format!(
            "{} final correspondences",
            fin.count
        )));
    }
    let mut information = fin.h * (cfg.effective_points / fin.count as f64);
    let mut anchored = Linearised {
        h: Matrix6::zeros(),
        g: Vector6::zeros(),
        count: 0,
        sq_sum: 0.0,
    };
    add_anchors(&mut anchored, anchors, &pose, gate);
    information += anchored.h * (cfg.effective_points / fin.count.max(1) as f64);
    Ok(IcpResult {
        pose,
        fitness: fin.count as f64 / source.len() as f64,
        rmse: (fin.sq_sum / fin.count as f64).sqrt(),
        correspondences: fin.count,
        information,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::CloudConfig;

    /// A corner of a room: floor and two walls, sampled on a grid (planes only, like the data).
    fn room() -> Vec<Point3<f64>> {
        let mut v = Vec::new();
        let n = 40;
        for i in 0..n {
            for j in 0..n {
                let (a, b) = (i as f64 * 0.05, j as f64 * 0.05);
                v.push(Point3::new(a - 1.0, 1.0, b + 1.0));
                v.push(Point3::new(-1.0, a - 1.0, b + 1.0));
                v.push(Point3::new(a - 1.0, b - 1.0, 3.0));
            }
        }
        v
    }

    #[test]
    fn gicp_converges_from_a_perturbed_pose() {
        let cfg = CloudConfig::default();
        let pts = room();
        let cols = vec![[0u8; 3]; pts.len()];
        let target = Cloud::from_points(pts.clone(), cols.clone(), &cfg).expect("cloud");
        let truth = Pose::new(
            Vector3::new(0.05, -0.04, 0.06),
            Vector3::new(0.03, -0.05, 0.04),
        );
        let src_pts: Vec<_> = pts.iter().map(|p| truth.inverse() * p).collect();
        let source = Cloud::from_points(src_pts, cols, &cfg).expect("cloud");
        let res = gicp(&source, &target, &Pose::identity(), &IcpConfig::default()).expect("icp");
        let err = res.pose.inverse() * truth;
        assert!(
            err.translation.vector.norm() < 1e-3,
            "t err {}",
            err.translation.vector.norm()
        );
        assert!(
            err.rotation.angle() < 1e-3,
            "r err {}",
            err.rotation.angle()
        );
        assert!(res.fitness > 0.95);
        // Planes in three directions constrain all six degrees of freedom.
        assert!(res.information.symmetric_eigenvalues().min() > 0.0);
    }
}
