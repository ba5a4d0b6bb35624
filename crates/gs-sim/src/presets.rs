//! Named scenarios: `people_crossing`, `loop_flight`, `demo` (the tuned family: the 3D
//! people chain was tuned and its fusion fitted on these), the validation family
//! (`validation_arc`, `validation_group`: other rooms, furniture, clothing, builds, still
//! people and tilted moving cameras, for scoring only) and small test scenes.
//!
//! Layout (world z up, room 8 x 6 x 3 m centred on the origin): a bookshelf and a table
//! against the far wall x = +4, a cabinet against the wall y = +3; people paths avoid them.

use crate::config::{
    Appearance, BlockSpec, ClothPattern, DepthNoise, Light, PersonSpec, Posture, RoomSpec,
    SimConfig,
};
use crate::scene::BlockKind;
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
        ..Appearance::default()
    }
}

pub(crate) fn person(
    id: u64,
    height: f64,
    speed: f64,
    path: &[[f64; 2]],
    start: f64,
) -> PersonSpec {
    PersonSpec {
        id,
        height,
        speed,
        waypoints: path.to_vec(),
        start_offset: start,
        looped: false,
        appearance: outfit(id as usize),
        build: crate::config::REFERENCE_BUILD,
        posture: Posture::Standing,
    }
}

pub(crate) fn base(
    trajectory: Trajectory,
    frames: usize,
    people: Vec<PersonSpec>,
    seed: u64,
) -> SimConfig {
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
        geo: None,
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

/// Skin, hair, shirt, accent, pattern and hat of one validation outfit.
type Look = (
    [u8; 3],
    [u8; 3],
    [u8; 3],
    [u8; 3],
    ClothPattern,
    Option<[u8; 3]>,
);

/// The validation family's outfits: patterned shirts, hats, a wider range of skins; none
/// of them is in [`outfit`]'s palette.
fn validation_outfit(k: usize) -> Appearance {
    const LOOKS: [Look; 8] = [
        // skin, hair, shirt, accent, pattern, hat
        (
            [250, 214, 190],
            [150, 60, 30],
            [25, 35, 80],
            [235, 235, 235],
            ClothPattern::Stripes,
            None,
        ),
        (
            [92, 60, 44],
            [15, 12, 10],
            [110, 110, 115],
            [170, 30, 40],
            ClothPattern::Checks,
            Some([200, 200, 60]),
        ),
        (
            [170, 120, 85],
            [40, 30, 20],
            [20, 20, 22],
            [240, 240, 245],
            ClothPattern::OpenJacket,
            None,
        ),
        (
            [230, 190, 150],
            [200, 190, 170],
            [120, 70, 140],
            [0, 0, 0],
            ClothPattern::Plain,
            None,
        ),
        (
            [120, 80, 55],
            [25, 20, 15],
            [200, 80, 60],
            [60, 50, 40],
            ClothPattern::Stripes,
            Some([30, 60, 40]),
        ),
        (
            [240, 200, 170],
            [90, 60, 30],
            [90, 130, 60],
            [200, 180, 120],
            ClothPattern::Checks,
            None,
        ),
        (
            [200, 150, 110],
            [10, 10, 10],
            [230, 225, 200],
            [90, 70, 50],
            ClothPattern::OpenJacket,
            None,
        ),
        (
            [150, 100, 70],
            [60, 40, 30],
            [60, 160, 180],
            [0, 0, 0],
            ClothPattern::Plain,
            Some([150, 30, 30]),
        ),
    ];
    let (skin, hair, shirt, accent, pattern, hat) = LOOKS[k % LOOKS.len()];
    const TROUSERS: [[u8; 3]; 3] = [[60, 55, 50], [25, 40, 80], [150, 140, 120]];
    Appearance {
        skin,
        hair,
        shirt,
        trousers: TROUSERS[k % TROUSERS.len()],
        shoes: [60, 40, 30],
        short_sleeves: k % 3 == 2,
        pattern,
        accent,
        hat,
    }
}

/// A validation-family person: own outfit and build.
pub(crate) fn vperson(
    id: u64,
    height: f64,
    build: f64,
    speed: f64,
    path: &[[f64; 2]],
    start: f64,
) -> PersonSpec {
    PersonSpec {
        build,
        appearance: validation_outfit(id as usize),
        ..person(id, height, speed, path, start)
    }
}

/// A person standing still at `at`, facing `towards`.
pub(crate) fn still(
    id: u64,
    height: f64,
    build: f64,
    at: [f64; 2],
    towards: [f64; 2],
) -> PersonSpec {
    vperson(id, height, build, 0.0, &[at, towards], 0.0)
}

/// A person in `posture` at `at`, facing `towards` (a lying person's head points there).
pub(crate) fn posed(
    id: u64,
    height: f64,
    build: f64,
    at: [f64; 2],
    towards: [f64; 2],
    posture: Posture,
) -> PersonSpec {
    PersonSpec {
        posture,
        ..still(id, height, build, at, towards)
    }
}

pub(crate) fn block(min: [f64; 3], max: [f64; 3], kind: BlockKind) -> BlockSpec {
    BlockSpec { min, max, kind }
}

/// A coat stand at floor point (x, y): a base, a 1.8 m pole with a knob of hooks, coats
/// hanging from 0.9 to 1.6 m. Person height and shoulders-and-head shaped in depth.
pub fn coat_stand(x: f64, y: f64) -> Vec<BlockSpec> {
    vec![
        block(
            [x - 0.2, y - 0.2, 0.0],
            [x + 0.2, y + 0.2, 0.04],
            BlockKind::Metal,
        ),
        block(
            [x - 0.025, y - 0.025, 0.0],
            [x + 0.025, y + 0.025, 1.72],
            BlockKind::Wood,
        ),
        block(
            [x - 0.07, y - 0.07, 1.66],
            [x + 0.07, y + 0.07, 1.8],
            BlockKind::Wood,
        ),
        block(
            [x - 0.22, y - 0.12, 0.9],
            [x + 0.22, y + 0.12, 1.6],
            BlockKind::Coat,
        ),
    ]
}

/// A chair at (x, y) with its back on the +x side.
pub fn chair(x: f64, y: f64) -> Vec<BlockSpec> {
    let mut v = vec![
        block(
            [x - 0.22, y - 0.22, 0.42],
            [x + 0.22, y + 0.22, 0.47],
            BlockKind::Fabric,
        ),
        block(
            [x + 0.18, y - 0.22, 0.47],
            [x + 0.23, y + 0.22, 0.95],
            BlockKind::Fabric,
        ),
    ];
    for (dx, dy) in [(-0.2, -0.2), (-0.2, 0.17), (0.17, -0.2), (0.17, 0.17)] {
        v.push(block(
            [x + dx, y + dy, 0.0],
            [x + dx + 0.03, y + dy + 0.03, 0.42],
            BlockKind::Metal,
        ));
    }
    v
}

/// A floor lamp at (x, y): a pole and a shade from 1.5 to 1.75 m.
pub fn floor_lamp(x: f64, y: f64) -> Vec<BlockSpec> {
    vec![
        block(
            [x - 0.15, y - 0.15, 0.0],
            [x + 0.15, y + 0.15, 0.03],
            BlockKind::Metal,
        ),
        block(
            [x - 0.015, y - 0.015, 0.0],
            [x + 0.015, y + 0.015, 1.55],
            BlockKind::Metal,
        ),
        block(
            [x - 0.17, y - 0.17, 1.5],
            [x + 0.17, y + 0.17, 1.75],
            BlockKind::Shade,
        ),
    ]
}

/// A room unlike the tuned presets' office: other size, textures and lights, no default
/// furniture (the caller adds its own).
pub(crate) fn validation_room(size: [f64; 3], seed: u64, blocks: Vec<BlockSpec>) -> RoomSpec {
    RoomSpec {
        size,
        texture_seed: seed,
        ambient: 0.3,
        lights: vec![
            Light {
                position: [-1.0, 1.5, size[2] - 0.1],
                intensity: 0.5,
            },
            Light {
                position: [1.8, -1.2, size[2] - 0.1],
                intensity: 0.3,
            },
            Light {
                position: [3.0, 2.0, size[2] - 0.1],
                intensity: 0.25,
            },
        ],
        furniture: false,
        blocks,
    }
}

impl SimConfig {
    /// Validation family (never tuned on), sequence 1: a drone arcs around a 7 x 6 x 2.6 m
    /// room, rolling and bobbing, while three people in patterned clothes and different
    /// builds cross and a fourth stands still; a coat stand, a floor lamp, chairs, shelves and
    /// a table stand around (300 frames).
    pub fn validation_arc() -> Self {
        let mut blocks = coat_stand(2.2, 1.6);
        blocks.extend(floor_lamp(2.0, -0.6));
        blocks.extend(chair(-0.2, 1.7));
        blocks.extend(chair(0.4, 2.1));
        blocks.push(block(
            [3.1, -0.5, 0.0],
            [3.5, 0.7, 1.9],
            BlockKind::Bookshelf,
        ));
        blocks.push(block(
            [-1.5, 2.6, 0.0],
            [-0.7, 3.0, 1.75],
            BlockKind::Bookshelf,
        ));
        blocks.push(block([1.0, 2.1, 0.72], [2.0, 2.7, 0.76], BlockKind::Wood));
        for (lx, ly) in [(1.0, 2.1), (1.95, 2.1), (1.0, 2.65), (1.95, 2.65)] {
            blocks.push(block(
                [lx, ly, 0.0],
                [lx + 0.05, ly + 0.05, 0.72],
                BlockKind::Wood,
            ));
        }
        let people = vec![
            vperson(1, 1.68, 1.2, 1.0, &[[-1.0, 2.2], [2.4, -2.2]], 0.5),
            vperson(2, 1.85, 0.9, 1.2, &[[2.8, 0.8], [-1.6, 0.9]], 1.0),
            still(3, 1.60, 1.1, [0.8, 1.4], [-1.0, 0.0]),
            vperson(
                4,
                1.75,
                1.0,
                0.9,
                &[[3.0, -2.4], [0.6, -0.8], [-1.2, 2.4]],
                0.0,
            ),
        ];
        let traj = Trajectory::Arc {
            look_at: [0.5, 0.3, 1.0],
            radius: 2.8,
            from_deg: 190.0,
            to_deg: 250.0,
            height: 1.6,
            bob: 0.12,
            roll_deg: 7.0,
            roll_period_s: 3.7,
        };
        let mut cfg = base(traj, 300, people, 11);
        cfg.room = validation_room([7.0, 6.0, 2.6], 23, blocks);
        cfg
    }

    /// Validation family (never tuned on), sequence 2: people standing close in a 9 x 7 x 3 m
    /// hall (a pair side by side 0.35 m apart, a group of three), two walkers passing, a
    /// tilted camera arcing slowly around them; coat stand, lamp, chairs, shelves (300 frames).
    pub fn validation_group() -> Self {
        let mut blocks = coat_stand(1.0, 2.2);
        blocks.extend(floor_lamp(3.3, -1.8));
        blocks.extend(chair(2.0, -1.6));
        blocks.extend(chair(2.5, -2.3));
        blocks.push(block(
            [4.1, -0.8, 0.0],
            [4.5, 0.6, 2.0],
            BlockKind::Bookshelf,
        ));
        blocks.push(block([3.6, 1.8, 0.0], [4.0, 2.8, 1.8], BlockKind::Metal));
        let people = vec![
            still(1, 1.76, 1.0, [1.2, -0.6], [0.0, -0.6]),
            still(2, 1.69, 1.15, [1.2, -0.25], [0.0, -0.25]),
            still(3, 1.72, 1.0, [2.2, 0.9], [2.5, 1.0]),
            still(4, 1.64, 0.9, [2.55, 1.3], [2.4, 0.9]),
            still(5, 1.86, 1.2, [2.65, 0.75], [2.3, 1.0]),
            vperson(6, 1.78, 1.0, 1.1, &[[0.0, 2.8], [0.0, -3.0]], 0.0),
            vperson(7, 1.58, 1.25, 0.8, &[[3.6, -2.5], [3.4, 3.0]], 1.5),
        ];
        let traj = Trajectory::Arc {
            look_at: [1.0, 0.0, 1.1],
            radius: 3.6,
            from_deg: 160.0,
            to_deg: 215.0,
            height: 1.35,
            bob: 0.05,
            roll_deg: 4.0,
            roll_period_s: 5.0,
        };
        let mut cfg = base(traj, 300, people, 12);
        cfg.room = validation_room([9.0, 7.0, 3.0], 41, blocks);
        cfg
    }

    /// SLAM hold-out (never tuned on, also not diagnosed on): a drone flies a tilted lap
    /// around an 8 x 6.5 x 2.8 m room of its own textures, looking half outwards and half
    /// along its path, with two people walking across its view, one walking the other way
    /// round and one standing; shelves, a coat stand, a lamp and chairs (450 frames).
    pub fn slam_holdout() -> Self {
        let mut blocks = coat_stand(-2.6, 2.3);
        blocks.extend(floor_lamp(2.9, 2.4));
        blocks.extend(chair(1.9, -2.3));
        blocks.extend(chair(-1.2, -2.5));
        blocks.push(block(
            [3.5, -1.2, 0.0],
            [3.9, 0.4, 1.9],
            BlockKind::Bookshelf,
        ));
        blocks.push(block([-3.9, -0.6, 0.0], [-3.5, 0.9, 1.6], BlockKind::Metal));
        let mut rounder = vperson(
            3,
            1.70,
            1.05,
            0.9,
            &[[-2.8, 2.0], [2.8, 2.0], [2.8, -2.0], [-2.8, -2.0]],
            0.0,
        );
        rounder.looped = true;
        let people = vec![
            vperson(1, 1.82, 1.1, 1.1, &[[-3.0, 0.8], [3.0, -0.4]], 1.0),
            vperson(2, 1.62, 0.9, 1.0, &[[1.0, 2.9], [-0.5, -2.9]], 4.0),
            rounder,
            still(4, 1.74, 1.0, [-1.8, -1.6], [0.0, 0.0]),
        ];
        let traj = Trajectory::Loop {
            center: [0.2, -0.1, 1.5],
            radius: [1.5, 1.1],
            pitch_deg: -18.0,
            bob: 0.1,
            heading_offset_deg: 35.0,
        };
        let mut cfg = base(traj, 450, people, 13);
        cfg.room = validation_room([8.0, 6.5, 2.8], 97, blocks);
        cfg
    }

    /// The validation family: sequences for scoring only, never for tuning.
    pub fn validation_family() -> Vec<(&'static str, Self)> {
        vec![
            ("validation_arc", Self::validation_arc()),
            ("validation_group", Self::validation_group()),
        ]
    }

    /// Test scene: two people standing side by side, heads `separation` metres apart, 3 m in
    /// front of a static camera (60 frames; only the sensor noise changes).
    pub fn close_pair(separation: f64) -> Self {
        let h = separation / 2.0;
        let people = vec![
            still(1, 1.76, 1.0, [0.0, -h], [-1.0, -h]),
            still(2, 1.70, 1.0, [0.0, h], [-1.0, h]),
        ];
        let traj = Trajectory::Static {
            position: [-3.0, 0.0, 1.5],
            look_at: [0.0, 0.0, 1.0],
        };
        let mut cfg = base(traj, 60, people, 21);
        cfg.room = validation_room([8.0, 6.0, 2.8], 31, Vec::new());
        cfg
    }

    /// Test scene: a group of three standing close (two side by side 0.7 m apart, a taller
    /// one behind between them), static camera 3 m away (60 frames).
    pub fn group_of_three() -> Self {
        let people = vec![
            still(1, 1.72, 1.0, [0.0, -0.35], [-1.0, -0.35]),
            still(2, 1.68, 1.0, [0.0, 0.35], [-1.0, 0.35]),
            still(3, 1.86, 1.0, [0.45, 0.0], [-1.0, 0.0]),
        ];
        let traj = Trajectory::Static {
            position: [-3.0, 0.0, 1.5],
            look_at: [0.0, 0.0, 1.0],
        };
        let mut cfg = base(traj, 60, people, 22);
        cfg.room = validation_room([8.0, 6.0, 2.8], 32, Vec::new());
        cfg
    }

    /// Test scene: casualties seen from above: a standing, a sitting and a lying person (their
    /// heading world +x) in an empty 7 m tall hall, a static camera 6 m up looking straight
    /// down (30 frames; only the sensor noise changes). Low enough for the depth range (8 m)
    /// to reach the floor.
    pub fn postures_from_above() -> Self {
        let people = vec![
            posed(1, 1.76, 1.0, [-1.0, 1.0], [0.0, 1.0], Posture::Standing),
            posed(2, 1.70, 1.1, [-1.4, -1.2], [0.0, -1.2], Posture::Sitting),
            posed(3, 1.80, 1.0, [1.3, 0.4], [2.3, 0.4], Posture::Lying),
        ];
        let traj = Trajectory::Static {
            position: [0.0, 0.0, 6.0],
            look_at: [0.0, 0.0, 0.0],
        };
        let mut cfg = base(traj, 30, people, 24);
        cfg.room = validation_room([12.0, 10.0, 7.0], 34, Vec::new());
        cfg
    }

    /// Test scene: a coat stand in the open, one person walking past it, a slowly arcing
    /// camera (100 frames).
    pub fn coat_stand_scene() -> Self {
        let mut blocks = coat_stand(1.0, 0.6);
        blocks.extend(chair(1.4, -1.2));
        let people = vec![vperson(1, 1.74, 1.0, 0.9, &[[0.2, -2.5], [0.2, 2.5]], 0.5)];
        let traj = Trajectory::Arc {
            look_at: [1.0, 0.0, 1.0],
            radius: 3.4,
            from_deg: 165.0,
            to_deg: 200.0,
            height: 1.5,
            bob: 0.05,
            roll_deg: 3.0,
            roll_period_s: 4.0,
        };
        let mut cfg = base(traj, 100, people, 23);
        cfg.room = validation_room([8.0, 6.0, 2.8], 33, blocks);
        cfg
    }
}
