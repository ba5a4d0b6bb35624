//! One person, one track: a detection the assignment left over that stands on a tracked
//! person's spot across the floor is that person, whatever its height says.
//!
//! Why: when someone in front hides a person's head, the detector's head estimate drops to
//! the shoulders (0.3 m lower). That is outside the gate of the person's track, so the
//! detection used to start a second track there, and the two took the person's detections
//! in turns: an identity switch each time.

use nalgebra::Vector3;

/// Distance between `a` and `b` across the floor (perpendicular to `up`); the full 3D
/// distance when the floor is unknown.
pub fn across_floor(a: &Vector3<f64>, b: &Vector3<f64>, up: Option<&Vector3<f64>>) -> f64 {
    let d = a - b;
    match up {
        Some(u) => (d - u * d.dot(u)).norm(),
        None => d.norm(),
    }
}

/// Whether `a` and `b` can be one person's head: within `radius` across the floor and
/// `max_drop` along it (3D distance within `radius` when the floor is unknown).
pub fn same_spot(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    up: Option<&Vector3<f64>>,
    radius: f64,
    max_drop: f64,
) -> bool {
    let vertical = up.map_or(0.0, |u| (a - b).dot(u).abs());
    across_floor(a, b, up) <= radius && vertical <= max_drop
}

/// The index of the position nearest `head` across the floor among those on its spot.
pub fn nearest_across<'a>(
    head: &Vector3<f64>,
    positions: impl Iterator<Item = &'a Vector3<f64>>,
    up: Option<&Vector3<f64>>,
    radius: f64,
    max_drop: f64,
) -> Option<usize> {
    positions
        .enumerate()
        .filter(|(_, p)| same_spot(head, p, up, radius, max_drop))
        .map(|(i, p)| (i, across_floor(head, p, up)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// Per head, whether a higher head of the same frame stands on its spot (within `radius`
/// across the floor and `max_drop` above): one person's second piece (a shoulder, an arm)
/// detected beside their head. Two people's heads are never that close across the floor.
pub fn under_another(
    heads: &[Vector3<f64>],
    up: &Vector3<f64>,
    radius: f64,
    max_drop: f64,
) -> Vec<bool> {
    heads
        .iter()
        .map(|a| {
            heads.iter().any(|b| {
                let rise = (b - a).dot(up);
                rise > 0.0 && same_spot(a, b, Some(up), radius, max_drop)
            })
        })
        .collect()
}

/// The floor `n . p + d = 0` (unit normal `n` up) in the tracker's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Floor {
    /// Unit normal, up.
    pub n: Vector3<f64>,
    /// Offset.
    pub d: f64,
}

impl Floor {
    /// A usable floor: finite, with a non-zero normal (normalised here).
    pub fn new(n: Vector3<f64>, d: f64) -> Option<Self> {
        let norm = n.norm();
        (n.iter().all(|v| v.is_finite()) && d.is_finite() && norm > 1e-9).then(|| Self {
            n: n / norm,
            d: d / norm,
        })
    }

    /// Height of `p` above the floor.
    pub fn height(&self, p: &Vector3<f64>) -> f64 {
        self.n.dot(p) + self.d
    }

    /// `p` moved along the normal to `height` above the floor: its place across the floor
    /// with a height the track measured itself (a hidden head says nothing of its height).
    pub fn at_height(&self, p: &Vector3<f64>, height: f64) -> Vector3<f64> {
        p - self.n * (self.height(p) - height)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dropped_head_is_near_its_track_across_the_floor_only() {
        // Camera frame: y down, so up is -y. A head estimate 0.3 m lower, 0.1 m aside.
        let up = Vector3::new(0.0, -1.0, 0.0);
        let track = Vector3::new(0.0, -1.6, 3.0);
        let low = Vector3::new(0.1, -1.3, 3.0);
        assert!((across_floor(&low, &track, Some(&up)) - 0.1).abs() < 1e-12);
        assert!(across_floor(&low, &track, None) > 0.3);
        // The floor 1.5 m below the camera (y = 1.5): the track's head 3.1 m up.
        let floor = Floor::new(up * 2.0, 3.0).expect("floor");
        assert!((floor.height(&track) - 3.1).abs() < 1e-12);
        let lifted = floor.at_height(&low, 3.1);
        assert!((lifted - Vector3::new(0.1, -1.6, 3.0)).norm() < 1e-12);
        let others = [Vector3::new(0.5, -1.6, 3.0), track];
        assert_eq!(
            nearest_across(&low, others.iter(), Some(&up), 0.2, 0.45),
            Some(1)
        );
        assert_eq!(nearest_across(&low, others.iter(), None, 0.2, 0.45), None);
        // A head 0.6 m lower on the same spot (kneeling by someone lying) is someone else.
        let kneeling = Vector3::new(0.05, -1.0, 3.0);
        assert!(!same_spot(&kneeling, &track, Some(&up), 0.2, 0.45));
    }

    #[test]
    fn of_two_heads_on_one_spot_the_lower_is_under_the_other() {
        let up = Vector3::new(0.0, 0.0, 1.0);
        let heads = [
            Vector3::new(0.0, 0.0, 1.55),   // a head
            Vector3::new(0.12, 0.14, 1.23), // that person's shoulder, 0.18 m aside
            Vector3::new(0.40, 0.0, 1.70),  // someone 0.4 m away
            Vector3::new(0.40, 0.05, 1.00), // kneeling by them, 0.7 m lower: someone else
        ];
        assert_eq!(
            under_another(&heads, &up, 0.2, 0.45),
            vec![false, true, false, false]
        );
    }

    #[test]
    fn unusable_floors_are_refused() {
        assert!(Floor::new(Vector3::zeros(), 1.0).is_none());
        assert!(Floor::new(Vector3::new(f64::NAN, 1.0, 0.0), 1.0).is_none());
        assert!(Floor::new(Vector3::new(0.0, -1.0, 0.0), f64::INFINITY).is_none());
        let f = Floor::new(Vector3::new(0.0, -2.0, 0.0), 3.0).expect("floor");
        assert!((f.n.norm() - 1.0).abs() < 1e-12 && (f.d - 1.5).abs() < 1e-12);
    }
}
