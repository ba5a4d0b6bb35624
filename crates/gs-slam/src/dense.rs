//! Dense RGB-D alignment (Steinbrücker et al. 2011, Kerl et al. 2013; Open3D's hybrid term):
//! photometric and depth residuals of every (subsampled) source pixel warped into the target,
//! Huber-weighted Gauss-Newton on SE(3), coarse to fine over an image pyramid. Unlike GICP on
//! planar scenes it uses the texture the planes carry, and unlike sparse features it needs none
//! to be distinctive.

use crate::config::DenseConfig;
use crate::icp::{exp_left, renormalise};
use crate::pyramid::{DepthJump, Level, Pyramid};
use crate::{Result, SlamError};
use gs_core::Pose;
use nalgebra::{Matrix6, Point3, Vector6};

/// The outcome of one dense alignment.
#[derive(Debug, Clone)]
pub struct DenseResult {
    /// `T_target_source`.
    pub pose: Pose,
    /// Fraction of source pixels on a continuous surface with a consistent correspondence at
    /// the finest level.
    pub inlier_ratio: f64,
    /// Correspondences at the finest level.
    pub correspondences: usize,
    /// RMSE of the intensity residuals (intensity in [0, 1]).
    pub intensity_rmse: f64,
    /// RMSE of the depth residuals, metres.
    pub depth_rmse: f64,
    /// Information of the pose (left perturbation, [translation, rotation]), scaled to
    /// `effective_points` independent pixels.
    pub information: Matrix6<f64>,
}

/// Normal equations and residual sums of one linearisation.
#[derive(Default)]
struct Normal {
    h: Matrix6<f64>,
    g: Vector6<f64>,
    count: usize,
    sq_i: f64,
    sq_d: f64,
}

fn huber(e: f64, k: f64) -> f64 {
    let a = e.abs();
    if a <= k {
        1.0
    } else {
        k / a
    }
}

/// Source pixels of a level with valid depth, back-projected: (point, intensity).
fn source_points(l: &Level, stride: usize) -> Vec<(Point3<f64>, f32)> {
    let [fx, fy, cx, cy] = l.k;
    let mut out = Vec::new();
    for y in (0..l.height).step_by(stride.max(1)) {
        for x in (0..l.width).step_by(stride.max(1)) {
            let i = y * l.width + x;
            let z = l.depth[i] as f64;
            // Only pixels on a continuous surface (their depth gradient exists): an edge or
            // an isolated pixel has no reliable match, and counting it would make the overlap
            // depend on how much of a scene is edges and holes rather than on the motion.
            if z <= 0.0 || l.dgrad[i][0].is_nan() {
                continue;
            }
            let p = Point3::new((x as f64 - cx) / fx * z, (y as f64 - cy) / fy * z, z);
            out.push((p, l.gray[i]));
        }
    }
    out
}

/// The image-space row `[a, b, c]` (d value / d q) through the projection, times dq/dxi.
#[inline]
fn twist_row(a: f64, b: f64, c: f64, q: &Point3<f64>) -> Vector6<f64> {
    Vector6::new(
        a,
        b,
        c,
        -b * q.z + c * q.y,
        a * q.z - c * q.x,
        -a * q.y + b * q.x,
    )
}

fn linearise(src: &[(Point3<f64>, f32)], target: &Level, pose: &Pose, cfg: &DenseConfig) -> Normal {
    let [fx, fy, cx, cy] = target.k;
    let jump = DepthJump::new(cfg, fx);
    let mut n = Normal::default();
    let wi = 1.0 / (cfg.intensity_sigma * cfg.intensity_sigma);
    for (p, gs) in src {
        let q = pose * p;
        if q.z <= cfg.min_depth {
            continue;
        }
        let iz = 1.0 / q.z;
        let (u, v) = (fx * q.x * iz + cx, fy * q.y * iz + cy);
        let Some(s) = target.sample(u, v, jump) else {
            continue;
        };
        let rd = s.depth as f64 - q.z;
        if rd.abs() > cfg.max_depth_residual {
            continue;
        }
        let ri = (s.gray - gs) as f64;
        // Axial depth noise grows with z^2 (Khoshelham & Elberink 2012).
        let sd = cfg.depth_sigma * q.z * q.z;
        let wd = 1.0 / (sd * sd);
        let (gx, gy) = (s.grad[0] as f64 * fx * iz, s.grad[1] as f64 * fy * iz);
        let ji = twist_row(gx, gy, -(gx * q.x + gy * q.y) * iz, &q);
        let (dx, dy) = (s.dgrad[0] as f64 * fx * iz, s.dgrad[1] as f64 * fy * iz);
        let mut jd = twist_row(dx, dy, -(dx * q.x + dy * q.y) * iz, &q);
        // Minus d(q.z)/dxi: the predicted depth moves with the point itself.
        jd -= Vector6::new(0.0, 0.0, 1.0, q.y, -q.x, 0.0);
        let hi = huber(ri * wi.sqrt(), cfg.huber) * wi * cfg.intensity_weight;
        let hd = huber(rd * wd.sqrt(), cfg.huber) * wd;
        // Symmetric rank-1 updates touch the lower triangle only; mirrored once at the end.
        n.h.syger(hi, &ji, &ji, 1.0);
        n.h.syger(hd, &jd, &jd, 1.0);
        n.g += ji * (ri * hi) + jd * (rd * hd);
        n.count += 1;
        n.sq_i += ri * ri;
        n.sq_d += rd * rd;
    }
    n.h.fill_upper_triangle_with_lower_triangle();
    n
}

/// The finest level's normal equations at the final pose, and its source pixel count.
type Finest = (Normal, usize);

/// Gauss-Newton over pyramid levels `lo..hi` (coarse to fine) from `init`; returns the pose,
/// the overlap of the last linearisation at level `lo`, and the normal equations at the final
/// pose when `lo` is the finest level.
fn run_levels(
    source: &Pyramid,
    target: &Pyramid,
    init: &Pose,
    cfg: &DenseConfig,
    lo: usize,
    hi: usize,
) -> Result<(Pose, f64, Option<Finest>)> {
    let (finest, top) = (finest_level(source, target, cfg), levels(source, target));
    let mut pose = *init;
    let mut last = None;
    let mut overlap = 0.0;
    for lvl in (lo..hi).rev() {
        // Intermediate levels only carry the estimate from the coarsest (widest basin) to the
        // finest (accuracy): a sparser sampling there costs no accuracy.
        let stride = match lvl {
            l if l == finest => cfg.finest_stride,
            l if l + 1 == top => 1,
            _ => cfg.intermediate_stride,
        };
        let (Some(s), Some(tgt)) = (source.levels.get(lvl), target.levels.get(lvl)) else {
            return Err(SlamError::InvalidInput(format!("no pyramid level {lvl}")));
        };
        // Checked before reading pixels: a freed level has no images to index.
        if !s.is_usable() || !tgt.is_usable() {
            return Err(SlamError::InvalidInput(format!(
                "pyramid level {lvl} was not built"
            )));
        }
        let src = source_points(s, stride);
        for it in 0..cfg.iterations.max(1) {
            let n = linearise(&src, tgt, &pose, cfg);
            // Coarse levels have 4^l fewer pixels: scale the minimum with them.
            let need = (cfg.min_correspondences >> (2 * (lvl - finest)).min(8))
                .max(cfg.min_level_fraction_points(src.len()));
            if n.count < need {
                return Err(SlamError::NotEnough(format!(
                    "{} dense correspondences at level {lvl}, need {}",
                    n.count, need
                )));
            }
            overlap = n.count as f64 / src.len().max(1) as f64;
            let Some(delta) = n.h.cholesky().map(|c| -c.solve(&n.g)) else {
                return Err(SlamError::Degenerate(
                    "dense normal equations singular".into(),
                ));
            };
            // Trust region: a Gauss-Newton step on a few coarse pixels can leap into a
            // symmetric false minimum; long moves take several bounded steps instead.
            let (dt, dr) = (
                delta.fixed_rows::<3>(0).norm() / cfg.max_step_translation,
                delta.fixed_rows::<3>(3).norm() / cfg.max_step_rotation,
            );
            let scale = 1.0 / dt.max(dr).max(1.0);
            let delta = delta * scale;
            pose = renormalise(&(exp_left(&delta) * pose));
            // Coarse levels only seed the finer ones: a looser stop there saves iterations
            // the finest level would redo anyway.
            let tol = cfg.convergence * cfg.coarse_convergence_factor.powi((lvl - finest) as i32);
            let done = delta.norm() < tol || it + 1 == cfg.iterations.max(1);
            if done && lvl == finest {
                // The step just taken is below the tolerance (or the last allowed): the
                // linearisation before it describes the final pose as well as a fresh one
                // would, for the price of none.
                last = Some((n, src.len()));
            }
            if done {
                break;
            }
        }
    }
    Ok((pose, overlap, last))
}

fn finest_level(source: &Pyramid, target: &Pyramid, cfg: &DenseConfig) -> usize {
    let top = source.levels.len().min(target.levels.len());
    cfg.finest_level.min(top.saturating_sub(1))
}

fn levels(source: &Pyramid, target: &Pyramid) -> usize {
    source.levels.len().min(target.levels.len())
}

/// Aligns `source` onto `target` from `init` (`T_target_source`), coarse to fine.
pub fn align(
    source: &Pyramid,
    target: &Pyramid,
    init: &Pose,
    cfg: &DenseConfig,
) -> Result<DenseResult> {
    let (finest, top) = (finest_level(source, target, cfg), levels(source, target));
    let (pose, _, last) = run_levels(source, target, init, cfg, finest, top)?;
    finish(pose, last, cfg)
}

/// The overlap a frame would have with itself: the fraction of its finest-level source pixels
/// that can be sampled at their own position. Holes, range limits and depth edges make a scene
/// lose these pixels from every alignment onto it, whatever the motion (bench finds' yard
/// 0.79-0.90, a clean wall > 0.9), so an overlap is read against this ceiling.
pub fn self_overlap(pyr: &Pyramid, cfg: &DenseConfig) -> f64 {
    let lvl = cfg.finest_level.min(pyr.levels.len().saturating_sub(1));
    let Some(l) = pyr.levels.get(lvl).filter(|l| l.is_usable()) else {
        return 1.0;
    };
    let jump = DepthJump::new(cfg, l.k[0]);
    let stride = cfg.finest_stride.max(1);
    let (mut all, mut ok) = (0usize, 0usize);
    for y in (0..l.height).step_by(stride) {
        for x in (0..l.width).step_by(stride) {
            let i = y * l.width + x;
            if l.depth[i] <= 0.0 || l.dgrad[i][0].is_nan() {
                continue;
            }
            all += 1;
            ok += usize::from(l.sample(x as f64, y as f64, jump).is_some());
        }
    }
    if all == 0 {
        1.0
    } else {
        ok as f64 / all as f64
    }
}

/// A seed aligned at the coarsest level only: cheap to compute for several seeds, so that
/// only the most promising one pays for the finer levels.
#[derive(Debug, Clone)]
pub struct CoarseSeed {
    /// `T_target_source` after the coarsest level.
    pub pose: Pose,
    /// Fraction of coarsest-level source pixels that corresponded.
    pub overlap: f64,
}

/// Aligns at the coarsest level only (see [`refine`]).
pub fn align_coarse(
    source: &Pyramid,
    target: &Pyramid,
    init: &Pose,
    cfg: &DenseConfig,
) -> Result<CoarseSeed> {
    let top = levels(source, target);
    let lo = top.saturating_sub(1).max(finest_level(source, target, cfg));
    let (pose, overlap, _) = run_levels(source, target, init, cfg, lo, top)?;
    Ok(CoarseSeed { pose, overlap })
}

/// Continues a [`CoarseSeed`] through the finer levels: `align_coarse` then `refine` is `align`.
pub fn refine(
    source: &Pyramid,
    target: &Pyramid,
    seed: &CoarseSeed,
    cfg: &DenseConfig,
) -> Result<DenseResult> {
    let (finest, top) = (finest_level(source, target, cfg), levels(source, target));
    let hi = top.saturating_sub(1).max(finest);
    if hi == finest {
        // A one-level pyramid: the coarse level was the finest.
        let (pose, _, last) = run_levels(source, target, &seed.pose, cfg, finest, finest + 1)?;
        return finish(pose, last, cfg);
    }
    let (pose, _, last) = run_levels(source, target, &seed.pose, cfg, finest, hi)?;
    finish(pose, last, cfg)
}

fn finish(pose: Pose, last: Option<Finest>, cfg: &DenseConfig) -> Result<DenseResult> {
    let Some((n, total)) = last else {
        return Err(SlamError::NotEnough("no pyramid level".into()));
    };
    if n.count < cfg.min_correspondences {
        return Err(SlamError::NotEnough(format!(
            "{} final dense correspondences",
            n.count
        )));
    }
    let c = n.count as f64;
    Ok(DenseResult {
        pose,
        inlier_ratio: c / total.max(1) as f64,
        correspondences: n.count,
        intensity_rmse: (n.sq_i / c).sqrt(),
        depth_rmse: (n.sq_d / c).sqrt(),
        information: n.h * (cfg.effective_points / c),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use gs_core::{ColorImage, DepthImage, Intrinsics};
    use nalgebra::Vector3;

    /// Depth units per metre of the synthetic images.
    const SCALE: f32 = 5000.0;

    fn camera() -> Intrinsics {
        Intrinsics {
            fx: 160.0,
            fy: 160.0,
            cx: 79.5,
            cy: 59.5,
            width: 160,
            height: 120,
            distortion: None,
        }
    }

    /// A textured wall at z = 2 m and a floor at y = 0.8 m, seen from `T_world_cam`.
    fn render(t: &Pose) -> (ColorImage, DepthImage) {
        let k = camera();
        let (mut rgb, mut dep) = (Vec::new(), Vec::new());
        for v in 0..k.height {
            for u in 0..k.width {
                let d = Vector3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
                let (o, w) = (t.translation.vector, t.rotation * d);
                let hits = [(2.0 - o.z) / w.z, (0.8 - o.y) / w.y];
                let lam = hits
                    .into_iter()
                    .filter(|l| *l > 0.0)
                    .fold(f64::INFINITY, f64::min);
                let p = o + w * lam;
                let g = 0.5
                    + 0.2 * (7.0 * p.x).sin() * (5.0 * (p.y + p.z)).cos()
                    + 0.1 * (13.0 * p.x + 3.0 * p.z).sin();
                let c = (g.clamp(0.0, 1.0) * 255.0) as u8;
                rgb.extend_from_slice(&[c, c, c]);
                dep.push((lam * SCALE as f64) as u16);
            }
        }
        (
            ColorImage::new(k.width, k.height, rgb).expect("rgb"),
            DepthImage::new(k.width, k.height, dep, SCALE).expect("depth"),
        )
    }

    #[test]
    fn dense_alignment_recovers_a_known_motion() {
        let cfg = DenseConfig {
            levels: 3,
            finest_level: 0,
            finest_stride: 1,
            ..DenseConfig::default()
        };
        let truth = Pose::new(
            Vector3::new(0.06, -0.03, 0.08),
            Vector3::new(0.02, -0.04, 0.03),
        );
        let (c0, d0) = render(&Pose::identity());
        let (c1, d1) = render(&truth);
        let target = Pyramid::new(&c0, &d0, &camera(), &cfg).expect("pyramid");
        let source = Pyramid::new(&c1, &d1, &camera(), &cfg).expect("pyramid");
        let r = align(&source, &target, &Pose::identity(), &cfg).expect("align");
        let err = r.pose.inverse() * truth;
        assert!(
            err.translation.vector.norm() < 5e-3,
            "t err {}",
            err.translation.vector.norm()
        );
        assert!(
            err.rotation.angle() < 2e-3,
            "r err {}",
            err.rotation.angle()
        );
        assert!(r.inlier_ratio > 0.8, "overlap {}", r.inlier_ratio);
        assert!(r.information.symmetric_eigenvalues().min() > 0.0);
    }

    #[test]
    fn a_frame_aligned_onto_itself_reaches_its_self_overlap() {
        let cfg = DenseConfig {
            levels: 3,
            finest_level: 0,
            finest_stride: 1,
            ..DenseConfig::default()
        };
        let (c, mut d) = render(&Pose::identity());
        let full = Pyramid::new(&c, &d, &camera(), &cfg).expect("pyramid");
        // Holes in a grid (a sensor in sunlight): each loses its neighbours' samples too.
        for (i, v) in d.data.iter_mut().enumerate() {
            if i % 7 == 0 && (i / 160) % 3 == 0 {
                *v = 0;
            }
        }
        let holey = Pyramid::new(&c, &d, &camera(), &cfg).expect("pyramid");
        let (hi, lo) = (self_overlap(&full, &cfg), self_overlap(&holey, &cfg));
        assert!(hi > 0.9, "clean frame's ceiling {hi}");
        assert!(lo < 0.75, "holey frame's ceiling {lo}");
        for (p, ceiling) in [(&full, hi), (&holey, lo)] {
            let r = align(p, p, &Pose::identity(), &cfg).expect("align");
            assert!(
                (r.inlier_ratio - ceiling).abs() < 0.01,
                "overlap {} vs ceiling {ceiling}",
                r.inlier_ratio
            );
        }
    }
}
