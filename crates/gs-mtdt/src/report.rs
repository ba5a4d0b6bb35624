//! What gets reported of a session's tracks: every state of a track once it is confirmed
//! (its first frames included, since confirmation only delays the report) and the predicted
//! states of short gaps that a later re-detection confirms.

use crate::tracker2d::TrackState;
use gs_core::{BBox, TrackId};
use std::collections::BTreeMap;

/// Longest gap of predicted states that a re-detection may confirm, frames.
pub const DEFAULT_MAX_BRIDGED_GAP: u32 = 20;

/// One reported state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportedState {
    /// Frame sequence number.
    pub seq: u64,
    /// Track id.
    pub id: TrackId,
    /// Box.
    pub bbox: BBox,
    /// Matched detection score (0 when predicted).
    pub score: f64,
    /// True when the box is the tracker's prediction (a bridged gap).
    pub predicted: bool,
}

/// Collects per-frame track states and reports them.
#[derive(Debug, Clone, Default)]
pub struct TrackLog {
    states: BTreeMap<TrackId, Vec<(u64, TrackState)>>,
}

impl TrackLog {
    /// An empty log.
    pub fn new() -> Self {
        Self::default()
    }

    /// Records the live tracks of frame `seq`.
    pub fn push(&mut self, seq: u64, tracks: &[TrackState]) {
        for t in tracks {
            self.states.entry(t.id).or_default().push((seq, *t));
        }
    }

    /// Reported states sorted by (seq, id): lives of tracks that were confirmed, their visible
    /// states, and predicted states in gaps of at most `max_gap` frames that end in a visible one.
    /// A life starts where the age restarts (an id given back by re-identification starts a
    /// new life that must be confirmed again to be reported).
    pub fn report(&self, max_gap: u32) -> Vec<ReportedState> {
        let mut out = Vec::new();
        for (id, states) in &self.states {
            for life in lives(states) {
                report_life(*id, life, max_gap, &mut out);
            }
        }
        out.sort_by_key(|r| (r.seq, r.id));
        out
    }
}

/// Splits a track's states where its age restarts.
fn lives(states: &[(u64, TrackState)]) -> impl Iterator<Item = &[(u64, TrackState)]> {
    let mut rest = states;
    std::iter::from_fn(move || {
        if rest.is_empty() {
            return None;
        }
        let end = (1..rest.len())
            .find(|&i| rest[i].1.age <= rest[i - 1].1.age)
            .unwrap_or(rest.len());
        let (life, tail) = rest.split_at(end);
        rest = tail;
        Some(life)
    })
}

/// Appends the reported states of one life of track `id`.
fn report_life(
    id: TrackId,
    states: &[(u64, TrackState)],
    max_gap: u32,
    out: &mut Vec<ReportedState>,
) {
    if !states.iter().any(|(_, s)| s.confirmed) {
        return;
    }
    let mut pending: Vec<&(u64, TrackState)> = Vec::new();
    for entry in states {
        let (seq, s) = entry;
        if s.is_visible() {
            if pending.len() as u32 <= max_gap {
                out.extend(pending.iter().map(|(q, p)| ReportedState {
                    seq: *q,
                    id,
                    bbox: p.bbox,
                    score: 0.0,
                    predicted: true,
                }));
            }
            pending.clear();
            out.push(ReportedState {
                seq: *seq,
                id,
                bbox: s.bbox,
                score: s.score,
                predicted: false,
            });
        } else {
            pending.push(entry);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn st(id: u64, age: u32, invisible: u32, confirmed: bool) -> TrackState {
        TrackState {
            id: TrackId(id),
            bbox: BBox::new(0.0, 0.0, 10.0, 20.0),
            velocity: (0.0, 0.0),
            age,
            total_visible: 1,
            consecutive_invisible: invisible,
            confirmed,
            score: 1.0,
        }
    }

    #[test]
    fn bridges_confirmed_gaps_and_drops_unconfirmed_and_trailing() {
        let mut log = TrackLog::new();
        // Track 1: visible 1-2, confirmed at 3, hidden 4-5, seen 6, hidden 7-8 (never re-seen).
        log.push(1, &[st(1, 1, 0, false), st(2, 1, 0, false)]);
        log.push(2, &[st(1, 2, 0, false)]);
        log.push(3, &[st(1, 3, 0, true)]);
        log.push(4, &[st(1, 4, 1, true)]);
        log.push(5, &[st(1, 5, 2, true)]);
        log.push(6, &[st(1, 6, 0, true)]);
        log.push(7, &[st(1, 7, 1, true)]);
        log.push(8, &[st(1, 8, 2, true)]);
        let r = log.report(5);
        let seqs: Vec<u64> = r.iter().map(|s| s.seq).collect();
        assert_eq!(seqs, vec![1, 2, 3, 4, 5, 6]);
        assert!(r.iter().all(|s| s.id == TrackId(1)));
        assert!(r[3].predicted && !r[5].predicted);
        // A gap longer than allowed is not bridged.
        let seqs: Vec<u64> = log.report(1).iter().map(|s| s.seq).collect();
        assert_eq!(seqs, vec![1, 2, 3, 6]);
    }

    #[test]
    fn a_new_life_of_an_id_is_reported_only_once_confirmed_again() {
        let mut log = TrackLog::new();
        // Life 1 of id 3: confirmed at 2. Life 2 (age restarts at 5): never confirmed.
        // Life 3 (age restarts at 7): confirmed at its second frame.
        log.push(1, &[st(3, 1, 0, false)]);
        log.push(2, &[st(3, 2, 0, true)]);
        log.push(5, &[st(3, 1, 0, false)]);
        log.push(6, &[st(3, 2, 0, false)]);
        log.push(7, &[st(3, 1, 0, false)]);
        log.push(8, &[st(3, 2, 0, true)]);
        let seqs: Vec<u64> = log.report(5).iter().map(|s| s.seq).collect();
        assert_eq!(seqs, vec![1, 2, 7, 8]);
    }
}
