//! Aerial search scenes for colour-only drones: open ground with sheds, vehicles and crates,
//! people standing, sitting and lying, drones circling 20-30 m up with the camera tilted down,
//! sending GNSS (with noise), the gimbal's attitude (with drift) and their height above ground
//! (barometer) and no depth (no depth camera reaches that far). Two families: `aerial` for
//! development and `aerial_b` (another field, other people and postures, other heights and
//! tilts), which nothing was tuned on; `aerial_c` (a third field) flies the ends of the height
//! range, 10 m and 40 m up, and was not tuned on either.

use crate::config::{BlockSpec, GeoSpec, Posture, RoomSpec, SimConfig};
use crate::presets::{base, block, posed, vperson};
use crate::scene::BlockKind;
use crate::trajectory::Trajectory;

/// Frames of one orbit (30 s at 30 fps).
pub(crate) const ORBIT_FRAMES: usize = 900;
/// The field is this big (its fence is the horizon); the sky is far above any drone.
const FIELD_SIZE: [f64; 3] = [140.0, 140.0, 90.0];
/// Daylight: the scene is lit evenly (no lamps).
const DAYLIGHT: f64 = 0.95;
/// Error of the gimbal's attitude, degrees.
const GIMBAL_SIGMA_DEG: f64 = 1.0;
/// Error of the barometer's height above ground, metres.
const BARO_SIGMA_M: f64 = 0.5;

pub(crate) fn field(seed: u64, blocks: Vec<BlockSpec>) -> RoomSpec {
    RoomSpec {
        size: FIELD_SIZE,
        texture_seed: seed,
        ambient: DAYLIGHT,
        lights: Vec::new(),
        furniture: false,
        blocks,
    }
}

/// A shed, a van, a car and crates: what a person may stand behind.
pub(crate) fn obstacles(shift: [f64; 2]) -> Vec<BlockSpec> {
    let at = |x: f64, y: f64| [x + shift[0], y + shift[1]];
    let mut v = Vec::new();
    let mut put = |c: [f64; 2], half: [f64; 2], h: f64, kind| {
        v.push(block(
            [c[0] - half[0], c[1] - half[1], 0.0],
            [c[0] + half[0], c[1] + half[1], h],
            kind,
        ));
    };
    put(at(-9.0, 7.0), [2.5, 1.8], 2.6, BlockKind::Wood);
    put(at(8.0, -6.0), [2.4, 1.0], 2.0, BlockKind::Metal);
    put(at(4.0, 9.0), [2.2, 0.9], 1.5, BlockKind::Metal);
    put(at(-6.0, -8.0), [0.6, 0.6], 1.0, BlockKind::Cardboard);
    put(at(-4.5, -8.5), [0.5, 0.5], 0.8, BlockKind::Cardboard);
    put(at(12.0, 4.0), [1.5, 0.6], 1.2, BlockKind::Wood);
    v
}

/// The aerial sensors: consumer GNSS every 6th frame (5 Hz), gimbal and barometer, no
/// odometry.
pub fn aerial_geo(origin: gs_core::GeoFix) -> GeoSpec {
    GeoSpec {
        every: 6,
        pose_hint: false,
        attitude_sigma_deg: Some(GIMBAL_SIGMA_DEG),
        agl_sigma_m: Some(BARO_SIGMA_M),
        ..GeoSpec::at(origin)
    }
}

impl SimConfig {
    /// Aerial family A (development), drone A: an orbit of 18 m radius 25 m up, the camera
    /// looking in and 55 degrees down over a field where eight people stand, sit, lie and
    /// walk. No depth is meant to be sent (drop it); `geo` is left to the caller
    /// ([`aerial_geo`]).
    pub fn aerial() -> Self {
        let people = vec![
            posed(1, 1.76, 1.0, [2.0, 3.0], [3.0, 3.0], Posture::Standing),
            posed(2, 1.62, 0.9, [-5.0, 2.0], [-5.0, 4.0], Posture::Sitting),
            posed(3, 1.80, 1.1, [6.0, -2.0], [7.0, -1.0], Posture::Lying),
            posed(4, 1.70, 1.0, [-3.0, -5.0], [-4.0, -5.0], Posture::Standing),
            posed(5, 1.68, 1.2, [9.0, 5.0], [9.0, 4.0], Posture::Lying),
            // Three metres from person 1: they must stay two finds.
            posed(6, 1.74, 1.0, [5.0, 3.0], [5.0, 2.0], Posture::Standing),
            vperson(7, 1.78, 1.0, 1.1, &[[-10.0, -2.0], [2.0, -10.0]], 0.0),
            vperson(8, 1.66, 0.95, 0.9, &[[-8.0, 10.0], [6.0, 11.0]], 3.0),
        ];
        let traj = Trajectory::Loop {
            center: [0.0, 0.0, 25.0],
            radius: [18.0, 18.0],
            pitch_deg: -55.0,
            bob: 0.5,
            heading_offset_deg: 180.0,
        };
        let mut cfg = base(traj, ORBIT_FRAMES, people, 71);
        cfg.room = field(73, obstacles([0.0, 0.0]));
        cfg
    }

    /// Family A, drone B: a wider orbit 30 m up, 60 degrees down, turned off the centre.
    pub fn aerial_second_drone() -> Self {
        let mut cfg = Self::aerial();
        cfg.trajectory = Trajectory::Loop {
            center: [2.0, -1.0, 30.0],
            radius: [22.0, 20.0],
            pitch_deg: -60.0,
            bob: 0.8,
            heading_offset_deg: 170.0,
        };
        cfg.seed = 72;
        cfg
    }

    /// Aerial family B (validation, never tuned on), drone A: another field and people
    /// (more sitting and lying, other builds and outfits), an orbit 20 m up, 50 degrees
    /// down.
    pub fn aerial_b() -> Self {
        let people = vec![
            posed(11, 1.70, 1.3, [-2.0, -3.0], [0.0, -3.0], Posture::Lying),
            posed(12, 1.84, 0.85, [4.0, 6.0], [4.0, 8.0], Posture::Standing),
            // Beside the shed (its wall at x = -3.5), not in it.
            posed(13, 1.58, 1.0, [-2.5, 4.5], [-1.5, 5.5], Posture::Sitting),
            posed(14, 1.75, 1.1, [7.0, -5.0], [8.0, -7.0], Posture::Sitting),
            posed(15, 1.66, 1.0, [1.0, 6.0], [2.0, 7.0], Posture::Lying),
            posed(16, 1.90, 1.0, [-6.0, -7.0], [-6.0, -6.0], Posture::Standing),
            vperson(17, 1.72, 1.05, 1.0, &[[-9.0, 8.0], [9.0, -9.0]], 1.0),
        ];
        let traj = Trajectory::Loop {
            center: [1.0, 0.0, 20.0],
            radius: [15.0, 13.0],
            pitch_deg: -50.0,
            bob: 0.4,
            heading_offset_deg: 185.0,
        };
        let mut cfg = base(traj, ORBIT_FRAMES, people, 81);
        cfg.room = field(83, obstacles([3.0, -2.0]));
        cfg
    }

    /// Family B, drone B: 28 m up, 65 degrees down, the other way round the field.
    pub fn aerial_b_second_drone() -> Self {
        let mut cfg = Self::aerial_b();
        cfg.trajectory = Trajectory::Loop {
            center: [-1.0, 1.0, 28.0],
            radius: [19.0, 21.0],
            pitch_deg: -65.0,
            bob: 0.6,
            heading_offset_deg: 195.0,
        };
        cfg.seed = 82;
        cfg
    }
}

impl SimConfig {
    /// Aerial family C (validation, never tuned on), drone A: a third field and people, an
    /// orbit only 10 m up, 35 degrees down (people large and seen from the side).
    pub fn aerial_c() -> Self {
        let people = vec![
            posed(21, 1.68, 1.0, [2.0, -5.0], [2.5, -5.5], Posture::Sitting),
            posed(22, 1.78, 1.15, [-6.0, 1.0], [-6.0, 3.0], Posture::Lying),
            posed(23, 1.62, 0.9, [0.0, 5.0], [1.0, 6.0], Posture::Standing),
            // Three metres from person 23: two finds.
            posed(24, 1.86, 1.05, [3.0, 5.0], [3.0, 4.0], Posture::Standing),
            posed(25, 1.74, 1.0, [8.0, 2.0], [9.0, 3.0], Posture::Lying),
            posed(26, 1.60, 0.95, [-4.0, -6.0], [-3.0, -6.0], Posture::Sitting),
            // Along the field, clear of the van and of everyone.
            vperson(27, 1.76, 1.0, 1.2, &[[11.0, -1.0], [-10.0, -1.0]], 2.0),
        ];
        let traj = Trajectory::Loop {
            center: [0.0, 0.0, 10.0],
            radius: [14.0, 13.0],
            pitch_deg: -35.0,
            bob: 0.3,
            heading_offset_deg: 180.0,
        };
        let mut cfg = base(traj, ORBIT_FRAMES, people, 91);
        cfg.room = field(93, obstacles([-2.0, 3.0]));
        cfg
    }

    /// Family C, drone B: 40 m up on a wider orbit, 58 degrees down (people ~47 m away).
    pub fn aerial_c_second_drone() -> Self {
        let mut cfg = Self::aerial_c();
        cfg.trajectory = Trajectory::Loop {
            center: [1.0, -1.0, 40.0],
            radius: [25.0, 24.0],
            pitch_deg: -58.0,
            bob: 1.0,
            heading_offset_deg: 175.0,
        };
        cfg.seed = 92;
        cfg
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Simulator;

    #[test]
    fn drones_high_above_see_every_posture_with_their_attitude_and_height() {
        let origin = gs_core::GeoFix::new(46.6, 7.9, 600.0).expect("fix");
        for cfg in [SimConfig::aerial(), SimConfig::aerial_b_second_drone()] {
            let sim = Simulator::new(cfg.scaled(0.5).with_geo(aerial_geo(origin))).expect("sim");
            let mut seen = std::collections::BTreeSet::new();
            for i in (0..sim.len()).step_by(60) {
                let f = sim.render(i).expect("render");
                let z = f.pose.translation.vector.z;
                assert!((19.0..=31.0).contains(&z), "{z}");
                let h = f.frame.height_agl.expect("baro");
                assert!((h.0 - z).abs() < 3.0, "{} vs {z}", h.0);
                let att = f.frame.attitude.expect("gimbal");
                assert!(att.pitch_deg < -40.0, "{att:?}");
                for p in f.people.iter().filter(|p| p.visibility > 0.5) {
                    seen.insert(p.id);
                    let b = p.bbox.expect("box");
                    // People are small from up there (a VGA frame: 15-60 px at half scale).
                    assert!(b.h.max(b.w) < 80.0, "{b:?}");
                }
            }
            let n = sim.config().people.len();
            assert!(seen.len() + 1 >= n, "{} of {n} seen: {seen:?}", seen.len());
        }
    }

    #[test]
    fn family_c_flies_the_ends_of_the_height_range() {
        let origin = gs_core::GeoFix::new(46.6, 7.9, 600.0).expect("fix");
        for (cfg, heights) in [
            (SimConfig::aerial_c(), 9.0..=11.0),
            (SimConfig::aerial_c_second_drone(), 38.0..=42.0),
        ] {
            let sim = Simulator::new(cfg.scaled(0.5).with_geo(aerial_geo(origin))).expect("sim");
            let mut seen = std::collections::BTreeSet::new();
            for i in (0..sim.len()).step_by(60) {
                let f = sim.render(i).expect("render");
                let z = f.pose.translation.vector.z;
                assert!(heights.contains(&z), "{z}");
                seen.extend(f.people.iter().filter(|p| p.visibility > 0.5).map(|p| p.id));
            }
            let n = sim.config().people.len();
            assert!(seen.len() + 1 >= n, "{} of {n} seen: {seen:?}", seen.len());
        }
    }
}
