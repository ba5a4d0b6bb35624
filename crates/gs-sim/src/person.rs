//! Articulated people: a head, neck, torso, pelvis, arms and legs of spheres, ellipsoids and
//! capsules, posed by a walking cycle along a floor path, or sitting or lying (posture.rs).
//!
//! Body frame: origin on the floor between the feet, x forward (walking direction), y left, z up.
//! The standing frame is the body frame of the standing pose; faces, hair and shirt patterns
//! are defined there, so they stay on the body whatever its posture.

use crate::config::{Appearance, ClothPattern, PersonSpec, Posture};
use crate::geometry::{capsule, capsule_normal, ellipsoid, ellipsoid_normal, sphere, V3};
use crate::posture::{self, Placement, SIT_GROUP_SPLITS};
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
/// Height of the hip joints and of the shoulders, fractions of the body height.
pub(crate) const HIP: f64 = 0.5;
const SHOULDER: f64 = 0.815;
/// Pelvis centre above the hip joints and its half height, fractions of the body height.
pub(crate) const PELVIS_RISE: f64 = 0.03;
pub(crate) const PELVIS_HALF: f64 = 0.075;
/// Thigh, shin, upper arm and forearm lengths, fractions of the body height.
pub(crate) const THIGH: f64 = 0.245;
pub(crate) const SHIN: f64 = 0.215;
pub(crate) const UPPER_ARM: f64 = 0.17;
pub(crate) const FOREARM: f64 = 0.15;
/// Hip joints off the middle (times the build's scale) and thigh radius (build's scale).
const HIP_Y: f64 = 0.085;
pub(crate) const THIGH_R: f64 = 0.075;
/// Shin radius (height's scale).
pub(crate) const SHIN_R: f64 = 0.055;
/// Shoulder joints off the middle (build's scale) and below the shoulder line (height's).
const SHOULDER_Y: f64 = 0.2;
const SHOULDER_JOINT_DROP: f64 = 0.05;
/// Toe relative to the ankle (forward, up) and the shoe's radius, height's scale.
pub(crate) const FOOT: [f64; 2] = [0.14, -0.015];
const FOOT_R: f64 = 0.042;
/// Hand centre below the wrist and the hand's radius, height's scale.
pub(crate) const HAND_DROP: f64 = 0.04;
pub(crate) const HAND_R: f64 = 0.045;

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
    /// Floor point of the body frame's origin, world (between the feet of a standing person,
    /// under the pelvis of a sitting one, under the middle of a lying one).
    pub origin: V3,
    /// Standing, sitting or lying.
    pub posture: Posture,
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
    /// Box around the body (body coordinates), for screen-space culling.
    box_min: V3,
    box_max: V3,
    /// Centre of the body on the ground, body coordinates.
    ground_c: V3,
    /// Standing frame to body frame.
    place: Placement,
    /// Head centre (body coordinates) and semi-axes (standing frame).
    head_c: V3,
    head_r: V3,
    look: Appearance,
}

/// Sizes of one body, metres: its height, the height's scale (lengths, the head) and the
/// build's scale (widths of the trunk, hips and limbs).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Dims {
    /// Body height.
    pub(crate) h: f64,
    /// Height relative to the reference proportions.
    pub(crate) w: f64,
    /// `w` times the build.
    pub(crate) wb: f64,
}

impl Dims {
    /// Hip joint of the leg on `side` (+1 left, -1 right), standing frame.
    pub(crate) fn hip(&self, side: f64) -> V3 {
        V3::new(0.0, side * HIP_Y * self.wb, HIP * self.h)
    }

    /// Shoulder joint on `side`, standing frame.
    pub(crate) fn shoulder(&self, side: f64) -> V3 {
        V3::new(
            0.0,
            side * SHOULDER_Y * self.wb,
            SHOULDER * self.h - SHOULDER_JOINT_DROP * self.w,
        )
    }
}

/// Joints of one leg.
pub(crate) struct Leg {
    pub(crate) hip: V3,
    pub(crate) knee: V3,
    pub(crate) ankle: V3,
    pub(crate) toe: V3,
}

/// Joints of one arm.
pub(crate) struct Arm {
    pub(crate) shoulder: V3,
    pub(crate) elbow: V3,
    pub(crate) wrist: V3,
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

/// Group of a part whose centre is at height fraction `z`, given descending `splits`.
fn split_key(splits: &[f64], z: f64) -> usize {
    splits.iter().filter(|&&s| z < s).count()
}

/// Sorts `parts` into groups (`group` of each part's centre) and returns each group's
/// bounding sphere and range.
fn group_parts(
    parts: &mut [Part],
    group: impl Fn(&V3) -> usize,
) -> Vec<(V3, f64, std::ops::Range<usize>)> {
    let key = |p: &Part| group(&part_bound(p).0);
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

/// Leg and arm on `side` (+1 left) of a standing person at gait `phase` (0: standing still).
fn walking_limbs(d: &Dims, side: f64, phase: f64) -> (Leg, Arm) {
    let (h, w) = (d.h, d.w);
    // Left leg (side +1) swings with the phase, the right one against it.
    let swing = side * phase.sin();
    let a = LEG_SWING * swing;
    // The knee bends while the leg swings forward.
    let bend = 0.45 * (0.5 + 0.5 * (side * phase + 1.2).cos()).powi(2);
    let hip = d.hip(side);
    let knee = hip + V3::new(a.sin(), 0.0, -a.cos()) * (THIGH * h);
    let ankle = knee + V3::new((a - bend).sin(), 0.0, -(a - bend).cos()) * (SHIN * h);
    let toe = ankle + V3::new(FOOT[0] * w, 0.0, FOOT[1] * w);
    let arm = -ARM_SWING * swing;
    let shoulder = d.shoulder(side);
    let out = 0.1;
    let elbow = shoulder + V3::new(arm.sin(), side * out, -arm.cos()).normalize() * (UPPER_ARM * h);
    let fa = arm + 0.25 + 0.15 * (-swing).max(0.0);
    let wrist = elbow + V3::new(fa.sin(), side * out * 0.5, -fa.cos()).normalize() * (FOREARM * h);
    (
        Leg {
            hip,
            knee,
            ankle,
            toe,
        },
        Arm {
            shoulder,
            elbow,
            wrist,
        },
    )
}

/// Thigh, shin and shoe of `leg`.
fn push_leg(parts: &mut Vec<Part>, leg: &Leg, d: &Dims) {
    let mut add = |shape, mat| parts.push(Part { shape, mat });
    add(
        Shape::Capsule(leg.hip, leg.knee, THIGH_R * d.wb),
        BodyMat::Trousers,
    );
    add(
        Shape::Capsule(leg.knee, leg.ankle, SHIN_R * d.w),
        BodyMat::Trousers,
    );
    add(
        Shape::Capsule(leg.ankle, leg.toe, FOOT_R * d.w),
        BodyMat::Shoes,
    );
}

/// Upper arm, forearm (of material `fore`) and hand of `arm`.
fn push_arm(parts: &mut Vec<Part>, arm: &Arm, d: &Dims, fore: BodyMat) {
    let mut add = |shape, mat| parts.push(Part { shape, mat });
    add(
        Shape::Capsule(arm.shoulder, arm.elbow, 0.047 * d.wb),
        BodyMat::Shirt,
    );
    add(Shape::Capsule(arm.elbow, arm.wrist, 0.04 * d.w), fore);
    add(
        Shape::Sphere(
            arm.wrist + V3::new(0.0, 0.0, -HAND_DROP * d.w),
            HAND_R * d.w,
        ),
        BodyMat::Skin,
    );
}

impl Body {
    /// Poses `spec` at time `t` seconds; only a standing person walks.
    pub fn at(spec: &PersonSpec, t: f64) -> Self {
        let standing = spec.posture == Posture::Standing;
        let (pos, dir, walked) = if standing {
            walk(spec, t)
        } else {
            posture::resting(spec)
        };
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
        let d = Dims { h, w, wb };
        let phase = if standing && spec.speed > 0.0 && spec.waypoints.len() > 1 {
            TAU * walked / (STRIDE_PER_HEIGHT * h)
        } else {
            0.0
        };
        // Built in the standing frame, then placed for the posture.
        let mut parts = Vec::with_capacity(16);
        let mut add = |shape, mat| parts.push(Part { shape, mat });
        let head_r = V3::new(0.1, 0.082, 0.115) * w;
        let head_c = V3::new(0.0, 0.0, h - head_r.z);
        add(Shape::Ellipsoid(head_c, head_r), BodyMat::Head);
        let shoulder_z = SHOULDER * h;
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
        let hip_z = HIP * h;
        add(
            Shape::Ellipsoid(
                V3::new(0.0, 0.0, hip_z + PELVIS_RISE * h),
                V3::new(0.11 * wb, 0.165 * wb, PELVIS_HALF * h),
            ),
            BodyMat::Trousers,
        );
        let fore = if spec.appearance.short_sleeves {
            BodyMat::Skin
        } else {
            BodyMat::Shirt
        };
        for side in [-1.0, 1.0] {
            let (leg, arm) = if spec.posture == Posture::Sitting {
                posture::sitting_limbs(&d, side)
            } else {
                walking_limbs(&d, side, phase)
            };
            push_leg(&mut parts, &leg, &d);
            push_arm(&mut parts, &arm, &d, fore);
        }
        let place = Placement::new(spec.posture, &parts, &d);
        for p in &mut parts {
            p.shape = place.shape(&p.shape);
        }
        let groups = match spec.posture {
            // On the ground: by height above it (the standing splits would put the legs with
            // the trunk).
            Posture::Sitting => group_parts(&mut parts, |c| split_key(&SIT_GROUP_SPLITS, c.z / h)),
            // Standing and lying: by height in the standing frame (a lying person's head, trunk
            // and legs stay apart).
            _ => group_parts(&mut parts, |c| {
                split_key(&GROUP_SPLITS, place.standing_point(c).z / h)
            }),
        };
        let (box_min, box_max, bound_c, bound_r, ground_c) = if standing {
            let r = 0.5 * h / REF_HEIGHT * build.max(1.0);
            (
                V3::new(-r, -r, 0.0),
                V3::new(r, r, h + 0.02),
                V3::new(0.0, 0.0, h / 2.0),
                h / 2.0 + 0.12 * wb.max(w),
                V3::zeros(),
            )
        } else {
            let (lo, hi) = posture::extent(&parts);
            let c = (lo + hi) / 2.0;
            (lo, hi, c, (hi - lo).norm() / 2.0, V3::new(c.x, c.y, 0.0))
        };
        Self {
            id: spec.id,
            origin: V3::new(pos[0], pos[1], 0.0),
            posture: spec.posture,
            cos: dir[0],
            sin: dir[1],
            height: h,
            parts,
            bound_c,
            bound_r,
            groups,
            box_min,
            box_max,
            ground_c,
            place,
            head_c: place.body_point(&head_c),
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

    /// The unit direction the face looks to, world: the heading for a standing or sitting
    /// person (heads are level), straight up for a person lying on their back.
    pub fn face_world(&self) -> V3 {
        match self.posture {
            Posture::Lying => V3::new(0.0, 0.0, 1.0),
            _ => V3::new(self.cos, self.sin, 0.0),
        }
    }

    /// Centre of the head, world.
    pub fn head_world(&self) -> V3 {
        self.to_world(&self.head_c)
    }

    /// The body's centre on the ground, world: the floor point under a standing person,
    /// the middle of the footprint of a sitting or lying one.
    pub fn ground_world(&self) -> V3 {
        self.to_world(&self.ground_c)
    }

    /// Corners of a box around the body (world), for screen-space culling.
    pub fn bounds_world(&self) -> [V3; 8] {
        let (lo, hi) = (&self.box_min, &self.box_max);
        let mut out = [V3::zeros(); 8];
        for (k, c) in out.iter_mut().enumerate() {
            let local = V3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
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
        // Faces and patterns are drawn on the standing body (a lying person's face looks up).
        let p = &self.place.standing_point(p);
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

    /// The shirt's pattern at standing-frame point `p`.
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

    /// Face on the front, hair on top and at the back, eyes, brows and mouth (`p` in the
    /// standing frame).
    fn head_albedo(&self, p: &V3) -> Rgb {
        let q = (p - self.place.standing_point(&self.head_c)).component_div(&self.head_r);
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
            posture: Posture::Standing,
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
