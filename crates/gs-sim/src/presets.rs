//! Named scenarios: `people_crossing`, `loop_flight`, `demo`.
//!
//! Layout (world z up, room 8 x 6 x 3 m centred on the origin): a bookshelf and a table
//! against the far wall x = +4, a cabinet against the wall y = +3; people paths avoid them.

use crate::config::{Appearance, DepthNoise, PersonSpec, RoomSpec, SimConfig};
use crate::trajectory::Trajectory;
use gs_core::Intrinsics;

/// Kinect/TUM depth units per metre.
pub const TUM_DEPTH_SCALE: f32 = 5000.0;
/// Frame rate of the presets.
pub const PRESET_FPS: f64 = 30.0;
/// Epoch of frame 0 in the presets (2023-11-14, an ordinary Unix time like a real recording).
pub const PRESET_START_NS: i64 = 1_700_000_000_000_000_000;
/// Colour sensor noise of the presets, 8-bit levels.
pub const PRESET_COLOR_NOISE: f64 = 1.5;

/// A small palette of distinct outfits (skin, hair, shirt, trousers, short sleeves).
fn outfit(k: usize) -> Appearance {
    const SKINS: [[u8; 3]; 4] = [
        [224, 172, 140],
        [198, 134, 96],
        [141, 85, 56],
        [236, 188, 160],
    ];
    const HAIRS: [[u8; 3]; 4] = [[50, 35, 22], [20, 18, 18], [190, 160, 90], [120, 115, 110]];
    const SHIRTS: [[u8; 3]; 6] = [
        [190, 40, 40],
        [40, 90, 170],
        [60, 140, 70],
        [220, 190, 60],
        [225, 225, 220],
        [230, 110, 30],
    ];
    const TROUSERS: [[u8; 3]; 4] = [[40, 45, 70], [30, 30, 32], [120, 100, 70], [80, 80, 85]];
    Appearance {
        skin: SKINS[k % SKINS.len()],
        hair: HAIRS[(k + 1) % HAIRS.len()],
        shirt: SHIRTS[k % SHIRTS.len()],
        trousers: TROUSERS[(k + 2) % TROUSERS.len()],
        shoes: [30, 25, 25],
        short_sleeves: k % 2 == 1,
    }
}

fn person(id: u64, height: f64, speed: f64, path: &[[f64; 2]], start: f64) -> PersonSpec {
    PersonSpec {
        id,
        height,
        speed,
        waypoints: path.to_vec(),
        start_offset: start,
        looped: false,
        appearance: outfit(id as usize),
    }
}

fn base(trajectory: Trajectory, frames: usize, people: Vec<PersonSpec>, seed: u64) -> SimConfig {
    SimConfig {
        intrinsics: Intrinsics::kinect(),
        depth_scale: TUM_DEPTH_SCALE,
        fps: PRESET_FPS,
        frames,
        seed,
        noise: DepthNoise::default(),
        color_noise: PRESET_COLOR_NOISE,
        trajectory,
        people,
        room: RoomSpec::default(),
        start_time_ns: PRESET_START_NS,
    }
}

impl SimConfig {
    /// A static camera watching four people cross the room, passing in front of each
    /// other, entering and leaving the view (300 frames, 10 s).
    pub fn people_crossing() -> Self {
        let people = vec![
            person(1, 1.78, 1.0, &[[0.0, -2.6], [0.0, 2.6]], 0.3),
            person(2, 1.65, 1.2, &[[1.5, 2.6], [1.5, -2.6]], 0.8),
            person(3, 1.90, 0.9, &[[-1.5, -2.0], [2.5, 1.8]], 0.0),
            person(4, 1.55, 1.4, &[[2.8, 2.0], [-1.0, -2.2]], 4.5),
        ];
        let traj = Trajectory::Static {
            position: [-3.3, -0.3, 1.45],
            look_at: [1.0, 0.0, 0.95],
        };
        base(traj, 300, people, 1)
    }

    /// One lap of a drone around the room at about 1.4 m, looking at the walls, ending
    /// exactly at its start pose (loop closure); one person walks the other way round, so
    /// the drone meets them twice (450 frames).
    pub fn loop_flight() -> Self {
        let mut walker = person(
            1,
            1.72,
            0.8,
            &[[2.9, -2.1], [-2.9, -2.1], [-2.9, 2.1], [2.9, 2.1]],
            4.0,
        );
        walker.looped = true;
        let traj = Trajectory::Loop {
            center: [0.0, 0.0, 1.4],
            radius: [1.3, 0.9],
            pitch_deg: -12.0,
            bob: 0.08,
            heading_offset_deg: 0.0,
        };
        base(traj, 450, vec![walker], 2)
    }

    /// A short mixed flight (150 frames): the camera glides sideways while three people
    /// cross in front of it.
    pub fn demo() -> Self {
        let people = vec![
            person(1, 1.80, 1.1, &[[0.2, -2.6], [0.2, 2.6]], 1.0),
            person(2, 1.62, 0.9, &[[1.6, 2.6], [1.6, -2.6]], 1.5),
            person(3, 1.70, 1.3, &[[-1.2, 1.8], [2.4, -1.6]], 0.5),
        ];
        let traj = Trajectory::Dolly {
            from: [-3.2, -0.7, 1.5],
            to: [-2.7, 0.7, 1.35],
            look_at: [1.5, 0.0, 1.0],
        };
        base(traj, 150, people, 3)
    }

    /// The flight `groundstation demo` flies (150 frames): the camera glides sideways 3.5 m
    /// from the far wall, inside the range the SLAM frontend trusts (4 m), while three people
    /// cross between it and the wall. (`demo()` looks down the whole room, 6-7 m to the walls:
    /// SLAM had only the floor and the walking people to track and was lost.)
    pub fn demo_flight() -> Self {
        let people = vec![
            person(1, 1.80, 1.1, &[[1.8, -2.6], [1.8, 2.6]], 1.0),
            person(2, 1.62, 0.9, &[[2.6, 2.6], [2.6, -2.6]], 1.5),
            person(3, 1.70, 1.3, &[[1.6, 1.8], [3.4, -1.6]], 0.5),
        ];
        let traj = Trajectory::Dolly {
            from: [0.4, -0.9, 1.5],
            to: [0.7, 0.9, 1.35],
            look_at: [4.0, 0.0, 1.0],
        };
        base(traj, 150, people, 3)
    }
}
