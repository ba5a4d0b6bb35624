//! Sitting and lying people, as SAR casualties are found.
//!
//! Both are built in the standing frame and then placed by a fixed rigid map
//! ([`Placement`]). A sitting person gets their own legs (stretched forward on the ground) and
//! arms (hands on the ground beside the hips), and the whole body is lowered until the pelvis
//! sits on the ground. A lying person is the standing pose turned onto its back along the
//! heading, head forward (body +x), face up: the turn only permutes axes, so axis-aligned
//! ellipsoids stay axis-aligned.

use crate::config::{PersonSpec, Posture};
use crate::geometry::V3;
use crate::person::{
    Arm, Dims, Leg, Part, Shape, FOOT, FOREARM, HAND_DROP, HAND_R, HIP, PELVIS_HALF, PELVIS_RISE,
    SHIN, SHIN_R, THIGH, THIGH_R, UPPER_ARM,
};

/// How far a sitting person's pelvis flattens into the ground, fraction of the height (it
/// puts the top of the head at about 0.52 of the height).
const SIT_SINK: f64 = 0.02;
/// A sitting person's hands rest this far behind the hip joints, height's scale.
const SIT_HAND_BACK: f64 = 0.1;
/// A sitting person's hands rest this far outside the shoulder joints, height's scale.
const SIT_HAND_OUT: f64 = 0.06;
/// Height fractions splitting a sitting person's parts into head, trunk-and-upper-arms and
/// on-the-ground (legs, forearms, hands) groups.
pub(crate) const SIT_GROUP_SPLITS: [f64; 2] = [0.33, 0.12];

/// The rigid map from the standing frame to a posture's body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Placement {
    /// Standing: the frames agree.
    Upright,
    /// Sitting: lowered by this many metres.
    Lowered(f64),
    /// Lying on the back: standing (x, y, z) goes to (z - along, -y, x + lift), a proper
    /// rotation (det +1) putting the head forward and the face up; `along` centres the body
    /// on the origin, `lift` puts its lowest surface on the ground.
    Supine {
        /// Standing height of the body's middle, metres.
        along: f64,
        /// Depth of the body behind the standing frame's origin, metres.
        lift: f64,
    },
}

impl Placement {
    /// The placement of `posture` for `parts` built in the standing frame.
    pub(crate) fn new(posture: Posture, parts: &[Part], d: &Dims) -> Self {
        match posture {
            Posture::Standing => Placement::Upright,
            Posture::Sitting => Placement::Lowered(sit_drop(d)),
            Posture::Lying => {
                let (lo, hi) = extent(parts);
                Placement::Supine {
                    along: (lo.z + hi.z) / 2.0,
                    lift: -lo.x,
                }
            }
        }
    }

    /// Standing frame to body frame for a point.
    pub(crate) fn body_point(&self, p: &V3) -> V3 {
        match *self {
            Placement::Upright => *p,
            Placement::Lowered(drop) => V3::new(p.x, p.y, p.z - drop),
            Placement::Supine { along, lift } => V3::new(p.z - along, -p.y, p.x + lift),
        }
    }

    /// Body frame to standing frame for a point (the inverse of [`Placement::body_point`]).
    pub(crate) fn standing_point(&self, p: &V3) -> V3 {
        match *self {
            Placement::Upright => *p,
            Placement::Lowered(drop) => V3::new(p.x, p.y, p.z + drop),
            Placement::Supine { along, lift } => V3::new(p.z - lift, -p.y, p.x + along),
        }
    }

    /// A shape in the standing frame, placed in the body frame.
    pub(crate) fn shape(&self, s: &Shape) -> Shape {
        match s {
            Shape::Sphere(c, r) => Shape::Sphere(self.body_point(c), *r),
            Shape::Ellipsoid(c, r) => {
                // The turn maps standing x to body z and z to x.
                let r = match self {
                    Placement::Supine { .. } => V3::new(r.z, r.y, r.x),
                    _ => *r,
                };
                Shape::Ellipsoid(self.body_point(c), r)
            }
            Shape::Capsule(a, b, r) => Shape::Capsule(self.body_point(a), self.body_point(b), *r),
        }
    }
}

/// How far a sitting person is lowered: the pelvis's bottom (standing) goes to the ground.
fn sit_drop(d: &Dims) -> f64 {
    (HIP + PELVIS_RISE - PELVIS_HALF + SIT_SINK) * d.h
}

/// Where a sitting or lying person stays: the first waypoint, facing the second (world +x
/// without one).
pub(crate) fn resting(spec: &PersonSpec) -> ([f64; 2], [f64; 2], f64) {
    let at = spec.waypoints.first().copied().unwrap_or_default();
    let dir = spec
        .waypoints
        .get(1)
        .map(|to| [to[0] - at[0], to[1] - at[1]])
        .and_then(|[dx, dy]| {
            let len = (dx * dx + dy * dy).sqrt();
            (len > 1e-12).then(|| [dx / len, dy / len])
        })
        .unwrap_or([1.0, 0.0]);
    (at, dir, 0.0)
}

/// Leg and arm on `side` (+1 left) of a sitting person, in the standing frame (the ground is
/// at `sit_drop` there): the leg stretched forward on the ground, toes up; the hand on the
/// ground beside the hip, the elbow bent back and out.
pub(crate) fn sitting_limbs(d: &Dims, side: f64) -> (Leg, Arm) {
    let ground = sit_drop(d);
    let hip = d.hip(side);
    let knee = reach_forward(&hip, THIGH * d.h, ground + THIGH_R * d.wb);
    let ankle = reach_forward(&knee, SHIN * d.h, ground + SHIN_R * d.w);
    // The standing foot turned a quarter up.
    let toe = ankle + V3::new(-FOOT[1] * d.w, 0.0, FOOT[0] * d.w);
    let shoulder = d.shoulder(side);
    let hand = V3::new(
        -SIT_HAND_BACK * d.w,
        shoulder.y + side * SIT_HAND_OUT * d.w,
        ground + HAND_R * d.w,
    );
    let wrist = hand + V3::new(0.0, 0.0, HAND_DROP * d.w);
    let elbow = elbow(
        &shoulder,
        &wrist,
        UPPER_ARM * d.h,
        FOREARM * d.h,
        &V3::new(-1.0, side, 0.0),
    );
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

/// The point `len` from `from` straight forward (+x) at height `z` (as close as it reaches).
fn reach_forward(from: &V3, len: f64, z: f64) -> V3 {
    let dz = (z - from.z).clamp(-len, len);
    from + V3::new((len * len - dz * dz).sqrt(), 0.0, dz)
}

/// The elbow of an arm from `shoulder` to `wrist` with bones `upper` and `fore`, bent towards
/// `hint`; straight towards the wrist when it is out of reach.
fn elbow(shoulder: &V3, wrist: &V3, upper: f64, fore: f64, hint: &V3) -> V3 {
    let to = wrist - shoulder;
    let dist = to.norm();
    let Some(u) = to.try_normalize(1e-12) else {
        return shoulder + V3::new(0.0, 0.0, -upper);
    };
    if dist >= upper + fore {
        return shoulder + u * upper;
    }
    // Law of cosines: the elbow's distance along the shoulder-wrist line and off it.
    let along = (upper * upper - fore * fore + dist * dist) / (2.0 * dist);
    let off = (upper * upper - along * along).max(0.0).sqrt();
    let perp = (hint - u * u.dot(hint))
        .try_normalize(1e-12)
        .unwrap_or_else(V3::zeros);
    shoulder + u * along + perp * off
}

/// Axis-aligned box around one part.
fn part_extent(p: &Part) -> (V3, V3) {
    match &p.shape {
        Shape::Sphere(c, r) => (c - V3::repeat(*r), c + V3::repeat(*r)),
        Shape::Ellipsoid(c, r) => (c - r, c + r),
        Shape::Capsule(a, b, r) => (a.inf(b) - V3::repeat(*r), a.sup(b) + V3::repeat(*r)),
    }
}

/// Axis-aligned box around all `parts` (lower and upper corner).
pub(crate) fn extent(parts: &[Part]) -> (V3, V3) {
    parts.iter().map(part_extent).fold(
        (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), (a, b)| (lo.inf(&a), hi.sup(&b)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Appearance;
    use crate::person::{Body, BodyMat};
    use crate::texture::Rgb;

    const HEIGHT: f64 = 1.75;
    /// Rays are cast straight down from this height, metres.
    const ABOVE: f64 = 20.0;

    fn spec(posture: Posture, at: [f64; 2], towards: [f64; 2]) -> PersonSpec {
        PersonSpec {
            id: 1,
            height: HEIGHT,
            // A walking speed a sitting or lying person must ignore.
            speed: 1.2,
            waypoints: vec![at, towards],
            start_offset: 0.0,
            looped: false,
            appearance: Appearance::default(),
            build: 1.0,
            posture,
        }
    }

    /// Height, material and colour of the body straight down from `ABOVE` at world (x, y).
    fn from_above(b: &Body, p: &V3) -> Option<(f64, BodyMat, Rgb)> {
        let o = V3::new(p.x, p.y, ABOVE);
        let (t, i, pl, _) = b.intersect(&o, &V3::new(0.0, 0.0, -1.0))?;
        Some((ABOVE - t, b.parts[i].mat, b.albedo(i, &pl)))
    }

    fn rgb(c: [u8; 3]) -> Rgb {
        c.map(f64::from)
    }

    #[test]
    fn a_lying_person_lies_along_the_heading_face_up() {
        let (at, towards) = ([1.0, -2.0], [2.0, 0.0]);
        let b = Body::at(&spec(Posture::Lying, at, towards), 3.0);
        let o = V3::new(at[0], at[1], 0.0);
        let dir = V3::new(1.0, 2.0, 0.0).normalize();
        let left = V3::new(-dir.y, dir.x, 0.0);
        assert_eq!(b.origin, o, "a lying person does not walk");
        let head = b.head_world();
        assert!(head.z < 0.35, "head {head:?}");
        let head_along = (head - o).dot(&dir);
        assert!(
            head_along > 0.35 * HEIGHT,
            "head towards the heading: {head_along}"
        );
        assert!((head - o).dot(&left).abs() < 1e-9);
        // Scan the body from above on a 1 cm grid: its extent along and across the heading.
        let (mut lo, mut hi, mut width, mut top) = (f64::MAX, f64::MIN, 0.0_f64, 0.0_f64);
        for i in -120..=120 {
            for j in -40..=40 {
                let (a, c) = (f64::from(i) * 0.01, f64::from(j) * 0.01);
                if let Some((z, ..)) = from_above(&b, &(o + dir * a + left * c)) {
                    lo = lo.min(a);
                    hi = hi.max(a);
                    width = width.max(c.abs());
                    top = top.max(z);
                }
            }
        }
        let span = hi - lo;
        assert!(
            span > 0.92 * HEIGHT && span < 1.08 * HEIGHT,
            "span {span} along the heading"
        );
        assert!(width < 0.4 && top < 0.3, "width {width}, top {top}");
        // The search team goes to the middle of the body.
        let g = b.ground_world();
        assert_eq!(g.z, 0.0);
        assert!(((g - o).dot(&dir) - (lo + hi) / 2.0).abs() < 0.03, "{g:?}");
        // The chest is shirt; the head seen from above is the face.
        let chest = from_above(&b, &(o + dir * (head_along - 0.25 * HEIGHT)));
        assert!(matches!(chest, Some((_, BodyMat::Shirt, _))), "{chest:?}");
        let face = from_above(&b, &head);
        let skin = rgb(Appearance::default().skin);
        assert!(
            matches!(face, Some((_, BodyMat::Head, c)) if c == skin),
            "{face:?}"
        );
    }

    #[test]
    fn a_standing_person_shows_hair_from_above() {
        let b = Body::at(&spec(Posture::Standing, [0.0, 0.0], [0.0, 1.0]), 0.0);
        let top = from_above(&b, &b.head_world());
        let hair = rgb(Appearance::default().hair);
        assert!(
            matches!(top, Some((z, BodyMat::Head, c)) if c == hair && (z - HEIGHT).abs() < 1e-9),
            "{top:?}"
        );
        assert_eq!(b.ground_world(), b.origin);
    }

    #[test]
    fn a_sitting_person_sits_on_the_ground_legs_forward() {
        let s = spec(Posture::Sitting, [0.5, 0.5], [0.5, 3.0]);
        let b = Body::at(&s, 2.0);
        assert_eq!(b.origin, Body::at(&s, 0.0).origin, "does not walk");
        let (o, dir, left) = (b.origin, V3::y(), -V3::x());
        let head = b.head_world();
        assert!(
            head.z > 0.4 * HEIGHT && head.z < 0.6 * HEIGHT,
            "head {head:?}"
        );
        assert!((head - o).xy().norm() < 1e-9, "upright trunk");
        let top = from_above(&b, &head).map(|h| h.0 / HEIGHT);
        assert!(
            top.is_some_and(|t| t > 0.48 && t < 0.56),
            "head top {top:?}"
        );
        // Both legs stretched forward on the ground.
        let d = Dims {
            h: HEIGHT,
            w: 1.0,
            wb: 1.0,
        };
        for side in [-1.0, 1.0] {
            let knee = o + dir * (0.3 * HEIGHT) + left * d.hip(side).y;
            let hit = from_above(&b, &knee);
            assert!(
                matches!(hit, Some((z, BodyMat::Trousers, _)) if z < 0.15),
                "{hit:?}"
            );
        }
        // Nothing sinks further than the pelvis, which rests on the ground.
        let (lo, hi) = extent(&b.parts);
        assert!(lo.z >= -SIT_SINK * HEIGHT - 1e-9 && lo.z < 0.0, "{lo:?}");
        // The ground point is the middle of the footprint: ahead of the pelvis, behind the feet.
        let g = (b.ground_world() - o).dot(&dir);
        assert!(g > 0.1 && g < hi.x, "ground point {g} ahead of the pelvis");
    }
}
