//! Timestamp association as evo's `sync.matching_time_indices` / `associate_trajectories`
//! (nearest stamp by binary search, ties to the earlier one, |Δt| <= max_diff; the shorter
//! trajectory is matched into the longer one; a pose of the longer may be used twice).

use crate::readers::StampedPose;

/// For each stamp of `a`, the nearest stamp of sorted `b` (+ `offset_b`) within `max_diff`;
/// returns (index in a, index in b). Falls back to a linear scan when `b` is not sorted.
pub fn associate(a: &[f64], b: &[f64], max_diff: f64, offset_b: f64) -> Vec<(usize, usize)> {
    let b: Vec<f64> = b.iter().map(|t| t + offset_b).collect();
    let (Some(&first), Some(&last)) = (b.first(), b.last()) else {
        return Vec::new();
    };
    let sorted = b.windows(2).all(|w| w[1] >= w[0]);
    let mut out = Vec::new();
    for (i, &t) in a.iter().enumerate() {
        if !sorted {
            let best = b
                .iter()
                .enumerate()
                .map(|(j, tb)| (j, (tb - t).abs()))
                .fold(None, |acc: Option<(usize, f64)>, (j, d)| match acc {
                    Some((_, bd)) if bd <= d => acc,
                    _ => Some((j, d)),
                });
            if let Some((j, _)) = best.filter(|(_, d)| *d <= max_diff) {
                out.push((i, j));
            }
            continue;
        }
        if t < first - max_diff || t > last + max_diff {
            continue;
        }
        // numpy searchsorted(side="right"): first index with b[j] > t.
        let j = b.partition_point(|tb| *tb <= t).min(b.len() - 1);
        let diff_ub = b[j] - t;
        let diff_lb = if j > 0 { t - b[j - 1] } else { f64::INFINITY };
        if diff_ub <= max_diff && diff_ub < diff_lb {
            out.push((i, j));
        } else if diff_lb <= max_diff && diff_lb <= diff_ub {
            out.push((i, j - 1));
        }
    }
    out
}

/// Pairs (index in `reference`, index in `estimate`) as evo's `associate_trajectories`, with
/// `offset` added to the estimate's stamps.
pub fn associate_trajectories(
    reference: &[StampedPose],
    estimate: &[StampedPose],
    max_diff: f64,
    offset: f64,
) -> Vec<(usize, usize)> {
    let tr: Vec<f64> = reference.iter().map(|p| p.timestamp).collect();
    let te: Vec<f64> = estimate.iter().map(|p| p.timestamp).collect();
    if te.len() > tr.len() {
        // The reference is the shorter one: match it into the estimate.
        associate(&tr, &te, max_diff, offset)
    } else {
        associate(&te, &tr, max_diff, -offset)
            .into_iter()
            .map(|(e, r)| (r, e))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_within_window_ties_to_earlier() {
        let b = [1.0, 2.0, 3.0];
        let a = [0.5, 1.004, 1.5, 2.996, 3.01, 3.02];
        assert_eq!(associate(&a, &b, 0.01, 0.0), vec![(1, 0), (3, 2), (4, 2)]);
        // Exactly between two stamps: the earlier one wins (diff_lb <= diff_ub).
        assert_eq!(associate(&[1.5], &[1.0, 2.0], 0.5, 0.0), vec![(0, 0)]);
        // Offset moves b.
        assert_eq!(associate(&[2.0], &[1.0], 0.01, 1.0), vec![(0, 0)]);
        // Unsorted b uses the linear scan.
        assert_eq!(
            associate(&[2.0], &[3.0, 2.001, 1.0], 0.01, 0.0),
            vec![(0, 1)]
        );
    }
}
