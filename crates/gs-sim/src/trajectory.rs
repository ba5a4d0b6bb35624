//! Camera trajectories: smooth, closed-form camera poses `T_world_cam` as a function of time.

use gs_core::Pose;
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// How the camera moves over the sequence (world frame, z up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Trajectory {
    /// A fixed camera at `position` looking at `look_at`.
    Static {
        /// Camera centre, metres.
        position: [f64; 3],
        /// Point the optical axis goes through.
        look_at: [f64; 3],
    },
    /// A fixed camera whose heading swings `amplitude_deg` left and right around `look_at`.
    Pan {
        /// Camera centre, metres.
        position: [f64; 3],
        /// Centre of the swing.
        look_at: [f64; 3],
        /// Half the swing, degrees.
        amplitude_deg: f64,
        /// One full swing (left, right, back), seconds.
        period_s: f64,
    },
    /// A flight along an ellipse around `center`, looking outwards at the walls, one lap
    /// over the whole sequence: the last frame has exactly the pose of the first.
    Loop {
        /// Centre of the ellipse; its z is the mean flight height.
        center: [f64; 3],
        /// Semi-axes along world x and y, metres.
        radius: [f64; 2],
        /// Camera tilt, degrees (negative looks down and sees the floor).
        pitch_deg: f64,
        /// Height variation (two bumps per lap), metres.
        bob: f64,
        /// Heading relative to the outward direction, degrees.
        heading_offset_deg: f64,
    },
    /// A flight along a circular arc around `look_at` (always facing it), from `from_deg` to
    /// `to_deg` (world heading of the camera position seen from `look_at`) over the
    /// sequence, bobbing in height and rolling about the optical axis like a drone in wind.
    Arc {
        /// The point the camera faces; the arc's centre on the floor is below it.
        look_at: [f64; 3],
        /// Distance from the centre on the floor, metres.
        radius: f64,
        /// Start angle, degrees.
        from_deg: f64,
        /// End angle, degrees.
        to_deg: f64,
        /// Mean flight height, metres.
        height: f64,
        /// Height variation (three bumps over the sequence), metres.
        bob: f64,
        /// Roll amplitude about the optical axis, degrees.
        roll_deg: f64,
        /// One full roll oscillation, seconds.
        roll_period_s: f64,
    },
    /// A straight move from `from` to `to` with smooth start and stop, looking at `look_at`.
    Dolly {
        /// Start position.
        from: [f64; 3],
        /// End position.
        to: [f64; 3],
        /// Point the optical axis goes through.
        look_at: [f64; 3],
    },
}

/// The camera-to-world pose of a camera at `position` looking along `forward` (world z up).
pub fn look_along(position: Vector3<f64>, forward: Vector3<f64>) -> Pose {
    let up = Vector3::z();
    let f = forward.normalize();
    // Straight up/down has no defined heading; fall back to world x as "right".
    let r = match f.cross(&up).try_normalize(1e-9) {
        Some(r) => r,
        None => Vector3::x(),
    };
    let d = f.cross(&r);
    let m = Matrix3::from_columns(&[r, d, f]);
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    Pose::from_parts(Translation3::from(position), rot)
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Heading (yaw about z) and pitch of a direction, radians.
fn yaw_pitch(dir: Vector3<f64>) -> (f64, f64) {
    let yaw = dir.y.atan2(dir.x);
    let pitch = dir.z.atan2((dir.x * dir.x + dir.y * dir.y).sqrt());
    (yaw, pitch)
}

fn from_yaw_pitch(yaw: f64, pitch: f64) -> Vector3<f64> {
    Vector3::new(
        yaw.cos() * pitch.cos(),
        yaw.sin() * pitch.cos(),
        pitch.sin(),
    )
}

impl Trajectory {
    /// Pose `T_world_cam` at time `t` seconds of a sequence lasting `duration` seconds.
    pub fn pose(&self, t: f64, duration: f64) -> Pose {
        match self {
            Trajectory::Static { position, look_at } => {
                look_along(v3(*position), v3(*look_at) - v3(*position))
            }
            Trajectory::Pan {
                position,
                look_at,
                amplitude_deg,
                period_s,
            } => {
                let (yaw, pitch) = yaw_pitch(v3(*look_at) - v3(*position));
                let phase = if *period_s > 0.0 {
                    TAU * t / period_s
                } else {
                    0.0
                };
                let yaw = yaw + amplitude_deg.to_radians() * phase.sin();
                look_along(v3(*position), from_yaw_pitch(yaw, pitch))
            }
            Trajectory::Loop {
                center,
                radius,
                pitch_deg,
                bob,
                heading_offset_deg,
            } => {
                let a = if duration > 0.0 {
                    TAU * t / duration
                } else {
                    0.0
                };
                let pos = Vector3::new(
                    center[0] + radius[0] * a.cos(),
                    center[1] + radius[1] * a.sin(),
                    center[2] + bob * (2.0 * a).sin(),
                );
                let yaw = a + heading_offset_deg.to_radians();
                look_along(pos, from_yaw_pitch(yaw, pitch_deg.to_radians()))
            }
            Trajectory::Arc {
                look_at,
                radius,
                from_deg,
                to_deg,
                height,
                bob,
                roll_deg,
                roll_period_s,
            } => {
                let s = if duration > 0.0 {
                    (t / duration).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let a = (from_deg + (to_deg - from_deg) * s).to_radians();
                let pos = Vector3::new(
                    look_at[0] + radius * a.cos(),
                    look_at[1] + radius * a.sin(),
                    height + bob * (3.0 * TAU * s).sin(),
                );
                let roll = if *roll_period_s > 0.0 {
                    roll_deg.to_radians() * (TAU * t / roll_period_s).sin()
                } else {
                    0.0
                };
                let p = look_along(pos, v3(*look_at) - pos);
                // Roll turns the camera about its own optical axis (camera z).
                let r = p.rotation * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
                Pose::from_parts(p.translation, r)
            }
            Trajectory::Dolly { from, to, look_at } => {
                let s = if duration > 0.0 {
                    (t / duration).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                // Cosine easing: zero velocity at both ends.
                let e = 0.5 - 0.5 * (std::f64::consts::PI * s).cos();
                let pos = v3(*from) + (v3(*to) - v3(*from)) * e;
                look_along(pos, v3(*look_at) - pos)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_along_points_the_optical_axis() {
        let p = look_along(Vector3::new(1.0, 2.0, 1.5), Vector3::new(1.0, 0.0, 0.0));
        let z = p.rotation * Vector3::z();
        let y = p.rotation * Vector3::y();
        assert!((z - Vector3::x()).norm() < 1e-12);
        // Camera y (down) points to world -z.
        assert!((y + Vector3::z()).norm() < 1e-12);
    }

    #[test]
    fn arc_faces_its_centre_and_rolls() {
        let t = Trajectory::Arc {
            look_at: [0.0, 0.0, 1.0],
            radius: 2.0,
            from_deg: 180.0,
            to_deg: 270.0,
            height: 1.5,
            bob: 0.0,
            roll_deg: 10.0,
            roll_period_s: 4.0,
        };
        let p = t.pose(1.0, 10.0);
        let c = p.inverse_transform_point(&nalgebra::Point3::new(0.0, 0.0, 1.0));
        assert!(c.x.abs() < 1e-9 && c.y.abs() < 1e-9 && c.z > 1.9, "{c:?}");
        // A quarter period in: full roll, so camera x is tilted by 10 degrees from level.
        let x = p.rotation * Vector3::x();
        assert!((x.z.asin().to_degrees().abs() - 10.0).abs() < 0.5, "{x:?}");
    }

    #[test]
    fn loop_returns_to_start() {
        let t = Trajectory::Loop {
            center: [0.0, 0.0, 1.4],
            radius: [1.2, 0.9],
            pitch_deg: -10.0,
            bob: 0.1,
            heading_offset_deg: 0.0,
        };
        let a = t.pose(0.0, 15.0);
        let b = t.pose(15.0, 15.0);
        let mid = t.pose(7.5, 15.0);
        assert!((a.to_matrix() - b.to_matrix()).norm() < 1e-9);
        assert!((a.translation.vector - mid.translation.vector).norm() > 1.5);
    }
}
