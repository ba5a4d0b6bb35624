//! Articulated walking people: a head, neck, torso, pelvis, arms and legs of spheres,
//! ellipsoids and capsules, posed by a walking cycle along a floor path.
//!
//! Body frame: origin on the floor between the feet, x forward (walking direction), y left, z up.

use crate::config::{Appearance, ClothPattern, PersonSpec};
use crate::geometry::{capsule, capsule_normal, ellipsoid, ellipsoid_normal, sphere, V3};
use crate::texture::{fast_floor, frac, scale, Rgb};
use std::f64::consts::TAU;

/// Reference body height the proportions are given for, metres.
const REF_HEIGHT: f64 = 1.75;
/// One gait cycle (two steps) per this many body heights walked.
const STRIDE_PER_HEIGHT: f64 = 0.8;
/// Leg swing amplitude, radians.
const LEG_SWING: f64 = 0.38;
/// Arm swing amplitude, radians.
const ARM_SWING: f64 = 0.35;
/// Pitch of striped shirts, metres.
const STRIPE: f64 = 0.07;
/// Side of a shirt check, metres.
const CHECK: f64 = 0.09;
/// Half width of an open jacket's front, metres.
const JACKET_OPENING: f64 = 0.06;
/// A cap covers the head above this normalised height (0 = the head's equator).
const HAT_RIM: f64 = 0.3;

/// Material of a body part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BodyMat {
    /// Head: face, hair and features decided on the sphere.
    Head,
    /// Bare skin (neck, hands, forearms with short sleeves).
    Skin,
    /// Shirt.
    Shirt,
    /// Trousers.
    Trousers,
    /// Shoes.
    Shoes,
}

/// A primitive in body coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Sphere centre, radius.
    Sphere(V3, f64),
    /// Axis-aligned ellipsoid centre and semi-axes.
    Ellipsoid(V3, V3),
    /// Capsule end points and radius.
    Capsule(V3, V3, f64),
}

/// A body part: a shape and its material.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    /// Geometry.
    pub shape: Shape,
    /// Look.
    pub mat: BodyMat,
}

/// A person posed at one instant.
#[derive(Debug, Clone)]
pub struct Body {
    /// Ground-truth id.
    pub id: u64,
    /// Floor point under the body, world.
    pub origin: V3,
    /// Heading cosine and sine (body x in world).
    cos: f64,
    sin: f64,
    /// Height, metres.
    pub height: f64,
    /// Parts in body coordinates.
    pub parts: Vec<Part>,
    /// Bounding sphere (body coordinates) of all parts.
    bound_c: V3,
    bound_r: f64,
    /// Head, trunk-and-arms, legs: bounding sphere and range of `parts` (sorted by group).
    groups: Vec<(V3, f64, std::ops::Range<usize>)>,
    build: f64,
    head_c: V3,
    head_r: V3,
    look: Appearance,
}

fn polyline_length(pts: &[[f64; 2]], closed: bool) -> f64 {
    let mut n = pts.len();
    if !closed {
        n = n.saturating_sub(1);
    }
    (0..n)
        .map(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt()
        })
        .sum()
}

/// Position and heading at arc length `s` along the polyline (`s` within [0, length]).
fn along(pts: &[[f64; 2]], closed: bool, mut s: f64) -> ([f64; 2], [f64; 2]) {
    let n = if closed { pts.len() } else { pts.len() - 1 };
    let mut last = ([pts[0][0], pts[0][1]], [1.0, 0.0]);
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = (dx * dx + dy * dy).sqrt();
        if len < 1e-12 {
            continue;
        }
        let dir = [dx / len, dy / len];
        if s <= len || i + 1 == n {
            let k = s.min(len) / len;
            return ([a[0] + dx * k, a[1] + dy * k], dir);
        }
        s -= len;
        last = (b, dir);
    }
    last
}

/// Where a person stands at time `t`: floor position, heading and distance walked.
pub fn walk(spec: &PersonSpec, t: f64) -> ([f64; 2], [f64; 2], f64) {
    let pts = &spec.waypoints;
    let walked = spec.start_offset + spec.speed * t;
    let len = polyline_length(pts, spec.looped);
    if pts.len() < 2 || len < 1e-9 {
        return (pts[0], [1.0, 0.0], 0.0);
    }
    if spec.looped {
        let (p, d) = along(pts, true, walked.rem_euclid(len));
        return (p, d, walked);
    }
    // Back and forth: the second half of each period walks the path reversed.
    let s = walked.rem_euclid(2.0 * len);
    if s <= len {
        let (p, d) = along(pts, false, s);
        (p, d, walked)
    } else {
        let (p, d) = along(pts, false, 2.0 * len - s);
        (p, [-d[0], -d[1]], walked)
    }
}

/// Bounding sphere of one part.
fn part_bound(p: &Part) -> (V3, f64) {
    match &p.shape {
        Shape::Sphere(c, r) => (*c, *r),
        Shape::Ellipsoid(c, r) => (*c, r.max()),
        Shape::Capsule(a, b, r) => ((a + b) / 2.0, (b - a).norm() / 2.0 + r),
    }
}

/// Height fractions splitting parts into head, trunk-and-arms and legs groups.
const GROUP_SPLITS: [f64; 2] = [0.78, 0.45];

/// Sorts `parts` into groups by height and returns each group's bounding sphere and range.
fn group_parts(parts: &mut [Part], height: f64) -> Vec<(V3, f64, std::ops::Range<usize>)> {
    let key = |p: &Part| {
        let z = part_bound(p).0.z / height;
        GROUP_SPLITS.iter().filter(|&&s| z < s).count()
    };
    parts.sort_by_key(key);
    let mut out = Vec::new();
    let mut start = 0;
    while start < parts.len() {
        let g = key(&parts[start]);
        let end = start + parts[start..].iter().take_while(|p| key(p) == g).count();
        let bounds: Vec<(V3, f64)> = parts[start..end].iter().map(part_bound).collect();
        let c = bounds.iter().map(|b| b.0).sum::<V3>() / bounds.len() as f64;
        let r = bounds
            .iter()
            .map(|b| (b.0 - c).norm() + b.1)
            .fold(0.0, f64::max);
        out.push((c, r, start..end));
        start = end;
    }
    out
}

/// True when the ray (t > 0) passes through the sphere.
fn crosses_sphere(o: &V3, d: &V3, c: &V3, r: f64) -> bool {
    let oc = o - c;
    let (a, b, cc) = (d.dot(d), oc.dot(d), oc.dot(&oc) - r * r);
    // Inside, or the sphere is ahead and the line meets it.
    cc < 0.0 || (b < 0.0 && b * b - a * cc >= 0.0)
}

fn rgb(c: [u8; 3]) -> Rgb {
    [c[0] as f64, c[1] as f64, c[2] as f64]
}

impl Body {
    /// Poses `spec` at time `t` seconds.
    pub fn at(spec: &PersonSpec, t: f64) -> Self {
        let (pos, dir, walked) = walk(spec, t);
        let h = spec.height;
        let w = h / REF_HEIGHT;
        // Widths of the trunk, hips and limbs follow the build; the head keeps the height's
        // proportions. A non-finite or non-positive build falls back to the reference.
        let build = if spec.build.is_finite() && spec.build > 0.0 {
            spec.build
        } else {
            crate::config::REFERENCE_BUILD
        };
        let wb = w * build;
        let phase = if spec.speed > 0.0 && spec.waypoints.len() > 1 {
            TAU * walked / (STRIDE_PER_HEIGHT * h)
        } else {
            0.0
        };
        let mut parts = Vec::with_capacity(16);
        let mut add = |shape, mat| parts.push(Part { shape, mat });
        let head_r = V3::new(0.1, 0.082, 0.115) * w;
        let head_c = V3::new(0.0, 0.0, h - head_r.z);
        add(Shape::Ellipsoid(head_c, head_r), BodyMat::Head);
        let shoulder_z = 0.815 * h;
        add(
            Shape::Capsule(
                V3::new(0.0, 0.0, shoulder_z - 0.03),
                V3::new(0.0, 0.0, head_c.z - 0.06 * w),
                0.05 * w,
            ),
            BodyMat::Skin,
        );
        add(
            Shape::Ellipsoid(
                V3::new(0.0, 0.0, 0.665 * h),
                V3::new(0.115 * wb, 0.18 * wb, 0.17 * h),
            ),
            BodyMat::Shirt,
        );
        add(
            Shape::Capsule(
                V3::new(0.0, -0.15 * wb, shoulder_z - 0.035 * w),
                V3::new(0.0, 0.15 * wb, shoulder_z - 0.035 * w),
                0.065 * wb,
            ),
            BodyMat::Shirt,
        );
        let hip_z = 0.5 * h;
        add(
            Shape::Ellipsoid(
                V3::new(0.0, 0.0, hip_z + 0.03 * h),
                V3::new(0.11 * wb, 0.165 * wb, 0.075 * h),
            ),
            BodyMat::Trousers,
        );
        let (thigh, shin) = (0.245 * h, 0.215 * h);
        for side in [-1.0, 1.0] {
            // Left leg (side +1) swings with the phase, the right one against it.
            let swing = side * phase.sin();
            let a = LEG_SWING * swing;
            // The knee bends while the leg swings forward.
            let bend = 0.45 * (0.5 + 0.5 * (side * phase + 1.2).cos()).powi(2);
            let hip = V3::new(0.0, side * 0.085 * wb, hip_z);
            let knee = hip + V3::new(a.sin(), 0.0, -a.cos()) * thigh;
            let ankle = knee + V3::new((a - bend).sin(), 0.0, -(a - bend).cos()) * shin;
            add(Shape::Capsule(hip, knee, 0.075 * wb), BodyMat::Trousers);
            add(Shape::Capsule(knee, ankle, 0.055 * w), BodyMat::Trousers);
            let toe = ankle + V3::new(0.14 * w, 0.0, -0.015 * w);
            add(Shape::Capsule(ankle, toe, 0.042 * w), BodyMat::Shoes);
            let arm = -ARM_SWING * swing;
            let shoulder = V3::new(0.0, side * 0.2 * wb, shoulder_z - 0.05 * w);
            let out = 0.1;
            let elbow =
                shoulder + V3::new(arm.sin(), side * out, -arm.cos()).normalize() * (0.17 * h);
            let fa = arm + 0.25 + 0.15 * (-swing).max(0.0);
            let wrist =
                elbow + V3::new(fa.sin(), side * out * 0.5, -fa.cos()).normalize() * (0.15 * h);
            add(Shape::Capsule(shoulder, elbow, 0.047 * wb), BodyMat::Shirt);
            let fore = if spec.appearance.short_sleeves {
                BodyMat::Skin
            } else {
                BodyMat::Shirt
            };
            add(Shape::Capsule(elbow, wrist, 0.04 * w), fore);
            add(
                Shape::Sphere(wrist + V3::new(0.0, 0.0, -0.04 * w), 0.045 * w),
                BodyMat::Skin,
            );
        }
        let groups = group_parts(&mut parts, h);
        Self {
            id: spec.id,
            origin: V3::new(pos[0], pos[1], 0.0),
            cos: dir[0],
            sin: dir[1],
            height: h,
            parts,
            bound_c: V3::new(0.0, 0.0, h / 2.0),
            bound_r: h / 2.0 + 0.12 * wb.max(w),
            groups,
            build,
            head_c,
            head_r,
            look: spec.appearance.clone(),
        }
    }

    /// Body to world for a point.
    pub fn to_world(&self, p: &V3) -> V3 {
        self.origin + self.dir_to_world(p)
    }

    /// Body to world for a direction.
    pub fn dir_to_world(&self, v: &V3) -> V3 {
        V3::new(
            self.cos * v.x - self.sin * v.y,
            self.sin * v.x + self.cos * v.y,
            v.z,
        )
    }

    fn dir_to_local(&self, v: &V3) -> V3 {
        V3::new(
            self.cos * v.x + self.sin * v.y,
            -self.sin * v.x + self.cos * v.y,
            v.z,
        )
    }

    /// Centre of the head, world.
    pub fn head_world(&self) -> V3 {
        self.to_world(&self.head_c)
    }

    /// Corners of a box around the body (world), for screen-space culling.
    pub fn bounds_world(&self) -> [V3; 8] {
        let r = 0.5 * self.height / REF_HEIGHT * self.build.max(1.0);
        let top = self.height + 0.02;
        let mut out = [V3::zeros(); 8];
        for (k, c) in out.iter_mut().enumerate() {
            let local = V3::new(
                if k & 1 == 0 { -r } else { r },
                if k & 2 == 0 { -r } else { r },
                if k & 4 == 0 { 0.0 } else { top },
            );
            *c = self.to_world(&local);
        }
        out
    }

    /// Nearest hit of a world ray: parameter, part index, body-frame point and normal.
    pub fn intersect(&self, o: &V3, d: &V3) -> Option<(f64, usize, V3, V3)> {
        let ol = self.dir_to_local(&(o - self.origin));
        let dl = self.dir_to_local(d);
        sphere(&ol, &dl, &self.bound_c, self.bound_r)?;
        let mut best: Option<(f64, usize)> = None;
        let candidates = self
            .groups
            .iter()
            .filter(|(c, r, _)| crosses_sphere(&ol, &dl, c, *r))
            .flat_map(|(_, _, range)| range.clone());
        for i in candidates {
            let part = &self.parts[i];
            let t = match &part.shape {
                Shape::Sphere(c, r) => sphere(&ol, &dl, c, *r),
                Shape::Ellipsoid(c, r) => ellipsoid(&ol, &dl, c, r),
                Shape::Capsule(a, b, r) => capsule(&ol, &dl, a, b, *r),
            };
            if let Some(t) = t {
                if best.is_none_or(|(bt, _)| t < bt) {
                    best = Some((t, i));
                }
            }
        }
        let (t, i) = best?;
        let p = ol + dl * t;
        let n = match &self.parts[i].shape {
            Shape::Sphere(c, r) => (p - c) / *r,
            Shape::Ellipsoid(c, r) => ellipsoid_normal(&p, c, r),
            Shape::Capsule(a, b, r) => capsule_normal(&p, a, b, *r),
        };
        Some((t, i, p, n))
    }

    /// Unshaded colour of part `i` at body-frame point `p`.
    pub fn albedo(&self, i: usize, p: &V3) -> Rgb {
        match self.parts[i].mat {
            BodyMat::Head => self.head_albedo(p),
            BodyMat::Skin => rgb(self.look.skin),
            BodyMat::Shirt => {
                // Soft vertical folds so the shirt is not a flat blob.
                let fold = 0.93 + 0.07 * (p.y * 60.0 + p.x * 40.0).sin();
                scale(self.shirt_albedo(p), fold)
            }
            BodyMat::Trousers => rgb(self.look.trousers),
            BodyMat::Shoes => rgb(self.look.shoes),
        }
    }

    /// The shirt's pattern at body point `p`.
    fn shirt_albedo(&self, p: &V3) -> Rgb {
        let (base, accent) = (rgb(self.look.shirt), rgb(self.look.accent));
        match self.look.pattern {
            ClothPattern::Plain => base,
            ClothPattern::Stripes if frac(p.z / STRIPE) < 0.5 => accent,
            ClothPattern::Checks
                if (fast_floor(p.z / CHECK) + fast_floor((p.x + p.y) / CHECK)) % 2 == 0 =>
            {
                accent
            }
            ClothPattern::OpenJacket if p.x > 0.0 && p.y.abs() < JACKET_OPENING => accent,
            _ => base,
        }
    }

    /// Face on the front, hair on top and at the back, eyes, brows and mouth.
    fn head_albedo(&self, p: &V3) -> Rgb {
        let q = (p - self.head_c).component_div(&self.head_r);
        let q = q / q.norm().max(1e-12);
        if let Some(hat) = self.look.hat {
            if q.z > HAT_RIM {
                return rgb(hat);
            }
        }
        let hair = rgb(self.look.hair);
        let skin = rgb(self.look.skin);
        if q.z > 0.45 || q.x < -0.1 || (q.z > 0.2 && q.x < 0.45) {
            return hair;
        }
        let az = q.y.atan2(q.x);
        let el = q.z.asin();
        let eye = ((az.abs() - 0.42).powi(2) + (el - 0.1).powi(2)).sqrt();
        if eye < 0.07 {
            return [35.0, 28.0, 25.0];
        }
        if eye < 0.11 && el < 0.12 {
            return [235.0, 230.0, 225.0];
        }
        if (el - 0.27).abs() < 0.035 && az.abs() > 0.22 && az.abs() < 0.6 {
            return scale(hair, 0.8);
        }
        if (el + 0.38).abs() < 0.04 && az.abs() < 0.24 {
            return [150.0, 65.0, 65.0];
        }
        // A darker nose ridge side gives the face some vertical structure.
        if el > -0.25 && el < 0.05 && az > 0.04 && az < 0.12 {
            return scale(skin, 0.82);
        }
        skin
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PersonSpec;

    #[test]
    fn walking_back_and_forth_stays_on_the_path() {
        let spec = PersonSpec {
            id: 1,
            height: 1.8,
            speed: 1.0,
            waypoints: vec![[0.0, 0.0], [4.0, 0.0]],
            start_offset: 0.0,
            looped: false,
            appearance: Appearance::default(),
            build: 1.0,
        };
        let (p, d, _) = walk(&spec, 1.0);
        assert!((p[0] - 1.0).abs() < 1e-12 && d[0] > 0.0);
        let (p, d, _) = walk(&spec, 5.0);
        assert!((p[0] - 3.0).abs() < 1e-12 && d[0] < 0.0);
        let b = Body::at(&spec, 1.0);
        let head = b.head_world();
        assert!((head.z - (1.8 - 0.115 * 1.8 / REF_HEIGHT)).abs() < 1e-9);
        // A ray from the front at head height hits the head.
        let o = V3::new(5.0, 0.0, head.z);
        let hit = b.intersect(&o, &V3::new(-1.0, 0.0, 0.0)).expect("head hit");
        assert_eq!(b.parts[hit.1].mat, BodyMat::Head);
    }
}
