//! The frontend's constant-velocity motion model, scaled by the time between frames: a
//! frontend that has fallen behind gets every k-th frame with k varying, and a velocity taken
//! over a gap of 3 frames predicts a gap of 12 badly (dense alignment then tries every seed
//! and falls to the feature path: 199 ms a frame instead of 32, `sweep WHAT=thin`).

use gs_core::{Pose, RgbdFrame};

/// When a frame was taken, as the motion model counts time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamp {
    /// The drone's capture time.
    pub timestamp_ns: i64,
    /// The drone's frame counter.
    pub seq: u64,
}

impl Stamp {
    /// The frame's stamp.
    pub fn of(frame: &RgbdFrame) -> Self {
        Self {
            timestamp_ns: frame.timestamp_ns,
            seq: frame.seq,
        }
    }
}

/// Time from one stamp to a later one, in seconds and in frames (either unknown when it
/// does not increase: clients are not trusted to stamp frames well).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Elapsed {
    secs: Option<f64>,
    frames: Option<f64>,
}

fn elapsed(from: Stamp, to: Stamp) -> Elapsed {
    let dt = to.timestamp_ns.saturating_sub(from.timestamp_ns);
    let dn = to.seq.saturating_sub(from.seq);
    Elapsed {
        secs: (dt > 0).then_some(dt as f64 * 1e-9),
        frames: (dn > 0).then_some(dn as f64),
    }
}

/// The motion of the last tracked step, and how long that step took.
#[derive(Debug, Clone)]
pub struct MotionModel {
    velocity: Pose,
    span: Elapsed,
    /// The last tracked frame's stamp (kept while lost: prediction runs on from there).
    last: Option<Stamp>,
    max_scale: f64,
    same_step: f64,
}

impl MotionModel {
    /// A model at rest; a step is extrapolated to at most `max_scale` times its length, and
    /// steps whose lengths differ by at most `same_step` (a fraction) count as equal.
    pub fn new(max_scale: f64, same_step: f64) -> Self {
        Self {
            velocity: Pose::identity(),
            span: Elapsed::default(),
            last: None,
            max_scale,
            same_step,
        }
    }

    /// How many of the last step's lengths lie between the last tracked frame and `now`: by
    /// the clock where both steps have one, else by the frame counter, else one.
    fn ratio(&self, now: Stamp) -> f64 {
        let Some(last) = self.last else {
            return 1.0;
        };
        let e = elapsed(last, now);
        let r = match (e.secs, self.span.secs, e.frames, self.span.frames) {
            (Some(a), Some(b), _, _) => a / b,
            (_, _, Some(a), Some(b)) => a / b,
            _ => 1.0,
        };
        // Steps within a few per cent of each other are the same step: a camera's clock
        // jitters, and scaling by noise only moves the seed off the last motion.
        if (r - 1.0).abs() <= self.same_step {
            return 1.0;
        }
        r.clamp(0.0, self.max_scale.max(0.0))
    }

    /// Where the camera is at `now`, moving on from `from` (the last tracked pose).
    pub fn predict(&self, from: &Pose, now: Stamp) -> Pose {
        from * scaled(&self.velocity, self.ratio(now))
    }

    /// Takes a tracked frame: `prev` the pose tracked before it (`None` after a loss, which
    /// leaves the model at rest).
    pub fn update(&mut self, prev: Option<&Pose>, pose: &Pose, now: Stamp) {
        match (prev, self.last) {
            (Some(p), Some(last)) => {
                self.velocity = crate::icp::renormalise(&(p.inverse() * pose));
                self.span = elapsed(last, now);
            }
            _ => {
                self.velocity = Pose::identity();
                self.span = Elapsed::default();
            }
        }
        self.last = Some(now);
    }
}

/// `p` to the power `t` (rotation about the same axis by `t` times the angle, `t` times the
/// translation): exact for a pure rotation or translation, close for the small steps here.
fn scaled(p: &Pose, t: f64) -> Pose {
    if t == 1.0 {
        return *p;
    }
    Pose::from_parts((p.translation.vector * t).into(), p.rotation.powf(t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    fn stamp(seq: u64, fps: f64) -> Stamp {
        Stamp {
            timestamp_ns: (seq as f64 * 1e9 / fps) as i64,
            seq,
        }
    }

    /// A screw step (translation along the rotation's axis), for which `scaled` is exact.
    fn step() -> Pose {
        Pose::from_parts(
            Vector3::new(0.0, 0.02, 0.0).into(),
            UnitQuaternion::from_euler_angles(0.0, 0.02, 0.0),
        )
    }

    #[test]
    fn a_gap_four_times_as_long_predicts_four_steps() {
        let mut m = MotionModel::new(10.0, 0.1);
        let p0 = Pose::identity();
        m.update(None, &p0, stamp(0, 15.0));
        m.update(Some(&p0), &step(), stamp(3, 15.0));
        let want = step() * step() * step() * step() * step();
        let got = m.predict(&step(), stamp(15, 15.0));
        assert!((got.translation.vector - want.translation.vector).norm() < 1e-9);
        assert!(got.rotation.angle_to(&want.rotation) < 1e-9);
    }

    #[test]
    fn without_timestamps_the_frame_counter_measures_the_gap() {
        let mut m = MotionModel::new(10.0, 0.1);
        let at = |seq| Stamp {
            timestamp_ns: 0,
            seq,
        };
        m.update(None, &Pose::identity(), at(10));
        m.update(Some(&Pose::identity()), &step(), at(11));
        let got = m.predict(&Pose::identity(), at(13));
        assert!((got.translation.vector - step().translation.vector * 2.0).norm() < 1e-12);
    }

    #[test]
    fn a_huge_or_backwards_gap_is_bounded() {
        let mut m = MotionModel::new(10.0, 0.1);
        m.update(None, &Pose::identity(), stamp(100, 30.0));
        m.update(Some(&Pose::identity()), &step(), stamp(101, 30.0));
        let far = m.predict(&Pose::identity(), stamp(100_000, 30.0));
        assert!((far.translation.vector - step().translation.vector * 10.0).norm() < 1e-9);
        // A clock and a counter that go backwards say nothing: one step, as before.
        let back = m.predict(&Pose::identity(), stamp(50, 30.0));
        assert!((back.translation.vector - step().translation.vector).norm() < 1e-12);
    }

    #[test]
    fn after_a_loss_the_model_is_at_rest() {
        let mut m = MotionModel::new(10.0, 0.1);
        m.update(None, &Pose::identity(), stamp(0, 30.0));
        m.update(Some(&Pose::identity()), &step(), stamp(1, 30.0));
        m.update(None, &step(), stamp(5, 30.0));
        assert_eq!(m.predict(&step(), stamp(6, 30.0)), step());
    }
}
