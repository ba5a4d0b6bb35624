//! The ray caster: one ray per pixel against the room, furniture (culled by screen
//! rectangles) and people (culled by screen rectangles and bounding spheres).

use crate::config::SimConfig;
use crate::geometry::V3;
use crate::noise::{measure_depth, NoiseRng};
use crate::person::Body;
use crate::scene::{Scene, Surface};
use gs_core::{Intrinsics, Pose};
use nalgebra::{Matrix3, Point3};

/// Per-person pixel counts of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PersonStats {
    /// Pixels where this person is the nearest surface.
    pub visible_px: usize,
    /// Pixels the person covers alone, also beyond the image border.
    pub total_px: usize,
    /// Extent of the covered pixels (may lie outside the image).
    pub min_u: i64,
    /// Extent, right (inclusive).
    pub max_u: i64,
    /// Extent, top.
    pub min_v: i64,
    /// Extent, bottom (inclusive).
    pub max_v: i64,
}

impl PersonStats {
    fn new() -> Self {
        Self {
            visible_px: 0,
            total_px: 0,
            min_u: i64::MAX,
            max_u: i64::MIN,
            min_v: i64::MAX,
            max_v: i64::MIN,
        }
    }

    fn cover(&mut self, u: i64, v: i64) {
        self.total_px += 1;
        self.min_u = self.min_u.min(u);
        self.max_u = self.max_u.max(u);
        self.min_v = self.min_v.min(v);
        self.max_v = self.max_v.max(v);
    }
}

/// The rendered buffers of one frame.
#[derive(Debug, Clone)]
pub struct RenderOut {
    /// RGB8, row-major.
    pub color: Vec<u8>,
    /// Raw depth, row-major, 0 = missing.
    pub depth: Vec<u16>,
    /// One entry per body, in order.
    pub stats: Vec<PersonStats>,
}

/// Pixel rectangle `[u0, u1) x [v0, v1)`.
#[derive(Debug, Clone, Copy)]
struct Rect {
    u0: i64,
    u1: i64,
    v0: i64,
    v1: i64,
    /// The object straddles the camera plane: the rectangle is the whole image.
    straddles: bool,
}

impl Rect {
    fn contains(&self, u: i64, v: i64) -> bool {
        u >= self.u0 && u < self.u1 && v >= self.v0 && v < self.v1
    }
}

/// Points closer than this to the camera plane make projection unreliable, metres.
const NEAR: f64 = 0.05;
/// Safety margin around projected rectangles (distortion, rounding), pixels.
const RECT_MARGIN: i64 = 3;

/// Screen rectangle of the convex hull of `corners`; `None` when all are behind the camera.
fn screen_rect(k: &Intrinsics, pose: &Pose, corners: &[V3]) -> Option<Rect> {
    let (w, h) = (k.width as i64, k.height as i64);
    let (mut u0, mut u1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let mut behind = 0;
    for c in corners {
        let pc = pose.inverse_transform_point(&Point3::from(*c));
        if pc.z < NEAR {
            behind += 1;
            continue;
        }
        let Some(px) = k.project(&pc) else {
            behind += 1;
            continue;
        };
        u0 = u0.min(px.x);
        u1 = u1.max(px.x);
        v0 = v0.min(px.y);
        v1 = v1.max(px.y);
    }
    if behind == corners.len() {
        return None;
    }
    if behind > 0 {
        return Some(Rect {
            u0: 0,
            u1: w,
            v0: 0,
            v1: h,
            straddles: true,
        });
    }
    let r = Rect {
        u0: u0.floor() as i64 - RECT_MARGIN,
        u1: u1.ceil() as i64 + RECT_MARGIN,
        v0: v0.floor() as i64 - RECT_MARGIN,
        v1: v1.ceil() as i64 + RECT_MARGIN,
        straddles: false,
    };
    (r.u1 > -w && r.u0 < 2 * w && r.v1 > -h && r.v0 < 2 * h).then_some(r)
}

fn box_corners(min: &V3, max: &V3) -> [V3; 8] {
    let mut out = [V3::zeros(); 8];
    for (k, c) in out.iter_mut().enumerate() {
        *c = V3::new(
            if k & 1 == 0 { min.x } else { max.x },
            if k & 2 == 0 { min.y } else { max.y },
            if k & 4 == 0 { min.z } else { max.z },
        );
    }
    out
}

/// Camera-frame ray direction (z = 1) through pixel (u, v).
fn pixel_dir(k: &Intrinsics, u: f64, v: f64) -> V3 {
    let (x, y) = k.normalize(u, v);
    V3::new(x, y, 1.0)
}

enum Hit {
    Scene(Surface),
    Person(usize, usize, V3, V3),
}

/// Renders colour, depth and per-person coverage of one view.
pub fn render_view(
    cfg: &SimConfig,
    scene: &Scene,
    bodies: &[Body],
    pose: &Pose,
    index: usize,
) -> RenderOut {
    let k = &cfg.intrinsics;
    let (w, h) = (k.width as usize, k.height as usize);
    let rot: Matrix3<f64> = *pose.rotation.to_rotation_matrix().matrix();
    let o = pose.translation.vector;
    let mut rng = NoiseRng::for_frame(cfg.seed, index);
    let min_cos = cfg.noise.grazing_deg.to_radians().cos();
    let mut color = vec![0u8; w * h * 3];
    let mut depth = vec![0u16; w * h];
    let mut stats = vec![PersonStats::new(); bodies.len()];
    let body_rects: Vec<Option<Rect>> = bodies
        .iter()
        .map(|b| screen_rect(k, pose, &b.bounds_world()))
        .collect();
    let block_rects: Vec<Option<Rect>> = scene
        .blocks
        .iter()
        .map(|b| screen_rect(k, pose, &box_corners(&b.min, &b.max)))
        .collect();
    let mut row_bodies = Vec::with_capacity(bodies.len());
    let mut row_blocks = Vec::with_capacity(block_rects.len());
    for v in 0..h {
        let vi = v as i64;
        row_bodies.clear();
        row_bodies.extend(
            (0..bodies.len()).filter(|&i| body_rects[i].is_some_and(|r| vi >= r.v0 && vi < r.v1)),
        );
        row_blocks.clear();
        row_blocks.extend(
            (0..block_rects.len())
                .filter(|&i| block_rects[i].is_some_and(|r| vi >= r.v0 && vi < r.v1)),
        );
        for u in 0..w {
            let ui = u as i64;
            let d = rot * pixel_dir(k, u as f64, v as f64);
            let (mut t, surf) = scene.room_hit(&o, &d);
            let mut hit = Hit::Scene(surf);
            for &bi in &row_blocks {
                if block_rects[bi].is_some_and(|r| r.contains(ui, vi)) {
                    if let Some((tb, s)) = scene.block_hit(bi, &o, &d) {
                        if tb < t {
                            t = tb;
                            hit = Hit::Scene(s);
                        }
                    }
                }
            }
            for &pi in &row_bodies {
                if body_rects[pi].is_some_and(|r| r.contains(ui, vi)) {
                    if let Some((tp, part, pl, nl)) = bodies[pi].intersect(&o, &d) {
                        stats[pi].cover(ui, vi);
                        if tp < t {
                            t = tp;
                            hit = Hit::Person(pi, part, pl, nl);
                        }
                    }
                }
            }
            let p = o + d * t;
            let (rgb, n) = match hit {
                Hit::Scene(s) => (scene.shade(s, &p), scene.normal(s)),
                Hit::Person(pi, part, pl, nl) => {
                    stats[pi].visible_px += 1;
                    let b = &bodies[pi];
                    let nw = b.dir_to_world(&nl);
                    (
                        crate::texture::scale(b.albedo(part, &pl), scene.light(&p, &nw)),
                        nw,
                    )
                }
            };
            let cos_inc = n.dot(&d).abs() / d.norm();
            let i = v * w + u;
            depth[i] = measure_depth(&cfg.noise, cfg.depth_scale, t, cos_inc, min_cos, &mut rng);
            let g = if cfg.color_noise > 0.0 {
                rng.gauss4_coarse()
            } else {
                [0.0; 4]
            };
            for c in 0..3 {
                // `as u8` saturates; +0.5 rounds (cheaper than `round`).
                color[i * 3 + c] = (rgb[c] + cfg.color_noise * g[c] + 0.5).max(0.0) as u8;
            }
        }
    }
    cover_outside(k, &rot, &o, bodies, &body_rects, &mut stats);
    RenderOut {
        color,
        depth,
        stats,
    }
}

/// Counts each person's pixels beyond the image border (for visibility and the box).
fn cover_outside(
    k: &Intrinsics,
    rot: &Matrix3<f64>,
    o: &V3,
    bodies: &[Body],
    rects: &[Option<Rect>],
    stats: &mut [PersonStats],
) {
    let (w, h) = (k.width as i64, k.height as i64);
    for (pi, r) in rects.iter().enumerate() {
        let Some(r) = r else { continue };
        if r.straddles || (r.u0 >= 0 && r.v0 >= 0 && r.u1 <= w && r.v1 <= h) {
            continue;
        }
        let (u0, u1, v0, v1) = (r.u0.max(-w), r.u1.min(2 * w), r.v0.max(-h), r.v1.min(2 * h));
        for v in v0..v1 {
            for u in u0..u1 {
                if u >= 0 && u < w && v >= 0 && v < h {
                    continue;
                }
                let d = rot * pixel_dir(k, u as f64, v as f64);
                if bodies[pi].intersect(o, &d).is_some() {
                    stats[pi].cover(u, v);
                }
            }
        }
    }
}
