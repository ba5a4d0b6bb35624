//! A drone's position between its GNSS fixes: fixes come at 1-10 Hz while frames come at 30,
//! and a drone flying 8 m/s moves 1.6 m between fixes at 5 Hz. A constant-velocity Kalman
//! filter per ENU axis gives the position at any frame's time, predicted from the last fix.

use nalgebra::{Matrix2, Vector2, Vector3};

/// Parameters of the track filter.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackConfig {
    /// The receiver's standard deviation per axis, metres.
    pub gps_sigma_m: f64,
    /// Standard deviation of the drone's acceleration, m/s^2 (how fast it may turn or brake).
    pub accel_sigma: f64,
    /// No position is given more than this long after the last fix, seconds.
    pub max_predict_s: f64,
}

impl Default for TrackConfig {
    fn default() -> Self {
        Self {
            gps_sigma_m: 1.5,
            accel_sigma: 2.0,
            max_predict_s: 2.0,
        }
    }
}

/// One axis: position and velocity with their covariance.
#[derive(Debug, Clone, Copy)]
struct Axis {
    x: Vector2<f64>,
    p: Matrix2<f64>,
}

impl Axis {
    fn new(pos: f64, sigma: f64) -> Self {
        Self {
            x: Vector2::new(pos, 0.0),
            // The first fix says nothing of the velocity: a drone flies up to ~20 m/s.
            p: Matrix2::new(sigma * sigma, 0.0, 0.0, 400.0),
        }
    }

    fn predicted(&self, dt: f64, q: f64) -> Self {
        let f = Matrix2::new(1.0, dt, 0.0, 1.0);
        let (dt2, dt3, dt4) = (dt * dt, dt * dt * dt / 2.0, dt * dt * dt * dt / 4.0);
        let qm = Matrix2::new(dt4, dt3, dt3, dt2) * q;
        Self {
            x: f * self.x,
            p: f * self.p * f.transpose() + qm,
        }
    }

    fn update(&mut self, z: f64, r: f64) {
        let s = self.p[(0, 0)] + r;
        let k = Vector2::new(self.p[(0, 0)], self.p[(1, 0)]) / s;
        self.x += k * (z - self.x[0]);
        let h = Matrix2::new(1.0, 0.0, 0.0, 0.0);
        self.p = (Matrix2::identity() - k * h.row(0)) * self.p;
    }
}

/// The filtered GNSS track of one drone (ENU metres, seconds).
#[derive(Debug, Clone)]
pub struct GpsTrack {
    cfg: TrackConfig,
    state: Option<(f64, [Axis; 3])>,
}

impl GpsTrack {
    /// An empty track.
    pub fn new(cfg: TrackConfig) -> Self {
        Self { cfg, state: None }
    }

    /// Takes the fix `enu` taken at `t_s`; a fix older than the last one is ignored, and one
    /// after a gap longer than `max_predict_s` restarts the filter.
    pub fn push(&mut self, t_s: f64, enu: Vector3<f64>) {
        let sigma = self.cfg.gps_sigma_m;
        let q = self.cfg.accel_sigma.powi(2);
        match &mut self.state {
            Some((t0, axes)) if t_s >= *t0 && t_s - *t0 <= self.cfg.max_predict_s => {
                let dt = t_s - *t0;
                for (k, a) in axes.iter_mut().enumerate() {
                    *a = a.predicted(dt, q);
                    a.update(enu[k], sigma * sigma);
                }
                *t0 = t_s;
            }
            Some((t0, _)) if t_s < *t0 => {}
            _ => {
                let axes = [0, 1, 2].map(|k| Axis::new(enu[k], sigma));
                self.state = Some((t_s, axes));
            }
        }
    }

    /// The position at `t_s`, at most `max_predict_s` from the last fix either way (a
    /// drone's clock may jump).
    pub fn at(&self, t_s: f64) -> Option<Vector3<f64>> {
        let (t0, axes) = self.state.as_ref()?;
        let dt = t_s - t0;
        if !dt.is_finite() || dt.abs() > self.cfg.max_predict_s {
            return None;
        }
        Some(Vector3::from_fn(|k, _| axes[k].x[0] + axes[k].x[1] * dt))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic stand-in for GNSS noise: a fixed pseudo-random sequence in [-1, 1].
    fn wobble(i: usize) -> f64 {
        ((i as f64 * 12.9898).sin() * 43_758.545_3).fract() * 2.0 - 1.0
    }

    #[test]
    fn between_fixes_the_position_follows_the_drone_not_the_last_fix() {
        let mut t = GpsTrack::new(TrackConfig::default());
        // 8 m/s east, fixes at 5 Hz with up to 1.5 m of error.
        let truth = |s: f64| Vector3::new(8.0 * s, 0.0, 30.0);
        let (mut err_filter, mut err_last, mut n) = (0.0, 0.0, 0);
        for i in 0..150 {
            let s = i as f64 * 0.2;
            let noise = Vector3::new(wobble(3 * i), wobble(3 * i + 1), wobble(3 * i + 2)) * 1.5;
            let fix = truth(s) + noise;
            t.push(s, fix);
            if i > 20 {
                // Mid-way to the next fix.
                let mid = s + 0.1;
                let got = t.at(mid).expect("covered");
                err_filter += (got - truth(mid)).xy().norm_squared();
                err_last += (fix - truth(mid)).xy().norm_squared();
                n += 1;
            }
        }
        let (rf, rl) = ((err_filter / n as f64).sqrt(), (err_last / n as f64).sqrt());
        assert!(rf < 0.8 * rl, "filter {rf} m vs last fix {rl} m");
        assert!(t.at(29.8 + 3.0).is_none(), "too long after the last fix");
        assert!(t.at(29.8 - 3.0).is_none(), "nor long before it");
        // A fix from the past is ignored; one after a long gap restarts at it.
        let before = t.at(29.9);
        t.push(1.0, Vector3::zeros());
        assert_eq!(t.at(29.9), before);
        t.push(100.0, Vector3::new(5.0, 5.0, 5.0));
        assert_eq!(t.at(100.0), Some(Vector3::new(5.0, 5.0, 5.0)));
        assert!(GpsTrack::new(TrackConfig::default()).at(0.0).is_none());
    }
}
