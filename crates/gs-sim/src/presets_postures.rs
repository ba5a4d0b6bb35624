//! Scenes for scoring postures from skeletons: people standing, sitting (on the ground, legs
//! stretched) and lying (on the back) at several headings, seen from a person's or a low
//! hovering drone's height. Two families: `postures_a` (the lab room, a camera panning at
//! 1.5 m) is the one thresholds may be set on; `postures_b` (another room, other bodies,
//! layout and headings, a camera 2.4 m up looking down at them) is for reporting only.

use crate::config::{Posture, SimConfig};
use crate::presets::{base, posed, validation_room};
use crate::trajectory::Trajectory;

impl SimConfig {
    /// Posture family A (tuning): six people 2.5-4.5 m from a camera at 1.5 m that pans 12
    /// degrees either way (60 frames, 2 s).
    pub fn postures_a() -> Self {
        let people = vec![
            posed(1, 1.78, 1.0, [-0.5, -1.6], [-1.5, -1.6], Posture::Standing),
            posed(2, 1.62, 1.2, [0.7, 0.9], [0.7, 2.0], Posture::Standing),
            posed(3, 1.70, 1.0, [-0.7, 0.2], [-1.7, 0.2], Posture::Sitting),
            posed(4, 1.84, 0.9, [0.5, -0.6], [0.5, -1.6], Posture::Sitting),
            posed(5, 1.75, 1.1, [-0.3, 1.8], [-0.3, 0.8], Posture::Lying),
            posed(6, 1.66, 1.0, [1.1, -2.2], [1.1, -1.2], Posture::Lying),
        ];
        let traj = Trajectory::Pan {
            position: [-3.5, 0.0, 1.5],
            look_at: [0.0, 0.0, 0.6],
            amplitude_deg: 12.0,
            period_s: 2.0,
        };
        base(traj, 60, people, 41)
    }

    /// Posture family B (validation, never tuned on): seven people in another room, other
    /// heights, builds and headings (some facing away, some diagonal), a static camera 2.4 m
    /// up looking down at them (45 frames: only the sensor noise changes).
    pub fn postures_b() -> Self {
        let people = vec![
            posed(1, 1.68, 1.3, [1.4, 1.5], [0.6, 0.9], Posture::Standing),
            posed(2, 1.92, 0.9, [2.4, -1.0], [3.4, -1.2], Posture::Standing),
            posed(3, 1.58, 1.1, [0.6, -1.2], [0.0, -0.4], Posture::Sitting),
            posed(4, 1.80, 1.2, [2.8, 1.0], [3.6, 1.6], Posture::Sitting),
            posed(5, 1.72, 1.0, [1.0, 0.3], [1.7, 1.0], Posture::Lying),
            posed(6, 1.86, 1.1, [3.2, -0.2], [3.2, 0.8], Posture::Lying),
            posed(7, 1.64, 0.9, [0.4, 2.1], [-0.6, 2.1], Posture::Sitting),
        ];
        let traj = Trajectory::Static {
            position: [-2.0, 0.0, 2.4],
            look_at: [1.8, 0.0, 0.3],
        };
        let mut cfg = base(traj, 45, people, 57);
        cfg.room = validation_room([12.0, 9.0, 3.2], 61, Vec::new());
        cfg
    }
}
