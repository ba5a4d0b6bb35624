//! The ground plane, found automatically by RANSAC (no clicked points) and tracked from
//! frame to frame so a slowly moving camera keeps it.

use super::config::GroundConfig;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

/// The camera's up direction in its own frame (y points down in image coordinates).
const CAMERA_UP: Vector3<f64> = Vector3::new(0.0, -1.0, 0.0);

/// A plane n·p + d = 0 with unit normal `n` pointing to the camera's side (so d > 0 and the
/// signed distance of a point is its height above the floor).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    /// Unit normal, pointing up (towards the camera).
    pub n: Vector3<f64>,
    /// Offset: the camera's height above the plane.
    pub d: f64,
}

impl Plane {
    /// From coefficients [a, b, c, d]; normalised and oriented towards the camera.
    pub fn from_coeffs(c: [f64; 4]) -> Option<Self> {
        let n = Vector3::new(c[0], c[1], c[2]);
        let norm = n.norm();
        if !(norm.is_finite() && norm > 0.0 && c[3].is_finite()) {
            return None;
        }
        let (n, d) = (n / norm, c[3] / norm);
        Some(if d < 0.0 {
            Self { n: -n, d: -d }
        } else {
            Self { n, d }
        })
    }

    /// The coefficients [a, b, c, d].
    pub fn coeffs(&self) -> [f64; 4] {
        [self.n.x, self.n.y, self.n.z, self.d]
    }

    /// Signed height of `p` above the plane.
    pub fn height(&self, p: &Vector3<f64>) -> f64 {
        self.n.dot(p) + self.d
    }

    /// Signed height of an f32 point.
    pub fn height_f32(&self, p: &Vector3<f32>) -> f64 {
        self.height(&p.cast::<f64>())
    }

    /// `p` moved onto the plane along the normal.
    pub fn project(&self, p: &Vector3<f64>) -> Vector3<f64> {
        p - self.n * self.height(p)
    }

    /// Two unit vectors spanning the plane, orthogonal to each other and to `n`.
    pub fn basis(&self) -> (Vector3<f64>, Vector3<f64>) {
        // The camera's x axis is never parallel to a floor normal within the tilt limit.
        let e1 = (Vector3::x() - self.n * self.n.x).normalize();
        (e1, self.n.cross(&e1))
    }

    /// Angle between the two normals, radians.
    pub fn angle_to(&self, o: &Plane) -> f64 {
        self.n.dot(&o.n).clamp(-1.0, 1.0).acos()
    }

    fn through(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> Option<Self> {
        let n = (b - a).cross(&(c - a));
        Self::from_coeffs([n.x, n.y, n.z, -n.dot(a)])
    }
}

/// Least-squares plane through points (smallest eigenvector of their covariance).
pub fn fit_plane(points: &[Vector3<f64>]) -> Option<Plane> {
    if points.len() < 3 {
        return None;
    }
    let mean = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let mut cov = Matrix3::zeros();
    for p in points {
        let q = p - mean;
        cov += q * q.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let i = eig.eigenvalues.imin();
    let n = eig.eigenvectors.column(i).into_owned();
    Plane::from_coeffs([n.x, n.y, n.z, -n.dot(&mean)])
}

/// Deterministic xorshift sampler: RANSAC needs reproducible, cheap indices, nothing more.
#[derive(Debug, Clone)]
struct Sampler(u64);

impl Sampler {
    fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 % n as u64) as usize
    }
}

/// Estimates the floor every frame, starting from the last one.
#[derive(Debug, Clone)]
pub struct GroundTracker {
    cfg: GroundConfig,
    last: Option<Plane>,
    sampler: Sampler,
}

impl GroundTracker {
    /// A tracker with no floor yet.
    pub fn new(cfg: GroundConfig) -> Self {
        let seed = cfg.seed.max(1);
        Self {
            cfg,
            last: None,
            sampler: Sampler(seed),
        }
    }

    /// The last floor found.
    pub fn last(&self) -> Option<Plane> {
        self.last
    }

    /// Sets (or forgets) the floor, e.g. one given by the operator.
    pub fn set(&mut self, plane: Option<Plane>) {
        self.last = plane;
    }

    /// Finds the floor in `points`: near the previous one when there is one, else anywhere
    /// within the tilt limit. Keeps the previous floor when nothing convincing is found.
    pub fn update(&mut self, points: &[Vector3<f64>]) -> Option<Plane> {
        let found = match self.last {
            Some(prev) => self
                .search(points, Some(prev))
                .or_else(|| self.search(points, None)),
            None => self.search(points, None),
        };
        if found.is_some() {
            self.last = found;
        }
        self.last
    }

    fn acceptable(&self, cand: &Plane, prior: Option<Plane>) -> bool {
        match prior {
            Some(p) => {
                cand.angle_to(&p) <= self.cfg.track_max_angle_deg.to_radians()
                    && (cand.d - p.d).abs() <= self.cfg.track_max_offset
            }
            None => cand.n.dot(&CAMERA_UP) >= self.cfg.max_tilt_deg.to_radians().cos(),
        }
    }

    fn search(&mut self, points: &[Vector3<f64>], prior: Option<Plane>) -> Option<Plane> {
        let n = points.len();
        if n < self.cfg.min_inliers.max(3) {
            return None;
        }
        let step = (n / self.cfg.score_sample.max(1)).max(1);
        let sample: Vec<&Vector3<f64>> = points.iter().step_by(step).collect();
        let thr = self.cfg.inlier_distance;
        let count = |pl: &Plane| sample.iter().filter(|p| pl.height(p).abs() < thr).count();
        let mut best: Option<(usize, Plane)> = prior
            .filter(|p| self.acceptable(p, prior))
            .map(|p| (count(&p), p));
        for _ in 0..self.cfg.iterations {
            let (a, b, c) = (
                self.sampler.below(n),
                self.sampler.below(n),
                self.sampler.below(n),
            );
            let Some(cand) = Plane::through(&points[a], &points[b], &points[c]) else {
                continue;
            };
            if !self.acceptable(&cand, prior) {
                continue;
            }
            let score = count(&cand);
            // Ties go to the lower plane: a floor lies below tables and seats.
            let better = match &best {
                None => true,
                Some((s, p)) => score > *s || (score == *s && cand.d > p.d),
            };
            if better {
                best = Some((score, cand));
            }
        }
        let (_, coarse) = best?;
        let inliers: Vec<Vector3<f64>> = points
            .iter()
            .filter(|p| coarse.height(p).abs() < thr)
            .copied()
            .collect();
        if inliers.len() < self.cfg.min_inliers {
            return None;
        }
        let refined = fit_plane(&inliers).filter(|r| self.acceptable(r, prior));
        Some(refined.unwrap_or(coarse))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A floor 1.2 m below a camera pitched down by `pitch` radians, with clutter above it.
    fn scene(pitch: f64, outliers: usize) -> (Vec<Vector3<f64>>, Plane) {
        let (s, c) = pitch.sin_cos();
        // World: y up; camera at height 1.2 looking along +z, pitched down.
        let to_cam = |w: Vector3<f64>| {
            let p = w - Vector3::new(0.0, 1.2, 0.0);
            // Camera y down: rotate about x by pitch.
            let y = -p.y;
            Vector3::new(p.x, c * y - s * p.z, s * y + c * p.z)
        };
        let mut pts = Vec::new();
        let mut g = Sampler(99);
        for i in 0..40 {
            for j in 0..40 {
                let w = Vector3::new(-2.0 + i as f64 * 0.1, 0.0, 1.0 + j as f64 * 0.12);
                let noise = (g.below(1000) as f64 / 1000.0 - 0.5) * 0.02;
                pts.push(to_cam(w + Vector3::new(0.0, noise, 0.0)));
            }
        }
        for _ in 0..outliers {
            let w = Vector3::new(
                g.below(400) as f64 / 100.0 - 2.0,
                0.2 + g.below(200) as f64 / 100.0,
                1.0 + g.below(500) as f64 / 100.0,
            );
            pts.push(to_cam(w));
        }
        let n = to_cam(Vector3::new(0.0, 2.2, 0.0)) - to_cam(Vector3::new(0.0, 1.2, 0.0));
        let plane = Plane { n, d: 1.2 };
        (pts, plane)
    }

    #[test]
    fn finds_tilted_floor_among_outliers() {
        let (pts, truth) = scene(0.3, 1200);
        let mut t = GroundTracker::new(GroundConfig::default());
        let p = t.update(&pts).expect("floor");
        assert!(
            p.angle_to(&truth).to_degrees() < 1.0,
            "angle {}",
            p.angle_to(&truth).to_degrees()
        );
        assert!((p.d - 1.2).abs() < 0.02, "d {}", p.d);
    }

    #[test]
    fn tracks_a_slowly_pitching_camera() {
        let mut t = GroundTracker::new(GroundConfig::default());
        for k in 0..10 {
            let pitch = 0.1 + k as f64 * 0.03;
            let (pts, truth) = scene(pitch, 600);
            let p = t.update(&pts).expect("floor");
            assert!(p.angle_to(&truth).to_degrees() < 1.0, "frame {k}");
        }
    }

    #[test]
    fn wall_alone_is_not_a_floor() {
        // A wall facing the camera at z = 3 m: its normal is the optical axis.
        let pts: Vec<Vector3<f64>> = (0..2000)
            .map(|i| {
                Vector3::new(
                    (i % 50) as f64 * 0.05 - 1.2,
                    (i / 50) as f64 * 0.05 - 1.0,
                    3.0,
                )
            })
            .collect();
        let mut t = GroundTracker::new(GroundConfig::default());
        assert!(t.update(&pts).is_none());
    }

    #[test]
    fn coefficients_round_trip_and_orient_to_camera() {
        let p = Plane::from_coeffs([0.0, 2.0, 0.0, -2.0]).expect("plane");
        // Flipped so the camera (origin) is at positive height.
        assert_eq!(p.coeffs(), [0.0, -1.0, 0.0, 1.0]);
        assert!((p.height(&Vector3::new(0.0, 1.0, 3.0))).abs() < 1e-12);
        assert!(Plane::from_coeffs([0.0, 0.0, 0.0, 1.0]).is_none());
    }
}
