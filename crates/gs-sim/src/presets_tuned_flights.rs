//! Moving-camera flights of the tuned family (`people_crossing`'s room, walkers and clothes):
//! what the 2D and 3D people chains may be tuned on while the camera flies. The validation
//! family's flights (`validation_arc`, `validation_group`) stay for scoring only.

use crate::config::SimConfig;
use crate::presets::{base, person};
use crate::trajectory::Trajectory;

impl SimConfig {
    /// Tuned family, 2D tracking from a flying camera (300 frames): `people_crossing`'s four
    /// walkers and a fifth person standing still, the camera arcing 50 degrees around them at
    /// 1.5 m, rolling 7 degrees and bobbing 0.12 m.
    pub fn crossing_arc() -> Self {
        let mut cfg = Self::people_crossing();
        cfg.people
            .push(person(5, 1.70, 0.0, &[[2.0, 0.9], [1.0, 0.9]], 0.0));
        cfg.trajectory = Trajectory::Arc {
            look_at: [1.0, 0.0, 0.95],
            radius: 4.0,
            from_deg: 160.0,
            to_deg: 210.0,
            height: 1.5,
            bob: 0.12,
            roll_deg: 7.0,
            roll_period_s: 4.3,
        };
        cfg.seed = 5;
        cfg
    }

    /// Tuned family, people standing close from a flying camera (300 frames): a pair 0.4 m
    /// apart, a group of three, two walkers passing them; the camera arcs 35 degrees at 1.6 m,
    /// rolling 4 degrees.
    pub fn group_arc() -> Self {
        let stand = |id, h, at: [f64; 2]| person(id, h, 0.0, &[at, [at[0] - 1.0, at[1]]], 0.0);
        let people = vec![
            stand(1, 1.76, [1.0, -0.9]),
            stand(2, 1.68, [1.0, -0.5]),
            stand(3, 1.72, [2.2, 0.5]),
            stand(4, 1.64, [2.2, 1.2]),
            stand(5, 1.84, [2.6, 0.85]),
            person(6, 1.80, 1.0, &[[0.2, 2.6], [0.4, -2.6]], 0.5),
            person(7, 1.66, 0.8, &[[3.0, -2.4], [1.6, 2.4]], 2.0),
        ];
        let traj = Trajectory::Arc {
            look_at: [1.6, 0.2, 1.0],
            radius: 3.6,
            from_deg: 170.0,
            to_deg: 205.0,
            height: 1.6,
            bob: 0.08,
            roll_deg: 4.0,
            roll_period_s: 5.1,
        };
        base(traj, 300, people, 6)
    }
}
