//! CLEAR MOT event accumulation, frame by frame, exactly as py-motmetrics 1.4.0's
//! `MOTAccumulator.update`: keep last frame's correspondences while still within the distance
//! threshold, assign the rest by minimum cost, count ID switches against the last match of each
//! object, then misses and false positives. Also gathers what IDF1 needs (every within-threshold
//! pair per frame, as motmetrics counts them from its RAW events).

use crate::assign::{self, CostMatrix};
use crate::idf1::{self, IdMetrics};
use crate::{EvalError, Result};
use serde::Serialize;
use std::collections::{BTreeMap, HashMap, HashSet};

/// Fraction of its frames an object must be tracked in to count as mostly tracked.
pub const MOSTLY_TRACKED_RATIO: f64 = 0.8;
/// Below this fraction of tracked frames an object counts as mostly lost.
pub const MOSTLY_LOST_RATIO: f64 = 0.2;

/// Accumulates matching events over frames (call `update` once per frame, in frame order).
#[derive(Debug, Default, Clone)]
pub struct MotAccumulator {
    /// Last hypothesis each object was matched to (motmetrics' `m`).
    last_match: HashMap<i64, i64>,
    /// Per object: one flag per frame it was present in, true when matched.
    object_history: BTreeMap<i64, Vec<bool>>,
    /// Per hypothesis: number of frames it was present in.
    hyp_frames: BTreeMap<i64, u64>,
    /// Per (object, hypothesis): frames in which the pair was within the threshold.
    pair_frames: HashMap<(i64, i64), u64>,
    frames: u64,
    matches: u64,
    switches: u64,
    false_positives: u64,
    misses: u64,
    distance_sum: f64,
}

fn check_unique(ids: &[i64], what: &str) -> Result<()> {
    let mut seen = HashSet::with_capacity(ids.len());
    match ids.iter().find(|id| !seen.insert(**id)) {
        Some(id) => Err(EvalError::Invalid(format!(
            "{what} id {id} twice in one frame"
        ))),
        None => Ok(()),
    }
}

impl MotAccumulator {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one frame: object (ground-truth) ids, hypothesis ids and their distances
    /// (`dists` rows = objects, cols = hypotheses; `None` = farther than the threshold).
    pub fn update(&mut self, oids: &[i64], hids: &[i64], dists: &CostMatrix) -> Result<()> {
        if dists.rows() != oids.len() || dists.cols() != hids.len() {
            return Err(EvalError::Invalid(format!(
                "distance matrix is {}x{} for {} objects and {} hypotheses",
                dists.rows(),
                dists.cols(),
                oids.len(),
                hids.len()
            )));
        }
        check_unique(oids, "object")?;
        check_unique(hids, "hypothesis")?;
        self.frames += 1;
        for (i, &o) in oids.iter().enumerate() {
            for (j, &h) in hids.iter().enumerate() {
                if dists.get(i, j).is_some() {
                    *self.pair_frames.entry((o, h)).or_default() += 1;
                }
            }
        }
        for &h in hids {
            *self.hyp_frames.entry(h).or_default() += 1;
        }
        let mut o_done = vec![false; oids.len()];
        let mut h_done = vec![false; hids.len()];
        let mut matched_dists = Vec::new();
        if !oids.is_empty() && !hids.is_empty() {
            let mut remaining = dists.clone();
            // 1. Carry forward established correspondences that are still within the threshold.
            for (i, o) in oids.iter().enumerate() {
                let Some(&hprev) = self.last_match.get(o) else {
                    continue;
                };
                let Some(j) = (0..hids.len()).find(|&j| !h_done[j] && hids[j] == hprev) else {
                    continue;
                };
                if let Some(d) = dists.get(i, j) {
                    o_done[i] = true;
                    h_done[j] = true;
                    self.matches += 1;
                    matched_dists.push(d);
                }
            }
            for (i, done) in o_done.iter().enumerate() {
                if *done {
                    remaining.forbid_row(i);
                }
            }
            for (j, done) in h_done.iter().enumerate() {
                if *done {
                    remaining.forbid_col(j);
                }
            }
            // 2. Minimum-cost assignment of the rest; a new partner of a matched object is a switch.
            for (i, j) in assign::solve(&remaining)? {
                let (o, h) = (oids[i], hids[j]);
                let d = remaining.get(i, j).unwrap_or(f64::NAN);
                if self.last_match.get(&o).is_some_and(|&prev| prev != h) {
                    self.switches += 1;
                } else {
                    self.matches += 1;
                }
                matched_dists.push(d);
                self.last_match.insert(o, h);
                o_done[i] = true;
                h_done[j] = true;
            }
        }
        // 3. and 4. Unmatched objects are misses, unmatched hypotheses false positives.
        for (i, &o) in oids.iter().enumerate() {
            self.object_history.entry(o).or_default().push(o_done[i]);
        }
        self.misses += o_done.iter().filter(|d| !**d).count() as u64;
        self.false_positives += h_done.iter().filter(|d| !**d).count() as u64;
        self.distance_sum += matched_dists.iter().sum::<f64>();
        Ok(())
    }

    /// The metrics so far. `motp` here is the mean distance of matched pairs (motmetrics' motp).
    pub fn metrics(&self) -> Result<MotMetrics> {
        let num_objects: u64 = self.object_history.values().map(|v| v.len() as u64).sum();
        let num_predictions: u64 = self.hyp_frames.values().sum();
        let detections = self.matches + self.switches;
        let mut mostly_tracked = 0;
        let mut partially_tracked = 0;
        let mut mostly_lost = 0;
        let mut fragmentations = 0;
        for history in self.object_history.values() {
            let tracked = history.iter().filter(|m| **m).count();
            let ratio = tracked as f64 / history.len() as f64;
            if ratio >= MOSTLY_TRACKED_RATIO {
                mostly_tracked += 1;
            } else if ratio >= MOSTLY_LOST_RATIO {
                partially_tracked += 1;
            } else {
                mostly_lost += 1;
            }
            fragmentations += count_fragmentations(history);
        }
        let objects: Vec<(i64, u64)> = self
            .object_history
            .iter()
            .map(|(o, h)| (*o, h.len() as u64))
            .collect();
        let hyps: Vec<(i64, u64)> = self.hyp_frames.iter().map(|(h, n)| (*h, *n)).collect();
        let ids: IdMetrics = idf1::global_id_metrics(&objects, &hyps, &self.pair_frames)?;
        let div = |a: f64, b: f64| a / b; // 0/0 is NaN, as motmetrics' quiet_divide
        Ok(MotMetrics {
            mota: 1.0
                - div(
                    (self.misses + self.switches + self.false_positives) as f64,
                    num_objects as f64,
                ),
            motp: div(self.distance_sum, detections as f64),
            idf1: ids.idf1,
            idp: ids.idp,
            idr: ids.idr,
            idtp: ids.idtp,
            idfp: ids.idfp,
            idfn: ids.idfn,
            id_switches: self.switches,
            false_positives: self.false_positives,
            misses: self.misses,
            matches: self.matches,
            mostly_tracked,
            partially_tracked,
            mostly_lost,
            fragmentations,
            frames: self.frames,
            num_objects,
            num_predictions,
            num_unique_objects: self.object_history.len() as u64,
            recall: div(detections as f64, num_objects as f64),
            precision: div(
                detections as f64,
                (detections + self.false_positives) as f64,
            ),
        })
    }
}

/// Tracked -> missed transitions between an object's first and last tracked frame.
fn count_fragmentations(history: &[bool]) -> u64 {
    let (Some(first), Some(last)) = (
        history.iter().position(|m| *m),
        history.iter().rposition(|m| *m),
    ) else {
        return 0;
    };
    history[first..=last]
        .windows(2)
        .filter(|w| w[0] && !w[1])
        .count() as u64
}

/// CLEAR MOT, identity and count metrics (NaN where a ratio is 0/0; serialised as null).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MotMetrics {
    /// 1 - (misses + switches + false positives) / ground-truth objects.
    pub mota: f64,
    /// Precision of matches: for 2D boxes the mean IoU of matched pairs (1 - motmetrics' motp);
    /// for 3D heads the mean distance of matched pairs in metres.
    pub motp: f64,
    /// Identity F1 after the global id assignment.
    pub idf1: f64,
    /// Identity precision.
    pub idp: f64,
    /// Identity recall.
    pub idr: f64,
    /// Identity true positives.
    pub idtp: u64,
    /// Identity false positives.
    pub idfp: u64,
    /// Identity false negatives.
    pub idfn: u64,
    /// ID switches.
    pub id_switches: u64,
    /// Hypotheses matched to nothing.
    pub false_positives: u64,
    /// Objects matched to nothing (false negatives).
    pub misses: u64,
    /// Matches that are not switches.
    pub matches: u64,
    /// Objects tracked in at least 80 % of their frames.
    pub mostly_tracked: u64,
    /// Objects tracked in 20-80 % of their frames.
    pub partially_tracked: u64,
    /// Objects tracked in less than 20 % of their frames.
    pub mostly_lost: u64,
    /// Tracked -> missed transitions within objects' tracked spans.
    pub fragmentations: u64,
    /// Frames evaluated.
    pub frames: u64,
    /// Ground-truth object occurrences.
    pub num_objects: u64,
    /// Hypothesis occurrences.
    pub num_predictions: u64,
    /// Distinct ground-truth ids.
    pub num_unique_objects: u64,
    /// Detection recall: (matches + switches) / objects.
    pub recall: f64,
    /// Detection precision: (matches + switches) / (matches + switches + false positives).
    pub precision: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dists(rows: &[&[Option<f64>]]) -> CostMatrix {
        let cols = rows.first().map_or(0, |r| r.len());
        let mut m = CostMatrix::forbidden(rows.len(), cols);
        for (i, r) in rows.iter().enumerate() {
            for (j, v) in r.iter().enumerate() {
                m.set(i, j, *v);
            }
        }
        m
    }

    #[test]
    fn keeps_previous_match_even_when_another_is_closer() {
        let mut acc = MotAccumulator::new();
        acc.update(&[1], &[10], &dists(&[&[Some(0.1)]]))
            .expect("frame 1");
        // Hypothesis 20 is closer now, but 10 is still within the threshold: no switch.
        acc.update(&[1], &[10, 20], &dists(&[&[Some(0.4), Some(0.0)]]))
            .expect("frame 2");
        // 10 gone: 20 takes over, which is a switch.
        acc.update(&[1], &[20], &dists(&[&[Some(0.2)]]))
            .expect("frame 3");
        let m = acc.metrics().expect("metrics");
        assert_eq!(
            (m.matches, m.id_switches, m.false_positives, m.misses),
            (2, 1, 1, 0)
        );
        assert!((m.motp - 0.7 / 3.0).abs() < 1e-12);
        assert!((m.mota - (1.0 - 2.0 / 3.0)).abs() < 1e-12);
        assert_eq!(m.frames, 3);
        assert!(acc
            .update(&[1, 1], &[], &CostMatrix::forbidden(2, 0))
            .is_err());
    }

    #[test]
    fn fragmentations_count_returns_to_miss() {
        assert_eq!(
            count_fragmentations(&[false, true, false, true, true, false]),
            1
        );
        assert_eq!(count_fragmentations(&[false, false]), 0);
        assert_eq!(
            count_fragmentations(&[true, false, false, true, false, true]),
            2
        );
    }
}
