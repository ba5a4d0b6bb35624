//! Ray-primitive intersections. Rays are `o + t d` with `d` not necessarily unit length,
//! so `t` keeps its meaning across rigid transforms (with `d_cam.z = 1`, `t` is depth).

use nalgebra::Vector3;

/// Shorthand for the 3-vectors of this crate.
pub type V3 = Vector3<f64>;

/// Hits closer than this (in ray parameter) are ignored (self-intersection guard).
pub const T_EPS: f64 = 1e-6;

/// Entry parameter of a ray into a sphere.
pub fn sphere(o: &V3, d: &V3, c: &V3, r: f64) -> Option<f64> {
    let oc = o - c;
    let a = d.dot(d);
    let b = oc.dot(d);
    let cc = oc.dot(&oc) - r * r;
    let h = b * b - a * cc;
    if h < 0.0 {
        return None;
    }
    let t = (-b - h.sqrt()) / a;
    (t > T_EPS).then_some(t)
}

/// Entry parameter of a ray into a capsule (segment `pa`-`pb` swept by radius `r`).
pub fn capsule(o: &V3, d: &V3, pa: &V3, pb: &V3, r: f64) -> Option<f64> {
    let ba = pb - pa;
    let oa = o - pa;
    let baba = ba.dot(&ba);
    let bard = ba.dot(d);
    let baoa = ba.dot(&oa);
    let rdrd = d.dot(d);
    let a = baba * rdrd - bard * bard;
    let b = baba * d.dot(&oa) - baoa * bard;
    let c = baba * oa.dot(&oa) - baoa * baoa - r * r * baba;
    let h = b * b - a * c;
    if h < 0.0 {
        return None;
    }
    if a.abs() > 1e-12 {
        let t = (-b - h.sqrt()) / a;
        let y = baoa + t * bard;
        if y > 0.0 && y < baba {
            return (t > T_EPS).then_some(t);
        }
        // Outside the cylinder part: the hit (if any) is on an end cap.
        let oc = if y <= 0.0 { oa } else { o - pb };
        return sphere_local(&oc, d, rdrd, r);
    }
    // Ray parallel to the axis: nearest cap.
    let ta = sphere(o, d, pa, r);
    let tb = sphere(o, d, pb, r);
    match (ta, tb) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, y) => x.or(y),
    }
}

fn sphere_local(oc: &V3, d: &V3, dd: f64, r: f64) -> Option<f64> {
    let b = oc.dot(d);
    let c = oc.dot(oc) - r * r;
    let h = b * b - dd * c;
    if h < 0.0 {
        return None;
    }
    let t = (-b - h.sqrt()) / dd;
    (t > T_EPS).then_some(t)
}

/// Outward unit normal of a capsule at surface point `p`.
pub fn capsule_normal(p: &V3, pa: &V3, pb: &V3, r: f64) -> V3 {
    let ba = pb - pa;
    let h = ((p - pa).dot(&ba) / ba.dot(&ba)).clamp(0.0, 1.0);
    (p - pa - ba * h) / r
}

/// Entry parameter of a ray into an axis-aligned ellipsoid (centre `c`, semi-axes `radii`).
pub fn ellipsoid(o: &V3, d: &V3, c: &V3, radii: &V3) -> Option<f64> {
    let oc = (o - c).component_div(radii);
    let dd = d.component_div(radii);
    sphere_local(&oc, &dd, dd.dot(&dd), 1.0)
}

/// Outward unit normal of an axis-aligned ellipsoid at surface point `p`.
pub fn ellipsoid_normal(p: &V3, c: &V3, radii: &V3) -> V3 {
    let q = (p - c).component_div(radii).component_div(radii);
    q.normalize()
}

/// Entry into an axis-aligned box from outside: parameter and the entered face's axis
/// (0, 1, 2) and sign of its outward normal.
pub fn aabb_enter(o: &V3, d: &V3, min: &V3, max: &V3) -> Option<(f64, usize, f64)> {
    let mut t0 = f64::NEG_INFINITY;
    let mut t1 = f64::INFINITY;
    let mut axis = 0;
    let mut sign = 1.0;
    for k in 0..3 {
        if d[k].abs() < 1e-15 {
            if o[k] < min[k] || o[k] > max[k] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d[k];
        let (mut ta, mut tb) = ((min[k] - o[k]) * inv, (max[k] - o[k]) * inv);
        let mut s = -1.0;
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
            s = 1.0;
        }
        if ta > t0 {
            t0 = ta;
            axis = k;
            sign = s;
        }
        t1 = t1.min(tb);
        if t0 > t1 {
            return None;
        }
    }
    (t0 > T_EPS).then_some((t0, axis, sign))
}

/// Exit of a ray from inside an axis-aligned box: parameter, axis and the sign of the
/// wall's position (+1 = the max wall).
pub fn aabb_exit(o: &V3, d: &V3, min: &V3, max: &V3) -> (f64, usize, f64) {
    let mut best = (f64::INFINITY, 2, 1.0);
    for k in 0..3 {
        let (t, s) = if d[k] > 1e-15 {
            ((max[k] - o[k]) / d[k], 1.0)
        } else if d[k] < -1e-15 {
            ((min[k] - o[k]) / d[k], -1.0)
        } else {
            continue;
        };
        if t < best.0 {
            best = (t, k, s);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_hit_where_expected() {
        let o = V3::zeros();
        let d = V3::new(0.0, 0.0, 2.0);
        let t = sphere(&o, &d, &V3::new(0.0, 0.0, 5.0), 1.0).expect("hit");
        assert!((t * 2.0 - 4.0).abs() < 1e-12);
        let t = capsule(
            &o,
            &d,
            &V3::new(-1.0, 0.0, 3.0),
            &V3::new(1.0, 0.0, 3.0),
            0.5,
        )
        .expect("hit");
        assert!((t * 2.0 - 2.5).abs() < 1e-12);
        // Hitting the end cap of a capsule seen end-on.
        let t = capsule(
            &o,
            &d,
            &V3::new(0.0, 0.0, 3.0),
            &V3::new(0.0, 0.0, 6.0),
            0.5,
        )
        .expect("hit");
        assert!((t * 2.0 - 2.5).abs() < 1e-12);
        let t = ellipsoid(&o, &d, &V3::new(0.0, 0.0, 4.0), &V3::new(1.0, 1.0, 0.5)).expect("hit");
        assert!((t * 2.0 - 3.5).abs() < 1e-12);
        assert!(sphere(&o, &d, &V3::new(3.0, 0.0, 5.0), 1.0).is_none());
        let (t, axis, s) =
            aabb_enter(&o, &d, &V3::new(-1.0, -1.0, 2.0), &V3::new(1.0, 1.0, 3.0)).expect("hit");
        assert!((t * 2.0 - 2.0).abs() < 1e-12 && axis == 2 && s < 0.0);
        let (t, axis, s) = aabb_exit(&o, &d, &V3::from_element(-4.0), &V3::from_element(4.0));
        assert!((t * 2.0 - 4.0).abs() < 1e-12 && axis == 2 && s > 0.0);
    }
}
