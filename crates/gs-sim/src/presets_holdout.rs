//! The hold-out family (written 2026-12-25, before any change it scores): the validation
//! family (`validation_arc`, `validation_group`) has been diagnosed on since session 9, so it
//! is a development set now. These sequences are for scoring only: other rooms, lights and
//! furniture (stacked boxes, a screen on a trolley, a coat stand of another shape), a third
//! palette of clothes, heights from 1.52 to 1.95 m, and camera motions neither family has (a
//! sideways dolly looking down, a hovering pan).

use crate::config::{Appearance, BlockSpec, ClothPattern, Light, PersonSpec, RoomSpec, SimConfig};
use crate::presets::{base, block, chair, coat_stand, person};
use crate::scene::BlockKind;
use crate::trajectory::Trajectory;

/// The hold-out palette: outfits neither other family uses.
fn holdout_outfit(k: usize) -> Appearance {
    type Look = (
        [u8; 3],
        [u8; 3],
        [u8; 3],
        [u8; 3],
        ClothPattern,
        Option<[u8; 3]>,
    );
    const LOOKS: [Look; 6] = [
        (
            [210, 160, 125],
            [70, 45, 25],
            [35, 35, 40],
            [180, 40, 40],
            ClothPattern::Stripes,
            None,
        ),
        (
            [110, 70, 45],
            [15, 12, 10],
            [245, 200, 60],
            [0, 0, 0],
            ClothPattern::Plain,
            Some([20, 20, 90]),
        ),
        (
            [235, 195, 165],
            [210, 180, 120],
            [100, 40, 90],
            [230, 230, 230],
            ClothPattern::Checks,
            None,
        ),
        (
            [185, 130, 95],
            [40, 30, 25],
            [70, 110, 60],
            [200, 120, 40],
            ClothPattern::OpenJacket,
            Some([160, 160, 150]),
        ),
        (
            [160, 110, 80],
            [100, 95, 90],
            [150, 170, 200],
            [0, 0, 0],
            ClothPattern::Plain,
            None,
        ),
        (
            [225, 180, 145],
            [130, 60, 30],
            [220, 90, 120],
            [40, 40, 40],
            ClothPattern::Stripes,
            None,
        ),
    ];
    let (skin, hair, shirt, accent, pattern, hat) = LOOKS[k % LOOKS.len()];
    const TROUSERS: [[u8; 3]; 3] = [[35, 50, 90], [90, 85, 70], [20, 20, 20]];
    Appearance {
        skin,
        hair,
        shirt,
        trousers: TROUSERS[(k + 1) % TROUSERS.len()],
        shoes: [200, 200, 200],
        short_sleeves: k.is_multiple_of(2),
        pattern,
        accent,
        hat,
    }
}

/// A hold-out person: own outfit and build.
fn hperson(
    id: u64,
    height: f64,
    build: f64,
    speed: f64,
    path: &[[f64; 2]],
    start: f64,
) -> PersonSpec {
    PersonSpec {
        build,
        appearance: holdout_outfit(id as usize),
        ..person(id, height, speed, path, start)
    }
}

/// A hold-out person standing still at `at`, facing `towards`.
fn hstill(id: u64, height: f64, build: f64, at: [f64; 2], towards: [f64; 2]) -> PersonSpec {
    hperson(id, height, build, 0.0, &[at, towards], 0.0)
}

/// A room of the hold-out family: its own lights (warmer ambient, two lamps).
fn holdout_room(size: [f64; 3], seed: u64, blocks: Vec<BlockSpec>) -> RoomSpec {
    RoomSpec {
        size,
        texture_seed: seed,
        ambient: 0.4,
        lights: vec![
            Light {
                position: [0.5, -1.0, size[2] - 0.1],
                intensity: 0.45,
            },
            Light {
                position: [-2.0, 1.5, size[2] - 0.1],
                intensity: 0.35,
            },
        ],
        furniture: false,
        blocks,
    }
}

/// Boxes stacked to person height at (x, y): 0.45 m wide, 1.65 m tall.
fn box_stack(x: f64, y: f64) -> Vec<BlockSpec> {
    [(0.0, 0.55), (0.55, 1.1), (1.1, 1.65)]
        .iter()
        .map(|&(z0, z1)| {
            block(
                [x - 0.22, y - 0.22, z0],
                [x + 0.22, y + 0.22, z1],
                BlockKind::Cardboard,
            )
        })
        .collect()
}

/// A screen on a trolley at (x, y): a narrow stand and a screen from 1.15 to 1.7 m.
fn screen_trolley(x: f64, y: f64) -> Vec<BlockSpec> {
    vec![
        block(
            [x - 0.3, y - 0.3, 0.0],
            [x + 0.3, y + 0.3, 0.1],
            BlockKind::Metal,
        ),
        block(
            [x - 0.04, y - 0.04, 0.1],
            [x + 0.04, y + 0.04, 1.2],
            BlockKind::Metal,
        ),
        block(
            [x - 0.05, y - 0.4, 1.15],
            [x + 0.05, y + 0.4, 1.7],
            BlockKind::Screen,
        ),
    ]
}

impl SimConfig {
    /// Hold-out family (scoring only), sequence 1: a drone slides 3 m sideways at 1.9 m,
    /// looking down into a 10 x 5 x 2.8 m room where two people walk towards and away from
    /// it, one crosses, a pair stands 0.45 m apart and one waits by stacked boxes; a screen on
    /// a trolley, a coat stand, chairs and a shelf stand around (300 frames).
    pub fn holdout_dolly() -> Self {
        let mut blocks = box_stack(2.6, -1.6);
        blocks.extend(screen_trolley(3.2, 1.2));
        blocks.extend(coat_stand(1.2, 2.0));
        blocks.extend(chair(0.3, -2.0));
        blocks.push(block(
            [4.5, -1.0, 0.0],
            [4.9, 1.0, 2.1],
            BlockKind::Bookshelf,
        ));
        let people = vec![
            hperson(1, 1.95, 1.1, 0.9, &[[4.0, -0.6], [-1.5, -0.3]], 0.0),
            hperson(2, 1.52, 0.9, 1.1, &[[-1.0, 0.6], [4.0, 0.4]], 1.0),
            hperson(3, 1.72, 1.2, 1.3, &[[2.0, -2.3], [2.4, 2.3]], 3.0),
            hstill(4, 1.80, 1.0, [2.4, -0.9], [0.0, -0.9]),
            hstill(5, 1.62, 0.95, [2.4, -0.45], [0.0, -0.45]),
            hstill(6, 1.70, 1.05, [2.9, -1.9], [0.0, -1.0]),
        ];
        let traj = Trajectory::Dolly {
            from: [-2.8, -1.5, 1.9],
            to: [-2.6, 1.5, 1.9],
            look_at: [2.0, 0.0, 0.9],
        };
        let mut cfg = base(traj, 300, people, 21);
        cfg.room = holdout_room([10.0, 5.0, 2.8], 61, blocks);
        cfg
    }

    /// Hold-out family (scoring only), sequence 2: a drone hovers at 2.1 m in an 8 x 8 x 3.2 m
    /// hall, panning 25 degrees each way over a loose group of four standing 0.4-0.6 m apart
    /// while two people weave past them and a third walks a loop; boxes, a trolley screen,
    /// chairs (300 frames).
    pub fn holdout_pan() -> Self {
        let mut blocks = box_stack(-0.8, 2.4);
        blocks.extend(screen_trolley(3.0, -2.2));
        blocks.extend(chair(2.8, 2.0));
        blocks.extend(chair(3.3, 2.5));
        blocks.push(block([3.6, -0.9, 0.0], [3.95, 0.9, 1.85], BlockKind::Metal));
        let mut looper = hperson(
            9,
            1.66,
            1.0,
            0.8,
            &[[0.2, -2.6], [2.8, -1.2], [2.8, 1.2], [0.2, 2.2]],
            0.0,
        );
        looper.looped = true;
        let people = vec![
            hstill(1, 1.74, 1.0, [1.8, -0.7], [0.0, 0.0]),
            hstill(2, 1.58, 0.9, [1.85, -0.2], [0.0, 0.0]),
            hstill(3, 1.88, 1.15, [2.3, 0.25], [0.0, 0.0]),
            hstill(4, 1.68, 1.0, [1.75, 0.4], [0.0, 0.0]),
            hperson(
                7,
                1.77,
                1.05,
                1.2,
                &[[0.6, 3.0], [1.2, 0.0], [0.6, -3.0]],
                0.5,
            ),
            hperson(
                8,
                1.60,
                0.95,
                1.0,
                &[[3.2, -3.0], [2.9, 0.0], [3.3, 3.0]],
                2.5,
            ),
            looper,
        ];
        let traj = Trajectory::Pan {
            position: [-1.6, 0.0, 2.1],
            look_at: [2.0, 0.0, 0.8],
            amplitude_deg: 25.0,
            period_s: 8.0,
        };
        let mut cfg = base(traj, 300, people, 22);
        cfg.room = holdout_room([8.0, 8.0, 3.2], 83, blocks);
        cfg
    }

    /// The hold-out family: sequences for scoring only (see the module's note).
    pub fn holdout_family() -> Vec<(&'static str, Self)> {
        vec![
            ("holdout_dolly", Self::holdout_dolly()),
            ("holdout_pan", Self::holdout_pan()),
        ]
    }
}
