//! The static room: walls, floor, ceiling, furniture, decorations, lights and their looks.

use crate::config::RoomSpec;
use crate::geometry::{aabb_enter, aabb_exit, V3};
use crate::texture::{
    fast_floor, fbm, frac, hash01, hash3, mix, palette, pattern_color, scale, Pattern, Rgb,
    PATTERNS,
};
use serde::{Deserialize, Serialize};

/// What a piece of furniture looks like.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BlockKind {
    /// Shelves full of books on the face looking into the room (-x).
    Bookshelf,
    /// Wooden cabinet with two doors on its -y face.
    Cabinet,
    /// Plain wood (table top and legs).
    Wood,
    /// Cardboard box with tape and a label.
    Cardboard,
    /// A monitor showing a picture on its -x face.
    Screen,
    /// Coats hanging on a stand: dark fabric in vertical folds of a few colours.
    Coat,
    /// Painted metal (shelf frames, poles, chair legs).
    Metal,
    /// Upholstery (chair seats and backs) with a woven texture.
    Fabric,
    /// A lamp shade: pale cloth, lit from inside.
    Shade,
}

/// An axis-aligned piece of furniture.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// Lower corner.
    pub min: V3,
    /// Upper corner.
    pub max: V3,
    /// Look.
    pub kind: BlockKind,
}

/// A picture on a wall, in wall coordinates (u along the wall, z up), metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Poster {
    u0: f64,
    u1: f64,
    z0: f64,
    z1: f64,
    pattern: Pattern,
    seed: u64,
}

/// Which surface a ray hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Surface {
    /// Wall 0: x = max, 1: x = min, 2: y = max, 3: y = min.
    Wall(usize),
    /// The floor z = 0.
    Floor,
    /// The ceiling.
    Ceiling,
    /// Face `axis`/`sign` of block `index`.
    Block(usize, usize, f64),
}

/// The room geometry with precomputed decorations.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Room lower corner.
    pub min: V3,
    /// Room upper corner.
    pub max: V3,
    /// Furniture.
    pub blocks: Vec<Block>,
    posters: [Vec<Poster>; 4],
    seed: u64,
    ambient: f64,
    lights: Vec<(V3, f64)>,
}

/// Spacing of poster slots along a wall, metres (upper row, lower row).
const POSTER_SLOT: [f64; 2] = [1.0, 0.8];
/// Chance that a slot holds a picture (upper row, lower row).
const POSTER_FILL: [f64; 2] = [0.85, 0.5];
/// Door on wall 1: u range and height, metres.
const DOOR: (f64, f64, f64) = (3.6, 4.5, 2.05);
/// Floor tile size, metres.
const TILE: f64 = 0.5;
/// Ceiling panel size, metres.
const PANEL: f64 = 0.6;
/// Half size of a ceiling lamp, metres.
const LAMP_HALF: f64 = 0.3;
/// Book slot width on the shelves, metres.
const BOOK_W: f64 = 0.032;
/// Shelf pitch, metres.
const SHELF_H: f64 = 0.4;
/// Extra light on the ceiling from bounces (it sees no lamp directly).
const CEILING_BOUNCE: f64 = 0.3;
/// Light falloff distance, metres (intensity halves at this distance).
const FALLOFF: f64 = 3.5;

const WALL_COLORS: [Rgb; 4] = [
    [222.0, 214.0, 192.0],
    [196.0, 206.0, 214.0],
    [205.0, 215.0, 190.0],
    [226.0, 205.0, 180.0],
];

fn wall_length(size: &V3, wall: usize) -> f64 {
    if wall < 2 {
        size.y
    } else {
        size.x
    }
}

fn make_posters(size: &V3, wall: usize, seed: u64) -> Vec<Poster> {
    let len = wall_length(size, wall);
    let mut out = Vec::new();
    for row in 0..2 {
        let slot_w = POSTER_SLOT[row];
        let slots = fast_floor(len / slot_w);
        for s in 0..slots {
            let h = |k: i64| hash01(wall as i64, s, k + 10 * row as i64, seed);
            if h(0) > POSTER_FILL[row] {
                continue;
            }
            // Upper row: big pictures around eye height; lower row: small ones.
            let (w, ht, zc) = if row == 0 {
                (
                    0.45 + 0.45 * h(1),
                    0.4 + 0.45 * h(2),
                    1.5 + 0.3 * (h(4) - 0.5),
                )
            } else {
                (
                    0.22 + 0.25 * h(1),
                    0.2 + 0.22 * h(2),
                    0.62 + 0.1 * (h(4) - 0.5),
                )
            };
            let uc = (s as f64 + 0.5) * slot_w + (slot_w - w - 0.1).max(0.0) * (h(3) - 0.5);
            let (u0, u1) = (uc - w / 2.0, uc + w / 2.0);
            if wall == 1 && u1 > DOOR.0 - 0.1 && u0 < DOOR.1 + 0.1 {
                continue;
            }
            let k = s + 100 * row as i64;
            out.push(Poster {
                u0,
                u1,
                z0: zc - ht / 2.0,
                z1: zc + ht / 2.0,
                pattern: PATTERNS[hash3(wall as i64, k, 5, seed) as usize % PATTERNS.len()],
                seed: hash3(wall as i64, k, 6, seed) as u64,
            });
        }
    }
    if wall == 1 {
        // A sign above the door and a notice board beside it, so the door view has texture too.
        let fixed = [
            (
                DOOR.0 + 0.15,
                DOOR.1 - 0.15,
                DOOR.2 + 0.12,
                DOOR.2 + 0.38,
                Pattern::Mondrian,
            ),
            (DOOR.1 + 0.2, DOOR.1 + 0.75, 1.0, 1.65, Pattern::Text),
            (DOOR.0 - 0.65, DOOR.0 - 0.2, 1.2, 1.55, Pattern::Dots),
        ];
        for (k, (u0, u1, z0, z1, pattern)) in fixed.into_iter().enumerate() {
            out.push(Poster {
                u0,
                u1,
                z0,
                z1,
                pattern,
                seed: seed + k as u64,
            });
        }
    }
    out
}

fn furniture(min: &V3, max: &V3) -> Vec<Block> {
    let b = |a: [f64; 3], c: [f64; 3], kind| Block {
        min: V3::new(a[0], a[1], a[2]),
        max: V3::new(c[0], c[1], c[2]),
        kind,
    };
    let (xm, ym, xn, yn) = (max.x, max.y, min.x, min.y);
    let mut v = vec![
        b(
            [xm - 0.38, ym - 5.6, 0.0],
            [xm, ym - 4.0, 2.0],
            BlockKind::Bookshelf,
        ),
        b([-2.6, ym - 0.5, 0.0], [-1.4, ym, 1.0], BlockKind::Cabinet),
        b(
            [xn + 0.1, yn + 0.1, 0.0],
            [xn + 0.7, yn + 0.7, 0.6],
            BlockKind::Cardboard,
        ),
        b(
            [xn + 0.15, yn + 0.2, 0.6],
            [xn + 0.6, yn + 0.6, 0.95],
            BlockKind::Cardboard,
        ),
        // Table against the far wall with a monitor on it.
        b(
            [xm - 0.8, -0.45, 0.72],
            [xm - 0.1, 0.45, 0.76],
            BlockKind::Wood,
        ),
        b(
            [xm - 0.35, -0.3, 0.76],
            [xm - 0.3, 0.3, 1.12],
            BlockKind::Screen,
        ),
    ];
    for (lx, ly) in [
        (xm - 0.75, -0.4),
        (xm - 0.2, -0.4),
        (xm - 0.75, 0.35),
        (xm - 0.2, 0.35),
    ] {
        v.push(b(
            [lx, ly, 0.0],
            [lx + 0.05, ly + 0.05, 0.72],
            BlockKind::Wood,
        ));
    }
    v
}

impl Scene {
    /// Builds the room of `spec`.
    pub fn new(spec: &RoomSpec) -> Self {
        let size = V3::new(spec.size[0], spec.size[1], spec.size[2]);
        let min = V3::new(-size.x / 2.0, -size.y / 2.0, 0.0);
        let max = V3::new(size.x / 2.0, size.y / 2.0, size.z);
        let seed = spec.texture_seed;
        let posters = [0, 1, 2, 3].map(|w| make_posters(&size, w, seed));
        let mut blocks = if spec.furniture {
            furniture(&min, &max)
        } else {
            Vec::new()
        };
        blocks.extend(spec.blocks.iter().map(|b| Block {
            min: V3::new(b.min[0], b.min[1], b.min[2]),
            max: V3::new(b.max[0], b.max[1], b.max[2]),
            kind: b.kind,
        }));
        let lights = spec
            .lights
            .iter()
            .map(|l| {
                (
                    V3::new(l.position[0], l.position[1], l.position[2]),
                    l.intensity,
                )
            })
            .collect();
        Self {
            min,
            max,
            blocks,
            posters,
            seed,
            ambient: spec.ambient,
            lights,
        }
    }

    /// Where a ray from inside the room leaves it: parameter and surface.
    pub fn room_hit(&self, o: &V3, d: &V3) -> (f64, Surface) {
        let (t, axis, sign) = aabb_exit(o, d, &self.min, &self.max);
        let s = match (axis, sign > 0.0) {
            (0, true) => Surface::Wall(0),
            (0, false) => Surface::Wall(1),
            (1, true) => Surface::Wall(2),
            (1, false) => Surface::Wall(3),
            (_, true) => Surface::Ceiling,
            (_, false) => Surface::Floor,
        };
        (t, s)
    }

    /// Entry into block `i`, if the ray hits it.
    pub fn block_hit(&self, i: usize, o: &V3, d: &V3) -> Option<(f64, Surface)> {
        let b = &self.blocks[i];
        aabb_enter(o, d, &b.min, &b.max).map(|(t, axis, sign)| (t, Surface::Block(i, axis, sign)))
    }

    /// Surface normal facing into the room / out of the block.
    pub fn normal(&self, s: Surface) -> V3 {
        match s {
            Surface::Wall(0) => -V3::x(),
            Surface::Wall(1) => V3::x(),
            Surface::Wall(2) => -V3::y(),
            Surface::Wall(_) => V3::y(),
            Surface::Floor => V3::z(),
            Surface::Ceiling => -V3::z(),
            Surface::Block(_, axis, sign) => {
                let mut n = V3::zeros();
                n[axis] = sign;
                n
            }
        }
    }

    /// Lambert light factor at `p` with normal `n` (ambient + lamps, no shadows).
    pub fn light(&self, p: &V3, n: &V3) -> f64 {
        let mut k = self.ambient;
        for (lp, intensity) in &self.lights {
            let l = lp - p;
            let dist2 = l.norm_squared();
            let cos = n.dot(&l) / dist2.sqrt();
            if cos > 0.0 {
                k += intensity * cos * 2.0 / (1.0 + dist2 / (FALLOFF * FALLOFF));
            }
        }
        k
    }

    /// Final colour of surface `s` at world point `p` (shaded, 0..255 unclamped).
    pub fn shade(&self, s: Surface, p: &V3) -> Rgb {
        let n = self.normal(s);
        match s {
            Surface::Ceiling if self.in_lamp(p) => [255.0, 250.0, 236.0],
            // Lamps hang just below the ceiling; light bounced off the floor and walls lights it.
            Surface::Ceiling => scale(self.albedo(s, p), self.light(p, &n) + CEILING_BOUNCE),
            _ => scale(self.albedo(s, p), self.light(p, &n)),
        }
    }

    fn in_lamp(&self, p: &V3) -> bool {
        self.lights
            .iter()
            .any(|(l, _)| (p.x - l.x).abs() < LAMP_HALF && (p.y - l.y).abs() < LAMP_HALF)
    }

    fn albedo(&self, s: Surface, p: &V3) -> Rgb {
        match s {
            Surface::Wall(w) => {
                let u = match w {
                    0 => p.y - self.min.y,
                    1 => self.max.y - p.y,
                    2 => self.max.x - p.x,
                    _ => p.x - self.min.x,
                };
                self.wall(w, u, p.z)
            }
            Surface::Floor => self.floor(p.x, p.y),
            Surface::Ceiling => {
                let (fx, fy) = (frac(p.x / PANEL), frac(p.y / PANEL));
                let line = fx < 0.03 || fy < 0.03;
                if line {
                    [150.0, 150.0, 150.0]
                } else {
                    scale(
                        [228.0, 228.0, 222.0],
                        0.9 + 0.1 * fbm(p.x * 6.0, p.y * 6.0, self.seed, 2),
                    )
                }
            }
            Surface::Block(i, axis, sign) => self.block(i, axis, sign, p),
        }
    }

    fn wall(&self, w: usize, u: f64, z: f64) -> Rgb {
        const BASEBOARD: f64 = 0.09;
        if z < BASEBOARD {
            return [90.0, 65.0, 45.0];
        }
        if w == 1 && u > DOOR.0 && u < DOOR.1 && z < DOOR.2 {
            return door(u - DOOR.0, z, self.seed);
        }
        for p in &self.posters[w] {
            if u >= p.u0 && u < p.u1 && z >= p.z0 && z < p.z1 {
                const FRAME: f64 = 0.025;
                let (x, y) = (u - p.u0, p.z1 - z);
                let (pw, ph) = (p.u1 - p.u0, p.z1 - p.z0);
                if x < FRAME || y < FRAME || x > pw - FRAME || y > ph - FRAME {
                    return [35.0, 30.0, 28.0];
                }
                return pattern_color(p.pattern, x - FRAME, y - FRAME, pw, ph, p.seed);
            }
        }
        let n = fbm(
            u * 3.0,
            z * 3.0,
            self.seed + w as u64,
            crate::texture::FBM_OCTAVES,
        );
        let fine = fbm(u * 25.0, z * 25.0, self.seed + 11, 1);
        scale(WALL_COLORS[w], 0.6 + 0.42 * n + 0.16 * fine)
    }

    fn floor(&self, x: f64, y: f64) -> Rgb {
        const RUG: (f64, f64, f64, f64) = (-1.8, 1.2, -1.2, 1.2);
        if x > RUG.0 && x < RUG.1 && y > RUG.2 && y < RUG.3 {
            let edge = (x - RUG.0).min(RUG.1 - x).min(y - RUG.2).min(RUG.3 - y);
            let n = fbm(x * 8.0, y * 8.0, self.seed + 21, 2);
            if edge > 0.1 && edge < 0.22 {
                let diamond = (frac(x * 8.0) - 0.5).abs() + (frac(y * 8.0) - 0.5).abs();
                return if diamond < 0.3 {
                    [40.0, 50.0, 110.0]
                } else {
                    [215.0, 185.0, 125.0]
                };
            }
            return scale([150.0, 42.0, 40.0], 0.75 + 0.4 * n);
        }
        let (fx, fy) = (frac(x / TILE), frac(y / TILE));
        if fx < 0.025 || fy < 0.025 {
            return [80.0, 76.0, 72.0];
        }
        let (i, j) = (fast_floor(x / TILE), fast_floor(y / TILE));
        let base = if (i + j) % 2 == 0 {
            [205.0, 196.0, 176.0]
        } else {
            [150.0, 140.0, 126.0]
        };
        let var = 0.9 + 0.2 * hash01(i, j, 3, self.seed);
        let speck = fbm(x * 14.0, y * 14.0, self.seed + 5, 2);
        scale(base, var * (0.8 + 0.3 * speck))
    }

    fn block(&self, i: usize, axis: usize, sign: f64, p: &V3) -> Rgb {
        let b = &self.blocks[i];
        let l = p - b.min;
        let ext = b.max - b.min;
        let wood = |a: f64, c: f64| {
            let g = fbm(a * 3.0, c * 45.0, self.seed + 31, 2);
            mix([160.0, 110.0, 65.0], [105.0, 68.0, 40.0], g)
        };
        match b.kind {
            BlockKind::Bookshelf if axis == 0 && sign < 0.0 => books(l.y, l.z, ext.y, i as u64),
            BlockKind::Cabinet if axis == 1 && sign < 0.0 => {
                let gap = (l.x - ext.x / 2.0).abs() < 0.006 || l.z < 0.05 || l.z > ext.z - 0.03;
                let handle = (l.x - ext.x / 2.0).abs() < 0.06
                    && (l.x - ext.x / 2.0).abs() > 0.03
                    && (l.z - 0.75).abs() < 0.06;
                if gap {
                    [50.0, 35.0, 25.0]
                } else if handle {
                    [200.0, 200.0, 205.0]
                } else {
                    wood(l.z, l.x)
                }
            }
            BlockKind::Cardboard => {
                let (a, c) = if axis == 2 {
                    (l.x, l.y)
                } else {
                    (l.x + l.y, l.z)
                };
                if axis == 2 && (l.y - ext.y / 2.0).abs() < 0.03 {
                    return [200.0, 190.0, 160.0];
                }
                if axis != 2 && (c - 0.2).abs() < 0.06 && (a - 0.3).abs() < 0.12 {
                    return pattern_color(Pattern::Text, a - 0.18, c - 0.14, 0.24, 0.12, i as u64);
                }
                scale(
                    [185.0, 145.0, 95.0],
                    0.85 + 0.2 * fbm(a * 10.0, c * 10.0, self.seed, 2),
                )
            }
            BlockKind::Screen if axis == 0 && sign < 0.0 => {
                const BEZEL: f64 = 0.02;
                if l.y < BEZEL || l.y > ext.y - BEZEL || l.z < BEZEL + 0.04 || l.z > ext.z - BEZEL {
                    [25.0, 25.0, 28.0]
                } else {
                    let c = pattern_color(Pattern::Mondrian, l.y, ext.z - l.z, ext.y, ext.z, 99);
                    // Emissive-looking: brighter than its shading would give.
                    scale(c, 1.3)
                }
            }
            BlockKind::Screen => [30.0, 30.0, 32.0],
            BlockKind::Coat => {
                // Several coats side by side: a colour per 0.15 m, folds along z.
                const COATS: [Rgb; 4] = [
                    [55.0, 50.0, 48.0],
                    [95.0, 70.0, 45.0],
                    [35.0, 45.0, 75.0],
                    [110.0, 30.0, 35.0],
                ];
                let a = if axis == 0 { l.y } else { l.x };
                let c = COATS[(fast_floor(a / 0.15).rem_euclid(4)) as usize];
                let fold = 0.85 + 0.15 * (a * 55.0).sin() * fbm(a * 4.0, l.z * 2.0, self.seed, 1);
                scale(c, fold)
            }
            BlockKind::Metal => scale(
                [70.0, 74.0, 80.0],
                0.9 + 0.2 * fbm(l.x * 20.0 + l.y * 20.0, l.z * 20.0, self.seed + 51, 1),
            ),
            BlockKind::Fabric => {
                let (a, c) = if axis == 2 {
                    (l.x, l.y)
                } else {
                    (l.x + l.y, l.z)
                };
                let weave = if (fast_floor(a / 0.01) + fast_floor(c / 0.01)) % 2 == 0 {
                    1.0
                } else {
                    0.85
                };
                scale([60.0, 95.0, 85.0], weave)
            }
            BlockKind::Shade => scale([235.0, 220.0, 180.0], 1.2),
            _ => wood(l.x + l.y, l.z),
        }
    }
}

fn door(x: f64, z: f64, seed: u64) -> Rgb {
    const FRAME: f64 = 0.05;
    let w = DOOR.1 - DOOR.0;
    if x < FRAME || x > w - FRAME || z > DOOR.2 - FRAME {
        return [235.0, 235.0, 230.0];
    }
    if (x - (w - 0.15)).abs() < 0.05 && (z - 1.0).abs() < 0.02 {
        return [210.0, 200.0, 120.0];
    }
    // Two recessed panels.
    let inset = (x - 0.15).min(w - 0.15 - x);
    let panel = inset > 0.0 && ((z > 0.2 && z < 0.9) || (z > 1.1 && z < 1.85));
    let g = fbm(x * 3.0, z * 30.0, seed + 41, 2);
    let base = mix([120.0, 75.0, 45.0], [90.0, 55.0, 32.0], g);
    if panel {
        scale(base, 0.8)
    } else {
        base
    }
}

fn books(y: f64, z: f64, width: f64, seed: u64) -> Rgb {
    const SIDE: f64 = 0.03;
    const BOARD: f64 = 0.03;
    let shelf_z = SHELF_H * frac(z / SHELF_H);
    if y < SIDE || y > width - SIDE || shelf_z < BOARD {
        return [125.0, 85.0, 50.0];
    }
    let shelf = fast_floor(z / SHELF_H);
    let slot = ((y - SIDE) / BOOK_W).floor() as i64;
    let h = |k: i64| hash01(slot, shelf, k, seed);
    let book_h = 0.2 + 0.16 * h(0);
    if h(1) < 0.08 || shelf_z - BOARD > book_h {
        return [45.0, 32.0, 25.0];
    }
    let c = palette(hash3(slot, shelf, 2, seed));
    let band = ((shelf_z - BOARD) - book_h * 0.8).abs() < 0.012;
    let edge = ((y - SIDE) / BOOK_W).fract() < 0.08;
    if edge {
        scale(c, 0.5)
    } else if band {
        [225.0, 205.0, 120.0]
    } else {
        c
    }
}
