//! A drone's offset from the search map, read off everyone it sees at once. Most of a
//! sighting's error is its drone's position error (a GNSS fix's, 1-2 m, shared by every person
//! that drone sees in that second), so two drones' pictures of a group are the same picture
//! shifted: drone B's sighting of one of two people 3 m apart can lie nearer drone A's find of
//! the other. The shift that lays most of a drone's current sightings onto finds is its
//! offset; a new track is joined where its sightings lie once shifted by it.

use nalgebra::Vector2;

/// How the offset is voted for.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ShiftRule {
    /// No offset larger than this, metres (two receivers' errors apart).
    pub max_m: f64,
    /// A sighting lies on a find when within this of it once shifted, metres.
    pub inlier_m: f64,
}

/// The shift (added to `seen`) that lays the most of `seen` within `inlier_m` of a find in
/// `finds`: at least two of them, else `None` (one sighting cannot tell a drone's offset from
/// a neighbour). Ties go to the smaller shift; the shift is refined to its inliers' mean.
pub(crate) fn drone_shift(
    seen: &[Vector2<f64>],
    finds: &[Vector2<f64>],
    rule: &ShiftRule,
) -> Option<Vector2<f64>> {
    let inliers = |d: &Vector2<f64>| -> Vec<Vector2<f64>> {
        seen.iter()
            .filter_map(|p| {
                let q = p + d;
                finds
                    .iter()
                    .map(|f| f - q)
                    .filter(|g| g.norm() <= rule.inlier_m)
                    .min_by(|a, b| a.norm().total_cmp(&b.norm()))
                    .map(|g| g + d)
            })
            .collect()
    };
    let mut best: Option<(usize, f64, Vector2<f64>)> = None;
    for p in seen {
        for f in finds {
            let d = f - p;
            if d.norm() > rule.max_m {
                continue;
            }
            let on = inliers(&d);
            let n = on.len();
            if n < 2 {
                continue;
            }
            let d = on.iter().sum::<Vector2<f64>>() / n as f64;
            let better =
                best.is_none_or(|(bn, bd, _)| n > bn || (n == bn && d.norm() < bd - f64::EPSILON));
            if better {
                best = Some((n, d.norm(), d));
            }
        }
    }
    best.map(|(_, _, d)| d)
}

#[cfg(test)]
mod tests {
    use super::*;

    const RULE: ShiftRule = ShiftRule {
        max_m: 4.0,
        inlier_m: 1.0,
    };

    #[test]
    fn a_group_seen_shifted_is_laid_back_onto_its_finds() {
        // Two people 3 m apart and two others; this drone sees them all 2 m east of where
        // the map has them (so the western one lies nearer the eastern one's find).
        let finds = [
            Vector2::new(0.0, 0.0),
            Vector2::new(3.0, 0.0),
            Vector2::new(-4.0, 6.0),
            Vector2::new(5.0, -7.0),
        ];
        let seen: Vec<Vector2<f64>> = finds.iter().map(|f| f + Vector2::new(2.1, 0.2)).collect();
        let d = drone_shift(&seen, &finds, &RULE).expect("shift");
        assert!((d - Vector2::new(-2.1, -0.2)).norm() < 1e-9, "{d}");
        // Only the pair in view: the whole shift still wins over the half one.
        let d = drone_shift(&seen[..2], &finds, &RULE).expect("shift");
        assert!((d - Vector2::new(-2.1, -0.2)).norm() < 1e-9, "{d}");
        // One sighting tells nothing; none further off than the bound.
        assert_eq!(drone_shift(&seen[..1], &finds, &RULE), None);
        let far: Vec<Vector2<f64>> = finds.iter().map(|f| f + Vector2::new(6.0, 0.0)).collect();
        assert_eq!(drone_shift(&far[2..], &finds, &RULE), None);
    }
}
