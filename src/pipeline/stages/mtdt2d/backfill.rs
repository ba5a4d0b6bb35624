//! Track states known only in hindsight: a track's states before it is confirmed (the tracker
//! reports a track once seen in more than `min_visible_count` frames, but the person was there
//! from its first frame) and the predicted states of a gap that a re-detection closes. The same
//! rules as the offline report (`gs_mtdt::report::TrackLog`), applied frame by frame.

use gs_mtdt::tracker2d::TrackState;
use std::collections::HashMap;

/// Why an earlier frame's state is stored late.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BackfillKind {
    /// A measured state from before the track was confirmed.
    Tentative,
    /// A predicted state of a gap that a re-detection closed.
    Bridged,
}

/// A state to store for an earlier frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Backfill {
    /// The earlier frame's seq.
    pub seq: u64,
    /// The tracker's state in that frame.
    pub state: TrackState,
    /// Why it is stored late.
    pub kind: BackfillKind,
}

/// One life of a track id (a re-identified id whose age restarts begins a new one).
#[derive(Debug, Clone)]
struct Life {
    first_seq: u64,
    last_age: u32,
    confirmed: bool,
    /// Before confirmation: every state; after: the predicted states of the open gap.
    pending: Vec<(u64, TrackState)>,
}

/// Per-track history of the states not stored yet.
#[derive(Debug, Clone)]
pub struct BackfillLog {
    max_gap: u32,
    lives: HashMap<u64, Life>,
}

impl BackfillLog {
    /// A log bridging gaps of at most `max_gap` predicted frames.
    pub fn new(max_gap: u32) -> Self {
        Self {
            max_gap,
            lives: HashMap::new(),
        }
    }

    /// The first frame of the current life of track `id`.
    pub fn first_seq(&self, id: u64) -> Option<u64> {
        self.lives.get(&id).map(|l| l.first_seq)
    }

    /// Feeds every live track of frame `seq` (confirmed or not) and returns the earlier
    /// states that this frame makes reportable, in seq order per track.
    pub fn push(&mut self, seq: u64, tracks: &[TrackState]) -> Vec<Backfill> {
        // Tracks the tracker dropped take their unreported states with them.
        self.lives
            .retain(|id, _| tracks.iter().any(|t| t.id.0 == *id));
        let mut out = Vec::new();
        for t in tracks {
            let life = self.lives.entry(t.id.0).or_insert_with(|| Life {
                first_seq: seq,
                last_age: t.age,
                confirmed: false,
                pending: Vec::new(),
            });
            if t.age < life.last_age || (t.age == life.last_age && life.first_seq != seq) {
                *life = Life {
                    first_seq: seq,
                    last_age: t.age,
                    confirmed: false,
                    pending: Vec::new(),
                };
            }
            life.last_age = t.age;
            if !life.confirmed {
                if !t.confirmed {
                    life.pending.push((seq, *t));
                    continue;
                }
                life.confirmed = true;
                let earlier = std::mem::take(&mut life.pending);
                resolve(&earlier, self.max_gap, &mut life.pending, &mut out);
            }
            if t.is_visible() {
                flush_gap(&mut life.pending, self.max_gap, &mut out);
            } else {
                life.pending.push((seq, *t));
            }
        }
        out
    }
}

/// Reports the states of an unconfirmed life: its measured states, and the gaps between them
/// that are short enough; a trailing gap is left in `gap` (it may still be closed).
fn resolve(
    states: &[(u64, TrackState)],
    max_gap: u32,
    gap: &mut Vec<(u64, TrackState)>,
    out: &mut Vec<Backfill>,
) {
    for &(seq, state) in states {
        if state.is_visible() {
            flush_gap(gap, max_gap, out);
            out.push(Backfill {
                seq,
                state,
                kind: BackfillKind::Tentative,
            });
        } else {
            gap.push((seq, state));
        }
    }
}

/// A re-detection closes `gap`: its predictions are reported when it is short enough.
fn flush_gap(gap: &mut Vec<(u64, TrackState)>, max_gap: u32, out: &mut Vec<Backfill>) {
    if gap.len() <= max_gap as usize {
        out.extend(gap.iter().map(|&(seq, state)| Backfill {
            seq,
            state,
            kind: BackfillKind::Bridged,
        }));
    }
    gap.clear();
}

#[cfg(test)]
mod tests {
    use super::*;
    use gs_core::{BBox, TrackId};

    fn st(age: u32, invisible: u32, confirmed: bool) -> TrackState {
        TrackState {
            id: TrackId(1),
            bbox: BBox::new(f64::from(age), 0.0, 10.0, 20.0),
            velocity: (1.0, 0.0),
            age,
            total_visible: 1,
            consecutive_invisible: invisible,
            confirmed,
            score: 1.0,
        }
    }

    fn seqs(b: &[Backfill], kind: BackfillKind) -> Vec<u64> {
        b.iter().filter(|b| b.kind == kind).map(|b| b.seq).collect()
    }

    #[test]
    fn reports_the_states_before_confirmation_and_closed_gaps_only() {
        let mut log = BackfillLog::new(2);
        // Born at 10, seen 10-11, hidden 12, seen 13, confirmed at 14.
        let script = [(1, 0, false), (2, 0, false), (3, 1, false), (4, 0, false)];
        for (i, &(age, inv, conf)) in script.iter().enumerate() {
            assert!(log.push(10 + i as u64, &[st(age, inv, conf)]).is_empty());
        }
        let b = log.push(14, &[st(5, 0, true)]);
        assert_eq!(seqs(&b, BackfillKind::Tentative), vec![10, 11, 13]);
        assert_eq!(seqs(&b, BackfillKind::Bridged), vec![12]);
        assert!(b.iter().all(|b| b.state.bbox.x == (b.seq - 9) as f64));
        assert_eq!(log.first_seq(1), Some(10));
        // A 2-frame gap closed by re-detection is bridged; a 3-frame one is not.
        assert!(log.push(15, &[st(6, 1, true)]).is_empty());
        assert!(log.push(16, &[st(7, 2, true)]).is_empty());
        let b = log.push(17, &[st(8, 0, true)]);
        assert_eq!(seqs(&b, BackfillKind::Bridged), vec![15, 16]);
        for (i, seq) in (18..21).enumerate() {
            assert!(log
                .push(seq, &[st(9 + i as u32, 1 + i as u32, true)])
                .is_empty());
        }
        assert!(log.push(21, &[st(12, 0, true)]).is_empty());
    }

    #[test]
    fn a_dropped_track_or_a_new_life_forgets_unreported_states() {
        let mut log = BackfillLog::new(5);
        log.push(1, &[st(1, 0, false)]);
        log.push(2, &[st(2, 0, false)]);
        // The id restarts (age 1 again): its earlier life is not reported.
        log.push(3, &[st(1, 0, false)]);
        let b = log.push(4, &[st(2, 0, true)]);
        assert_eq!(seqs(&b, BackfillKind::Tentative), vec![3]);
        assert_eq!(log.first_seq(1), Some(3));
        log.push(5, &[]);
        assert_eq!(log.first_seq(1), None);
    }
}
