//! Identity metrics (IDF1, IDP, IDR) with the global one-to-one assignment of object ids to
//! hypothesis ids that maximises the frames in which each pair is within the threshold
//! (Ristani et al. 2016; py-motmetrics' `id_global_assignment`). Counts are integers, so the
//! optimum (and with it every metric) is exact and independent of tie-breaking.

use crate::assign::{self, CostMatrix};
use crate::Result;
use std::collections::{HashMap, HashSet};

/// Identity counts and ratios (ratios are NaN for 0/0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdMetrics {
    /// Identity true positives.
    pub idtp: u64,
    /// Identity false positives.
    pub idfp: u64,
    /// Identity false negatives.
    pub idfn: u64,
    /// 2 IDTP / (objects + hypotheses).
    pub idf1: f64,
    /// IDTP / (IDTP + IDFP).
    pub idp: f64,
    /// IDTP / (IDTP + IDFN).
    pub idr: f64,
}

/// Global id metrics from per-id frame counts and the per-pair within-threshold frame counts.
pub fn global_id_metrics(
    objects: &[(i64, u64)],
    hyps: &[(i64, u64)],
    pair_frames: &HashMap<(i64, i64), u64>,
) -> Result<IdMetrics> {
    let num_objects: u64 = objects.iter().map(|(_, n)| n).sum();
    let num_predictions: u64 = hyps.iter().map(|(_, n)| n).sum();
    // Ids that never overlap anything can only pair for 0 frames: leave them out of the
    // assignment (a tracker with thousands of one-frame ids stays cheap).
    let seen_o: HashSet<i64> = pair_frames.keys().map(|k| k.0).collect();
    let seen_h: HashSet<i64> = pair_frames.keys().map(|k| k.1).collect();
    let objects: Vec<(i64, u64)> = objects
        .iter()
        .copied()
        .filter(|(o, _)| seen_o.contains(o))
        .collect();
    let hyps: Vec<(i64, u64)> = hyps
        .iter()
        .copied()
        .filter(|(h, _)| seen_h.contains(h))
        .collect();
    let mut costs = CostMatrix::forbidden(objects.len(), hyps.len());
    for (i, (o, _)) in objects.iter().enumerate() {
        for (j, (h, _)) in hyps.iter().enumerate() {
            let shared = pair_frames.get(&(*o, *h)).copied().unwrap_or(0);
            costs.set(i, j, Some(-(shared as f64)));
        }
    }
    let idtp: u64 = assign::solve(&costs)?
        .into_iter()
        .map(|(i, j)| {
            pair_frames
                .get(&(objects[i].0, hyps[j].0))
                .copied()
                .unwrap_or(0)
        })
        .sum();
    let idfn = num_objects - idtp;
    let idfp = num_predictions - idtp;
    Ok(IdMetrics {
        idtp,
        idfp,
        idfn,
        idf1: 2.0 * idtp as f64 / (num_objects + num_predictions) as f64,
        idp: idtp as f64 / (idtp + idfp) as f64,
        idr: idtp as f64 / (idtp + idfn) as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_the_best_one_to_one_id_pairs() {
        // Object 1 (10 frames) overlaps hyp 7 for 6 frames and hyp 8 for 4; object 2 (5 frames)
        // overlaps hyp 8 for 5. Best: 1-7 (6) + 2-8 (5) = 11, not 1-7 + nothing or 1-8.
        let objects = [(1, 10), (2, 5)];
        let hyps = [(7, 6), (8, 9)];
        let pairs: HashMap<(i64, i64), u64> = [((1, 7), 6), ((1, 8), 4), ((2, 8), 5)]
            .into_iter()
            .collect();
        let m = global_id_metrics(&objects, &hyps, &pairs).expect("ok");
        assert_eq!((m.idtp, m.idfn, m.idfp), (11, 4, 4));
        assert!((m.idf1 - 22.0 / 30.0).abs() < 1e-12);
        assert!((m.idp - 11.0 / 15.0).abs() < 1e-12);
        let empty = global_id_metrics(&[], &[], &HashMap::new()).expect("ok");
        assert!(empty.idf1.is_nan());
    }
}
