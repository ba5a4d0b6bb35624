//! An open-air search scene for the SAR map: a walled yard of stacked crates and pallets, two
//! drones flying laps around its middle, people standing, sitting out of the way and walking
//! in the ring between the laps and the fence. Its laps span 15 m by 6 m, enough for a
//! consumer GNSS receiver (1.5 m) to align a drone's local map to its track. Nothing was tuned
//! on it (the 3D people chain and the SAR map's parameters were set before it existed).

use crate::config::{BlockSpec, GeoSpec, SimConfig};
use crate::presets::{base, block, still, validation_room, vperson};
use crate::scene::BlockKind;
use crate::trajectory::Trajectory;

/// Frames of one lap (15 s at 30 fps).
const LAP_FRAMES: usize = 450;

/// Crates and pallets along the fence and in the middle (what SLAM sees besides the fence).
fn yard_blocks() -> Vec<BlockSpec> {
    let mut v = Vec::new();
    // Middle row the drones fly around.
    for (x0, x1, h) in [(-4.5, -2.0, 1.6), (-1.2, 1.2, 2.2), (2.0, 4.5, 1.3)] {
        v.push(block([x0, -0.8, 0.0], [x1, 0.8, h], BlockKind::Cardboard));
    }
    // Along the long fences, gaps between them.
    for (i, x) in [-9.0, -5.5, -1.0, 3.5, 8.0].iter().enumerate() {
        let h = 1.0 + 0.35 * (i % 3) as f64;
        v.push(block([*x, 6.2, 0.0], [x + 1.6, 6.9, h], BlockKind::Wood));
        v.push(block(
            [x + 0.8, -6.9, 0.0],
            [x + 2.2, -6.2, h + 0.3],
            BlockKind::Cardboard,
        ));
    }
    // Along the short fences.
    for y in [-3.5, 2.0] {
        v.push(block(
            [11.2, y, 0.0],
            [11.9, y + 1.4, 1.8],
            BlockKind::Metal,
        ));
        v.push(block(
            [-11.9, y - 1.0, 0.0],
            [-11.2, y + 0.6, 1.5],
            BlockKind::Wood,
        ));
    }
    v
}

impl SimConfig {
    /// The open-air search scene (drone A, the outer lap): a 24 x 14 m yard; people stand,
    /// walk and wait between the lap and the fence, two of them 3 m apart; one lap of 450
    /// frames at about 1.6 m, camera looking outwards and down. Placed on Earth by the caller
    /// (`geo`), as each drone's GNSS and odometry would.
    pub fn field_search() -> Self {
        let people = vec![
            still(1, 1.74, 1.0, [9.6, -0.6], [8.0, -0.6]),
            // Two people 3 m apart: they must stay two finds.
            still(2, 1.66, 1.1, [9.4, 2.4], [8.0, 2.4]),
            still(3, 1.82, 1.2, [-9.6, 1.0], [-8.0, 1.0]),
            still(4, 1.60, 0.9, [0.6, 5.0], [0.6, 3.0]),
            vperson(5, 1.78, 1.0, 0.7, &[[-7.5, -5.0], [6.5, -5.1]], 0.0),
            vperson(6, 1.70, 1.15, 0.6, &[[7.0, 5.0], [-7.0, 5.2]], 2.0),
        ];
        let traj = Trajectory::Loop {
            center: [0.0, 0.0, 1.6],
            radius: [7.5, 3.2],
            pitch_deg: -14.0,
            bob: 0.1,
            heading_offset_deg: 0.0,
        };
        let mut cfg = base(traj, LAP_FRAMES, people, 31);
        cfg.room = validation_room([24.0, 14.0, 8.0], 57, yard_blocks());
        cfg
    }

    /// The same yard and people seen by drone B: an inner lap, heading turned 20 degrees, its
    /// own sensor noise.
    pub fn field_search_second_drone() -> Self {
        let mut cfg = Self::field_search();
        cfg.trajectory = Trajectory::Loop {
            center: [0.0, 0.0, 1.5],
            radius: [6.6, 2.6],
            pitch_deg: -12.0,
            bob: 0.08,
            heading_offset_deg: 20.0,
        };
        cfg.seed = 32;
        cfg
    }

    /// This flight placed on Earth at `geo`.
    pub fn with_geo(mut self, geo: GeoSpec) -> Self {
        self.geo = Some(geo);
        self
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::Simulator;

    /// The lap spans enough for GNSS to align it, every frame has depth, and the drone sees
    /// at least `people` people well.
    pub(crate) fn assert_a_yard_lap(cfg: SimConfig, people: usize) {
        let sim = Simulator::new(cfg.scaled(0.25)).expect("sim");
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        let mut seen = std::collections::BTreeSet::new();
        for i in (0..sim.len()).step_by(15) {
            let f = sim.render(i).expect("render");
            let t = f.pose.translation.vector;
            for k in 0..2 {
                lo[k] = lo[k].min(t[k]);
                hi[k] = hi[k].max(t[k]);
            }
            let valid = f
                .frame
                .depth
                .as_ref()
                .map_or(0, |d| d.data.iter().filter(|v| **v > 0).count());
            assert!(valid > 0, "frame {i} has no depth");
            for p in f.people.iter().filter(|p| p.visibility > 0.5) {
                seen.insert(p.id);
            }
        }
        assert!(hi[0] - lo[0] > 12.0 && hi[1] - lo[1] > 4.0, "{lo:?} {hi:?}");
        assert!(seen.len() >= people, "people seen: {seen:?}");
    }

    #[test]
    fn both_drones_see_people_in_the_yard_and_the_laps_span_enough_for_gnss() {
        assert_a_yard_lap(SimConfig::field_search(), 5);
        assert_a_yard_lap(SimConfig::field_search_second_drone(), 5);
    }
}
