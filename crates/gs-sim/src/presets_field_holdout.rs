//! A hold-out yard for the search map's depth + SLAM drones (written before any change it
//! scores, and only ever scored): another yard, other stacks, other people and other laps
//! than field_search, which was read while the SAR map's SLAM path was built.

use crate::config::{BlockSpec, Posture, SimConfig};
use crate::presets::{base, block, posed, validation_room, vperson};
use crate::scene::BlockKind;
use crate::trajectory::Trajectory;

/// Frames of one lap (18 s at 30 fps).
const LAP_FRAMES: usize = 540;

/// Pallets and containers: an L of stacks in the middle, uneven rows along the fences.
fn yard_blocks() -> Vec<BlockSpec> {
    let mut v = vec![
        block([-5.0, -0.6, 0.0], [-1.5, 0.9, 1.9], BlockKind::Metal),
        block([-0.5, -1.0, 0.0], [1.0, 1.0, 1.4], BlockKind::Wood),
        block([2.2, -0.4, 0.0], [5.0, 0.7, 2.4], BlockKind::Cardboard),
    ];
    for (i, x) in [-10.5, -6.0, -2.5, 2.0, 6.5, 9.5].iter().enumerate() {
        let h = 0.9 + 0.3 * (i % 4) as f64;
        v.push(block(
            [*x, 7.2, 0.0],
            [x + 1.2 + 0.2 * (i % 2) as f64, 7.9, h],
            BlockKind::Cardboard,
        ));
        v.push(block(
            [x + 0.4, -7.9, 0.0],
            [x + 1.9, -7.1, h + 0.4],
            BlockKind::Wood,
        ));
    }
    for y in [-4.5, -0.5, 3.5] {
        v.push(block([12.2, y, 0.0], [12.9, y + 1.1, 1.6], BlockKind::Wood));
        v.push(block(
            [-12.9, y + 0.5, 0.0],
            [-12.2, y + 1.5, 2.0],
            BlockKind::Metal,
        ));
    }
    v
}

impl SimConfig {
    /// The hold-out yard, drone A (outer lap): 26 x 16 m; two pairs 3 m apart (one of them
    /// standing, one standing beside someone sitting), a person sitting by the fence, two
    /// walking along the long sides and one past the first pair; a lap of 540 frames at about 1.8 m, camera looking outwards and down.
    pub fn field_holdout() -> Self {
        let people = vec![
            posed(
                41,
                1.68,
                1.0,
                [-10.0, -2.0],
                [-9.0, -2.0],
                Posture::Standing,
            ),
            // Three metres from person 41.
            posed(42, 1.84, 1.15, [-10.0, 1.0], [-9.0, 1.2], Posture::Standing),
            posed(43, 1.58, 0.9, [10.2, 2.0], [9.0, 1.5], Posture::Standing),
            // Three metres from person 43.
            posed(44, 1.76, 1.05, [10.2, -1.0], [9.0, -1.0], Posture::Sitting),
            posed(45, 1.72, 1.0, [3.0, 6.5], [4.5, 6.5], Posture::Sitting),
            vperson(46, 1.80, 1.1, 0.8, &[[8.0, -5.8], [-8.5, -6.0]], 1.0),
            vperson(47, 1.62, 0.95, 0.6, &[[-8.0, 4.9], [7.5, 5.1]], 0.0),
            vperson(48, 1.90, 1.2, 0.5, &[[-11.4, -5.5], [-11.4, 5.5]], 4.0),
        ];
        let traj = Trajectory::Loop {
            center: [0.3, -0.2, 1.8],
            radius: [8.4, 3.6],
            pitch_deg: -16.0,
            bob: 0.12,
            heading_offset_deg: -8.0,
        };
        let mut cfg = base(traj, LAP_FRAMES, people, 61);
        cfg.room = validation_room([26.0, 16.0, 9.0], 67, yard_blocks());
        cfg
    }

    /// The hold-out yard seen by drone B: an inner lap 1.4 m up, heading turned the other
    /// way, its own sensor noise.
    pub fn field_holdout_second_drone() -> Self {
        let mut cfg = Self::field_holdout();
        cfg.trajectory = Trajectory::Loop {
            center: [-0.4, 0.3, 1.4],
            radius: [7.3, 2.9],
            pitch_deg: -10.0,
            bob: 0.07,
            heading_offset_deg: -25.0,
        };
        cfg.seed = 62;
        cfg
    }
}

#[cfg(test)]
mod tests {
    use crate::config::SimConfig;
    use crate::presets_field::tests::assert_a_yard_lap;

    #[test]
    fn both_drones_of_the_hold_out_yard_see_its_people_with_depth_over_laps_gnss_can_align() {
        assert_a_yard_lap(SimConfig::field_holdout(), 6);
        assert_a_yard_lap(SimConfig::field_holdout_second_drone(), 6);
    }
}
