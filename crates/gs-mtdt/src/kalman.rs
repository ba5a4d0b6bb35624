//! Constant-velocity Kalman filter over `D` position axes (2 for image centroids, 3 for
//! people on the ground in 3D), as MATLAB's `configureKalmanFilter('ConstantVelocity')`.
//!
//! With the thesis's diagonal noises the model is block-diagonal per axis, so each axis is an
//! exact independent 2-state filter (position, velocity); that keeps `D` a plain const generic.

use nalgebra::{Matrix2, SVector, Vector2};
use serde::{Deserialize, Serialize};

/// Noise parameters of the constant-velocity model (variances, per axis).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct KalmanParams {
    /// Initial estimate error of (position, velocity).
    pub initial_error: [f64; 2],
    /// Process noise of (position, velocity) per step.
    pub motion_noise: [f64; 2],
    /// Measurement noise of a position.
    pub measurement_noise: f64,
}

impl Default for KalmanParams {
    /// The thesis values (Ch. 4): initial error 200/50, motion noise 100/25, measurement 100.
    fn default() -> Self {
        Self {
            initial_error: [200.0, 50.0],
            motion_noise: [100.0, 25.0],
            measurement_noise: 100.0,
        }
    }
}

impl KalmanParams {
    /// Every variance times `k` (the same filter for a person `sqrt(k)` times the size).
    pub fn scaled(&self, k: f64) -> Self {
        Self {
            initial_error: self.initial_error.map(|v| v * k),
            motion_noise: self.motion_noise.map(|v| v * k),
            measurement_noise: self.measurement_noise * k,
        }
    }
}

/// A constant-velocity Kalman filter with unit time step over `D` axes.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantVelocityKalman<const D: usize> {
    params: KalmanParams,
    /// Per axis: (position, velocity).
    state: [Vector2<f64>; D],
    /// Per axis: 2x2 covariance of (position, velocity).
    cov: [Matrix2<f64>; D],
}

impl<const D: usize> ConstantVelocityKalman<D> {
    /// A filter at `position` with zero velocity and the initial error of `params`.
    pub fn new(position: SVector<f64, D>, params: KalmanParams) -> Self {
        let p0 = Matrix2::new(params.initial_error[0], 0.0, 0.0, params.initial_error[1]);
        Self {
            params,
            state: std::array::from_fn(|i| Vector2::new(position[i], 0.0)),
            cov: [p0; D],
        }
    }

    /// Advances one step (x <- F x, P <- F P F' + Q) and returns the predicted position.
    pub fn predict(&mut self) -> SVector<f64, D> {
        self.predict_steps(1.0)
    }

    /// Advances `n` steps at once (frames the tracker did not see): F moves the position by
    /// `n` velocities, and both noises, random walks, grow `n` times.
    pub fn predict_steps(&mut self, n: f64) -> SVector<f64, D> {
        let f = Matrix2::new(1.0, n, 0.0, 1.0);
        let q = Matrix2::new(
            self.params.motion_noise[0] * n,
            0.0,
            0.0,
            self.params.motion_noise[1] * n,
        );
        for i in 0..D {
            self.state[i] = f * self.state[i];
            self.cov[i] = f * self.cov[i] * f.transpose() + q;
        }
        self.position()
    }

    /// Corrects with a measured position and returns the corrected position.
    pub fn correct(&mut self, z: &SVector<f64, D>) -> SVector<f64, D> {
        let r = self.params.measurement_noise;
        for i in 0..D {
            let p = self.cov[i];
            let s = p[(0, 0)] + r;
            let k = Vector2::new(p[(0, 0)] / s, p[(1, 0)] / s);
            let innovation = z[i] - self.state[i][0];
            self.state[i] += k * innovation;
            // P <- (I - K H) P with H = [1 0].
            let ikh = Matrix2::new(1.0 - k[0], 0.0, -k[1], 1.0);
            self.cov[i] = ikh * p;
        }
        self.position()
    }

    /// MATLAB's `distance`: squared Mahalanobis distance of `z` to the predicted measurement
    /// plus the log-determinant of the innovation covariance (penalises uncertain tracks).
    pub fn distance(&self, z: &SVector<f64, D>) -> f64 {
        let r = self.params.measurement_noise;
        let mut d = 0.0;
        for i in 0..D {
            let s = self.cov[i][(0, 0)] + r;
            let e = z[i] - self.state[i][0];
            d += e * e / s + s.ln();
        }
        d
    }

    /// Moves the position estimate to `position` (the scene moved under the filter, e.g. the
    /// camera turned); velocity and covariance stay.
    pub fn move_to(&mut self, position: &SVector<f64, D>) {
        for i in 0..D {
            self.state[i][0] = position[i];
        }
    }

    /// Current position estimate.
    pub fn position(&self) -> SVector<f64, D> {
        SVector::from_fn(|i, _| self.state[i][0])
    }

    /// Current velocity estimate, per step.
    pub fn velocity(&self) -> SVector<f64, D> {
        SVector::from_fn(|i, _| self.state[i][1])
    }

    /// Position variance per axis.
    pub fn position_variance(&self) -> SVector<f64, D> {
        SVector::from_fn(|i, _| self.cov[i][(0, 0)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2 as V2;

    #[test]
    fn predict_and_correct_match_hand_computed_steps() {
        let mut kf = ConstantVelocityKalman::<2>::new(V2::new(10.0, 20.0), KalmanParams::default());
        // Predict: x = (10, 0); P = F P0 F' + Q = [[200+50+100, 50], [50, 50+25]] = [[350,50],[50,75]].
        let p = kf.predict();
        assert_eq!(p, V2::new(10.0, 20.0));
        assert!((kf.position_variance()[0] - 350.0).abs() < 1e-12);
        // Correct with z = 20 on x: S = 450, K = (350/450, 50/450).
        kf.correct(&V2::new(20.0, 20.0));
        let k0 = 350.0 / 450.0;
        let k1 = 50.0 / 450.0;
        assert!((kf.position()[0] - (10.0 + k0 * 10.0)).abs() < 1e-12);
        assert!((kf.velocity()[0] - k1 * 10.0).abs() < 1e-12);
        assert!((kf.position()[1] - 20.0).abs() < 1e-12);
        // P = (I - K H) P: p00 = (1-k0)*350, p11 = 75 - k1*50.
        assert!((kf.position_variance()[0] - (1.0 - k0) * 350.0).abs() < 1e-9);
        assert!((kf.cov[0][(1, 1)] - (75.0 - k1 * 50.0)).abs() < 1e-9);
    }

    #[test]
    fn follows_constant_velocity_target() {
        let mut kf =
            ConstantVelocityKalman::<3>::new(nalgebra::Vector3::zeros(), KalmanParams::default());
        for t in 1..60 {
            kf.predict();
            kf.correct(&nalgebra::Vector3::new(2.0 * t as f64, -(t as f64), 0.5));
        }
        let v = kf.velocity();
        assert!(
            (v[0] - 2.0).abs() < 0.05 && (v[1] + 1.0).abs() < 0.05,
            "{v}"
        );
        let pred = kf.predict();
        assert!((pred[0] - 120.0).abs() < 1.0, "{pred}");
    }

    #[test]
    fn a_skipped_step_moves_by_its_velocities_and_grows_its_noise() {
        let mut kf = ConstantVelocityKalman::<2>::new(V2::new(0.0, 0.0), KalmanParams::default());
        for t in 1..40 {
            kf.predict();
            kf.correct(&V2::new(3.0 * t as f64, 0.0));
        }
        let (x0, var0) = (kf.position()[0], kf.position_variance()[0]);
        let v = kf.velocity()[0];
        let mut three = kf.clone();
        let p = three.predict_steps(3.0);
        assert!((p[0] - (x0 + 3.0 * v)).abs() < 1e-9, "{p}");
        // One step's variance grows by the motion noise and the velocity's spread; three
        // steps' by more than two of them would.
        let mut one = kf.clone();
        one.predict();
        assert!(three.position_variance()[0] > one.position_variance()[0] + 2.0 * 100.0);
        assert!(one.position_variance()[0] > var0 + 100.0);
        // predict_steps(1) is predict.
        let mut same = kf.clone();
        same.predict_steps(1.0);
        assert_eq!(same, one);
    }

    #[test]
    fn distance_grows_with_error_and_uncertainty() {
        let kf = ConstantVelocityKalman::<2>::new(V2::new(0.0, 0.0), KalmanParams::default());
        let s: f64 = 300.0;
        let want = 2.0 * s.ln() + 100.0 / s;
        assert!((kf.distance(&V2::new(10.0, 0.0)) - want).abs() < 1e-12);
        assert!(kf.distance(&V2::new(30.0, 0.0)) > kf.distance(&V2::new(10.0, 0.0)));
    }
}
