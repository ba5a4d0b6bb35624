//! A session's local map (SLAM's, or the drone's odometry world) aligned to its GPS track in
//! ENU: a rigid transform (Kabsch / Umeyama without scale: RGB-D SLAM is metric) fitted to the
//! pairs (local camera position, GPS fix in ENU) of the frames that carry both, re-fitted as
//! fixes spread. Until the track spans enough metres in two directions, the rotation is
//! unknown: positions are anchored at the newest fix and carry an uncertainty as large as
//! their distance from the drone.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// A track's extent along an axis from its standard deviation there (exact for positions
/// spread evenly along a segment: sd = length / sqrt(12)).
const EXTENT_PER_SD: f64 = 3.464_101_615_137_754_5;

/// Parameters of the alignment.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignConfig {
    /// The track must span this many metres (largest extent) before a rotation is fitted.
    pub min_span_m: f64,
    /// ... and this many across it (second extent): a straight line leaves the roll about it
    /// unknown.
    pub min_width_m: f64,
    /// Pairs needed before a rotation is fitted.
    pub min_pairs: usize,
    /// Pairs kept (older ones are thinned to every other one beyond this).
    pub max_pairs: usize,
    /// Re-fit after this many new pairs.
    pub refit_every: usize,
    /// The GNSS receiver's horizontal standard deviation, metres (a floor for every stated
    /// uncertainty).
    pub gps_sigma_m: f64,
}

impl Default for AlignConfig {
    fn default() -> Self {
        Self {
            min_span_m: 10.0,
            min_width_m: 2.0,
            min_pairs: 8,
            max_pairs: 512,
            refit_every: 5,
            gps_sigma_m: 1.5,
        }
    }
}

/// Track extent needed per metre of GNSS standard deviation (10 m at the default 1.5 m): the
/// rotation's error is about sigma / extent.
const SPAN_PER_SIGMA: f64 = 10.0 / 1.5;
/// Width across the track needed per metre of GNSS standard deviation (2 m at 1.5 m).
const WIDTH_PER_SIGMA: f64 = 2.0 / 1.5;
/// Least extent whatever the receiver (odometry and SLAM drift are not GNSS noise).
const MIN_SPAN_FLOOR_M: f64 = 1.0;
/// Least width whatever the receiver.
const MIN_WIDTH_FLOOR_M: f64 = 0.3;

impl AlignConfig {
    /// The defaults for a receiver of horizontal standard deviation `sigma_m` (RTK ~0.03 m,
    /// consumer ~1.5 m): the track needs to span proportionally less with a better one.
    pub fn for_gps_sigma(sigma_m: f64) -> Self {
        let d = Self::default();
        if !(sigma_m.is_finite() && sigma_m > 0.0) {
            return d;
        }
        Self {
            min_span_m: (SPAN_PER_SIGMA * sigma_m).max(MIN_SPAN_FLOOR_M),
            min_width_m: (WIDTH_PER_SIGMA * sigma_m).max(MIN_WIDTH_FLOOR_M),
            gps_sigma_m: sigma_m,
            ..d
        }
    }
}

/// How well the transform is known.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AlignKind {
    /// Only a translation (the newest fix): the rotation is unknown.
    Anchored,
    /// A rigid transform fitted to the track.
    Fitted,
}

/// T_enu_local and what is known about it.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    /// How it was made.
    pub kind: AlignKind,
    /// Rotation local -> ENU (identity while anchored).
    pub rotation: Rotation3<f64>,
    /// Translation local -> ENU.
    pub translation: Vector3<f64>,
    /// RMS of the fit's residuals, metres (GPS noise plus map drift).
    pub rms_m: f64,
    /// Pairs it was fitted to.
    pub pairs: usize,
    /// Largest extent of the track, metres.
    pub span_m: f64,
    /// Where the uncertainty is smallest: the track's centroid (fitted) or the anchor's local
    /// position (anchored).
    centre: Vector3<f64>,
    gps_sigma_m: f64,
}

impl Alignment {
    /// The ENU position of a local point.
    pub fn apply(&self, local: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * local + self.translation
    }

    /// Where a person at local `point`, seen by a camera at local `camera`, is in ENU, with its
    /// horizontal standard deviation: fitted, the transformed point; anchored (the rotation is
    /// unknown), the camera's position, uncertain by how far the camera moved since the anchor
    /// fix plus how far away the person is.
    pub fn locate(&self, point: &Vector3<f64>, camera: &Vector3<f64>) -> (Vector3<f64>, f64) {
        match self.kind {
            AlignKind::Fitted => (self.apply(point), self.sigma_m(point)),
            AlignKind::Anchored => (
                self.apply(camera),
                self.sigma_m(camera) + (point - camera).norm(),
            ),
        }
    }

    /// The stated horizontal standard deviation (metres) of `apply(local)` from the alignment
    /// alone: anchored, the distance from the drone (the direction is unknown); fitted, the
    /// translation error plus the rotation error times the lever arm from the track's centre.
    pub fn sigma_m(&self, local: &Vector3<f64>) -> f64 {
        let lever = (local - self.centre).norm();
        match self.kind {
            AlignKind::Anchored => self.gps_sigma_m + lever,
            AlignKind::Fitted => {
                let per_pair = self.rms_m.max(self.gps_sigma_m) / (self.pairs.max(1) as f64).sqrt();
                per_pair + per_pair * lever / (0.5 * self.span_m).max(f64::EPSILON)
            }
        }
    }
}

/// Collects (local, ENU) pairs of one session and keeps the newest alignment.
#[derive(Debug, Clone)]
pub struct GpsAligner {
    cfg: AlignConfig,
    local: Vec<Vector3<f64>>,
    enu: Vec<Vector3<f64>>,
    since_fit: usize,
    current: Option<Alignment>,
}

impl GpsAligner {
    /// An empty aligner.
    pub fn new(cfg: AlignConfig) -> Self {
        Self {
            cfg,
            local: Vec::new(),
            enu: Vec::new(),
            since_fit: 0,
            current: None,
        }
    }

    /// Adds a frame's local camera position and its GPS fix in ENU; non-finite pairs are
    /// ignored.
    pub fn push(&mut self, local: Vector3<f64>, enu: Vector3<f64>) {
        if !local.iter().chain(enu.iter()).all(|v| v.is_finite()) {
            return;
        }
        if self.local.len() >= self.cfg.max_pairs {
            // Thinning keeps the track's extent, which is what constrains the rotation.
            self.local = self.local.iter().step_by(2).copied().collect();
            self.enu = self.enu.iter().step_by(2).copied().collect();
        }
        self.local.push(local);
        self.enu.push(enu);
        self.since_fit += 1;
        let fitted = matches!(&self.current, Some(a) if a.kind == AlignKind::Fitted);
        if !fitted || self.since_fit >= self.cfg.refit_every {
            self.current = Some(self.fit());
            self.since_fit = 0;
        }
    }

    /// The newest alignment, `None` before the first pair.
    pub fn current(&self) -> Option<&Alignment> {
        self.current.as_ref()
    }

    fn fit(&self) -> Alignment {
        let n = self.local.len();
        let mean = |v: &[Vector3<f64>]| v.iter().sum::<Vector3<f64>>() / n.max(1) as f64;
        let (lc, ec) = (mean(&self.local), mean(&self.enu));
        let mut cov = Matrix3::zeros();
        let mut h = Matrix3::zeros();
        for (l, e) in self.local.iter().zip(&self.enu) {
            cov += (l - lc) * (l - lc).transpose();
            h += (l - lc) * (e - ec).transpose();
        }
        let mut extents: Vec<f64> = cov
            .symmetric_eigenvalues()
            .iter()
            .map(|v| EXTENT_PER_SD * (v.max(0.0) / n.max(1) as f64).sqrt())
            .collect();
        extents.sort_by(|a, b| b.total_cmp(a));
        let (span, width) = (extents[0], extents[1]);
        let enough =
            n >= self.cfg.min_pairs && span >= self.cfg.min_span_m && width >= self.cfg.min_width_m;
        let last = n - 1;
        let anchored = Alignment {
            kind: AlignKind::Anchored,
            rotation: Rotation3::identity(),
            translation: self.enu[last] - self.local[last],
            rms_m: 0.0,
            pairs: n,
            span_m: span,
            centre: self.local[last],
            gps_sigma_m: self.cfg.gps_sigma_m,
        };
        if !enough {
            return anchored;
        }
        let svd = h.svd(true, true);
        let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
            return anchored;
        };
        let v = v_t.transpose();
        let d = (v * u.transpose()).determinant().signum();
        let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
        let rotation = Rotation3::from_matrix_unchecked(r);
        let translation = ec - rotation * lc;
        let sq: f64 = self
            .local
            .iter()
            .zip(&self.enu)
            .map(|(l, e)| (rotation * l + translation - e).norm_squared())
            .sum();
        Alignment {
            kind: AlignKind::Fitted,
            rotation,
            translation,
            rms_m: (sq / n as f64).sqrt(),
            pairs: n,
            span_m: span,
            centre: lc,
            gps_sigma_m: self.cfg.gps_sigma_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    /// A deterministic pseudo-random value in [-1, 1] (no rand dependency for one test).
    fn jitter(i: usize, k: usize) -> f64 {
        let x = ((i * 7919 + k * 104_729) % 10_007) as f64 / 10_007.0;
        2.0 * x - 1.0
    }

    #[test]
    fn a_loop_flight_with_noisy_gps_recovers_the_map_to_enu_transform() {
        // SLAM map: camera convention (y down), rotated and shifted against ENU.
        let truth_r = UnitQuaternion::from_euler_angles(1.2, -0.3, 2.1).to_rotation_matrix();
        let truth_t = Vector3::new(35.0, -12.0, 20.0);
        let mut a = GpsAligner::new(AlignConfig::default());
        for i in 0..300 {
            let t = i as f64 * 0.05;
            let local = Vector3::new(15.0 * t.cos(), 2.0 * (0.5 * t).sin(), 10.0 * t.sin());
            let noise = Vector3::new(jitter(i, 1), jitter(i, 2), jitter(i, 3)) * 1.5 * 3f64.sqrt();
            a.push(local, truth_r * local + truth_t + noise);
        }
        let al = a.current().expect("fitted");
        assert_eq!(al.kind, AlignKind::Fitted);
        let probe = Vector3::new(5.0, 1.0, 3.0);
        let err = (al.apply(&probe) - (truth_r * probe + truth_t)).norm();
        assert!(err < 0.5, "error {err} m");
        assert!(al.sigma_m(&probe) < 0.5 && al.sigma_m(&probe) > 0.01);
        assert!(al.rms_m > 1.0 && al.rms_m < 3.0, "rms {}", al.rms_m);
    }

    #[test]
    fn a_short_or_straight_track_is_only_anchored_with_a_large_uncertainty() {
        let mut a = GpsAligner::new(AlignConfig::default());
        for i in 0..50 {
            let local = Vector3::new(i as f64 * 0.5, 0.0, 0.0);
            a.push(local, local + Vector3::new(100.0, 0.0, 0.0));
        }
        let al = a.current().expect("anchored");
        assert_eq!(al.kind, AlignKind::Anchored);
        let last = Vector3::new(24.5, 0.0, 0.0);
        assert!((al.apply(&last) - Vector3::new(124.5, 0.0, 0.0)).norm() < 1e-9);
        // A person 8 m from the drone: the direction is unknown.
        assert!(al.sigma_m(&(last + Vector3::new(0.0, 8.0, 0.0))) >= 8.0);
        a.push(Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros());
        assert_eq!(a.current().map(|c| c.pairs), Some(50));
    }
}
