//! Hungarian (Jonker-Volgenant) assignment of detections to tracks with a cost of
//! non-assignment, as MATLAB's `assignDetectionsToTracks` that the thesis used.

use nalgebra::DMatrix;

/// Cost that stands for "forbidden" in the padded square problem; finite because the
/// solver needs finite costs, and far above any real cost.
const FORBIDDEN: f64 = 1e12;

/// The outcome of one assignment: matched (track, detection) pairs and the leftovers.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Assignment {
    /// (track row, detection column) pairs, sorted by track.
    pub matches: Vec<(usize, usize)>,
    /// Track rows left without a detection, sorted.
    pub unassigned_tracks: Vec<usize>,
    /// Detection columns left without a track, sorted.
    pub unassigned_detections: Vec<usize>,
}

/// Indices of the `max` highest `scores` (NaN lowest), in their original order: the trackers
/// cap what they associate, as the padded assignment problem grows with the square of it.
pub fn strongest(scores: &[f64], max: usize) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..scores.len()).collect();
    if scores.len() > max {
        let key = |i: usize| {
            if scores[i].is_nan() {
                f64::NEG_INFINITY
            } else {
                scores[i]
            }
        };
        idx.sort_by(|&a, &b| key(b).total_cmp(&key(a)));
        idx.truncate(max);
        idx.sort_unstable();
    }
    idx
}

/// Assigns detections (columns) to tracks (rows) minimising the total cost, where leaving a
/// track and a detection both unassigned costs `cost_of_non_assignment` together.
///
/// A pair whose cost exceeds `cost_of_non_assignment` is never matched; non-finite costs
/// (NaN, infinity) mark forbidden pairs. A negative or non-finite cost of non-assignment
/// leaves everything unassigned.
pub fn assign(cost: &DMatrix<f64>, cost_of_non_assignment: f64) -> Assignment {
    let (n_t, n_d) = cost.shape();
    let all_unassigned = || Assignment {
        matches: Vec::new(),
        unassigned_tracks: (0..n_t).collect(),
        unassigned_detections: (0..n_d).collect(),
    };
    if n_t == 0
        || n_d == 0
        || !(cost_of_non_assignment.is_finite() && cost_of_non_assignment >= 0.0)
    {
        return all_unassigned();
    }
    let allowed = |t: usize, d: usize| {
        let c = cost[(t, d)];
        c.is_finite() && c <= cost_of_non_assignment
    };
    // Padded (n_t + n_d) square problem: [C  Dt; Dd  0] where Dt / Dd carry half the cost
    // of non-assignment on their diagonals (a dummy per track / per detection) and the
    // zero block lets the dummies left over by real matches pair up for free.
    let half = cost_of_non_assignment / 2.0;
    let n = n_t + n_d;
    let mut m = ndarray::Array2::<f64>::from_elem((n, n), FORBIDDEN);
    for t in 0..n_t {
        for d in 0..n_d {
            if allowed(t, d) {
                m[[t, d]] = cost[(t, d)];
            }
        }
        m[[t, n_d + t]] = half;
    }
    for d in 0..n_d {
        m[[n_t + d, d]] = half;
        for t in 0..n_t {
            m[[n_t + d, n_d + t]] = 0.0;
        }
    }
    let Ok((row_to_col, _)) = lapjv::lapjv(&m) else {
        return all_unassigned();
    };
    let mut out = Assignment::default();
    let mut det_taken = vec![false; n_d];
    for (t, &d) in row_to_col.iter().enumerate().take(n_t) {
        if d < n_d && allowed(t, d) {
            out.matches.push((t, d));
            det_taken[d] = true;
        } else {
            out.unassigned_tracks.push(t);
        }
    }
    out.unassigned_detections = (0..n_d).filter(|&d| !det_taken[d]).collect();
    out
}

/// DeepSORT's matching cascade: tracks are assigned level by level in ascending `level`
/// (frames since last seen), each level only to the detections the earlier levels left.
///
/// Why: a coasting track's grown covariance makes its Mahalanobis distance to a detection
/// smaller than that of the track seen a frame ago, so with one joint assignment two tracks
/// on one person take the detection in turns, an identity switch each time.
pub fn assign_cascade(
    cost: &DMatrix<f64>,
    level: &[u32],
    cost_of_non_assignment: f64,
) -> Assignment {
    let (n_t, n_d) = cost.shape();
    // Rows without a level (a short `level`) go last.
    let level_of = |t: usize| level.get(t).copied().unwrap_or(u32::MAX);
    let mut groups: Vec<u32> = (0..n_t).map(level_of).collect();
    groups.sort_unstable();
    groups.dedup();
    let mut out = Assignment::default();
    let mut free: Vec<usize> = (0..n_d).collect();
    for g in groups {
        let rows: Vec<usize> = (0..n_t).filter(|&t| level_of(t) == g).collect();
        let sub = DMatrix::from_fn(rows.len(), free.len(), |i, j| cost[(rows[i], free[j])]);
        let a = assign(&sub, cost_of_non_assignment);
        out.matches
            .extend(a.matches.iter().map(|&(i, j)| (rows[i], free[j])));
        out.unassigned_tracks
            .extend(a.unassigned_tracks.iter().map(|&i| rows[i]));
        free = a.unassigned_detections.iter().map(|&j| free[j]).collect();
    }
    out.matches.sort_unstable();
    out.unassigned_tracks.sort_unstable();
    out.unassigned_detections = free;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Minimum total cost over every partial matching, by enumeration (small sizes only).
    fn brute_force(cost: &DMatrix<f64>, c_non: f64) -> f64 {
        fn rec(t: usize, cost: &DMatrix<f64>, c_non: f64, used: &mut Vec<bool>) -> f64 {
            if t == cost.nrows() {
                let free = used.iter().filter(|u| !**u).count() as f64;
                return free * c_non / 2.0;
            }
            let mut best = c_non / 2.0 + rec(t + 1, cost, c_non, used);
            for d in 0..cost.ncols() {
                if !used[d] && cost[(t, d)] <= c_non {
                    used[d] = true;
                    best = best.min(cost[(t, d)] + rec(t + 1, cost, c_non, used));
                    used[d] = false;
                }
            }
            best
        }
        rec(0, cost, c_non, &mut vec![false; cost.ncols()])
    }

    fn total(a: &Assignment, cost: &DMatrix<f64>, c_non: f64) -> f64 {
        let matched: f64 = a.matches.iter().map(|&(t, d)| cost[(t, d)]).sum();
        matched + (a.unassigned_tracks.len() + a.unassigned_detections.len()) as f64 * c_non / 2.0
    }

    #[test]
    fn pair_costlier_than_threshold_stays_unassigned() {
        let cost = DMatrix::from_row_slice(2, 2, &[5.0, 50.0, 50.0, 30.0]);
        let a = assign(&cost, 20.0);
        assert_eq!(a.matches, vec![(0, 0)]);
        assert_eq!(a.unassigned_tracks, vec![1]);
        assert_eq!(a.unassigned_detections, vec![1]);
    }

    #[test]
    fn optimal_not_greedy() {
        // Greedy would take (0,0)=1 and then (1,1)=10; the optimum is 2 + 2.
        let cost = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 10.0]);
        let a = assign(&cost, 20.0);
        assert_eq!(a.matches, vec![(0, 1), (1, 0)]);
        assert!(a.unassigned_tracks.is_empty() && a.unassigned_detections.is_empty());
    }

    #[test]
    fn empty_and_rectangular_inputs() {
        let a = assign(&DMatrix::zeros(0, 3), 20.0);
        assert_eq!(a.unassigned_detections, vec![0, 1, 2]);
        let cost = DMatrix::from_row_slice(1, 3, &[9.0, 3.0, f64::INFINITY]);
        let a = assign(&cost, 20.0);
        assert_eq!(a.matches, vec![(0, 1)]);
        assert_eq!(a.unassigned_detections, vec![0, 2]);
    }

    #[test]
    fn matches_brute_force_on_random_matrices() {
        // Deterministic LCG so the test needs no extra dependency.
        let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..300 {
            let nt = 1 + (next() * 5.0) as usize;
            let nd = 1 + (next() * 5.0) as usize;
            let cost = DMatrix::from_fn(nt, nd, |_, _| next() * 40.0);
            let c_non = 20.0;
            let a = assign(&cost, c_non);
            let got = total(&a, &cost, c_non);
            let want = brute_force(&cost, c_non);
            assert!((got - want).abs() < 1e-9, "got {got}, want {want}\n{cost}");
            assert_eq!(a.matches.len() + a.unassigned_tracks.len(), nt);
            assert_eq!(a.matches.len() + a.unassigned_detections.len(), nd);
        }
    }

    #[test]
    fn cascade_gives_the_detection_to_the_track_seen_last() {
        // Track 1 coasts (level 5) and is cheaper to the one detection; track 0 was seen
        // last frame (level 0) and takes it; the joint assignment would give it to track 1.
        let cost = DMatrix::from_row_slice(2, 1, &[3.0, 1.0]);
        assert_eq!(assign(&cost, 20.0).matches, vec![(1, 0)]);
        let a = assign_cascade(&cost, &[0, 5], 20.0);
        assert_eq!(a.matches, vec![(0, 0)]);
        assert_eq!(a.unassigned_tracks, vec![1]);
        assert!(a.unassigned_detections.is_empty());
    }

    #[test]
    fn cascade_leaves_later_levels_what_earlier_ones_cannot_take() {
        // Level 0 cannot take detection 1 (over the threshold): the coasting track does.
        let cost = DMatrix::from_row_slice(2, 2, &[2.0, 50.0, 1.0, 4.0]);
        let a = assign_cascade(&cost, &[0, 3], 20.0);
        assert_eq!(a.matches, vec![(0, 0), (1, 1)]);
        // Every row and column is accounted for once, also with a short level list.
        let a = assign_cascade(&cost, &[1], 20.0);
        assert_eq!(a.matches.len() + a.unassigned_tracks.len(), 2);
        assert_eq!(a.matches.len() + a.unassigned_detections.len(), 2);
        let a = assign_cascade(&DMatrix::zeros(0, 2), &[], 20.0);
        assert_eq!(a.unassigned_detections, vec![0, 1]);
    }

    #[test]
    fn strongest_keeps_the_highest_scores_in_order_and_nan_last() {
        let s = [0.2, f64::NAN, 0.9, 0.5, f64::INFINITY, 0.1];
        assert_eq!(strongest(&s, 3), vec![2, 3, 4]);
        assert_eq!(strongest(&s, 6), (0..6).collect::<Vec<_>>());
        assert_eq!(strongest(&s, 0), Vec::<usize>::new());
        assert_eq!(strongest(&[f64::NAN, 1.0], 1), vec![1]);
    }
}
