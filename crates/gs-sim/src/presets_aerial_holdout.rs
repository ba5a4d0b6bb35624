//! Aerial family D, the search map's hold-out (written before any change it scores, and
//! only ever scored): a fourth field and eight people, two drones 22 m and 27 m up. Family B
//! was diagnosed on for the cross-drone merging, so it is a development set from here on.

use crate::config::{Posture, SimConfig};
use crate::presets::{base, posed, vperson};
use crate::presets_aerial::{field, obstacles, ORBIT_FRAMES};
use crate::trajectory::Trajectory;

impl SimConfig {
    /// Family D (hold-out), drone A: an orbit 22 m up, 52 degrees down, over a field where
    /// two pairs stand or sit 3 m apart, someone lies by a van and two people walk.
    pub fn aerial_d() -> Self {
        let people = vec![
            posed(31, 1.64, 0.95, [-5.0, 2.0], [-5.0, 3.0], Posture::Standing),
            // Three metres from person 31.
            posed(32, 1.80, 1.1, [-2.0, 2.0], [-2.0, 1.0], Posture::Sitting),
            posed(33, 1.72, 1.0, [6.0, 5.0], [7.0, 5.0], Posture::Lying),
            posed(34, 1.57, 0.9, [3.0, -6.0], [3.5, -6.5], Posture::Standing),
            // Three metres from person 34.
            posed(35, 1.88, 1.2, [6.0, -6.0], [6.0, -5.0], Posture::Standing),
            posed(36, 1.70, 1.05, [-8.0, -4.0], [-8.5, -3.0], Posture::Sitting),
            vperson(37, 1.82, 1.1, 1.1, &[[-10.0, -9.0], [10.0, 8.0]], 3.0),
            vperson(38, 1.66, 0.95, 0.9, &[[9.0, -10.0], [-7.0, 9.0]], 6.0),
        ];
        let traj = Trajectory::Loop {
            center: [0.5, -0.5, 22.0],
            radius: [16.0, 15.0],
            pitch_deg: -52.0,
            bob: 0.5,
            heading_offset_deg: 178.0,
        };
        let mut cfg = base(traj, ORBIT_FRAMES, people, 101);
        cfg.room = field(103, obstacles([1.0, 1.5]));
        cfg
    }

    /// Family D, drone B: 27 m up, 62 degrees down, on a wider orbit off the centre.
    pub fn aerial_d_second_drone() -> Self {
        let mut cfg = Self::aerial_d();
        cfg.trajectory = Trajectory::Loop {
            center: [-1.5, 1.0, 27.0],
            radius: [20.0, 19.0],
            pitch_deg: -62.0,
            bob: 0.7,
            heading_offset_deg: 168.0,
        };
        cfg.seed = 102;
        cfg
    }
}

#[cfg(test)]
mod tests {
    use crate::config::SimConfig;
    use crate::presets_aerial::aerial_geo;
    use crate::Simulator;

    #[test]
    fn both_drones_of_family_d_see_its_people_from_20_to_30_m() {
        let origin = gs_core::GeoFix::new(46.6, 7.9, 600.0).expect("fix");
        for cfg in [SimConfig::aerial_d(), SimConfig::aerial_d_second_drone()] {
            let sim = Simulator::new(cfg.scaled(0.5).with_geo(aerial_geo(origin))).expect("sim");
            let mut seen = std::collections::BTreeSet::new();
            for i in (0..sim.len()).step_by(60) {
                let f = sim.render(i).expect("render");
                let z = f.pose.translation.vector.z;
                assert!((20.0..=30.0).contains(&z), "{z}");
                seen.extend(f.people.iter().filter(|p| p.visibility > 0.5).map(|p| p.id));
            }
            let n = sim.config().people.len();
            assert!(seen.len() + 1 >= n, "{} of {n} seen: {seen:?}", seen.len());
        }
    }
}
