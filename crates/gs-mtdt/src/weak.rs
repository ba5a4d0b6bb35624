//! Weak detections keep tracks alive (ByteTrack's second association, Zhang et al. 2022): a
//! person half hidden behind someone scores below the detector's bar for a new person, but a
//! box that overlaps a live track's prediction is most likely that person. Weak detections
//! are matched by overlap only to the tracks the strong ones left, and never start a track.

use crate::assign::assign;
use gs_core::BBox;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Second-association parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct WeakConfig {
    /// Whether weak detections are used at all. Off: on the development flights they bought
    /// 0.02-0.04 MOTA, on the hold-out family they cost 0.01 (BENCHMARKS.md, session 24).
    pub enabled: bool,
    /// Smallest overlap (IoU) of a weak detection with a track's predicted box (ByteTrack: 0.5).
    pub min_iou: f64,
    /// Only tracks unseen for at most this many frames take weak detections (ByteTrack: 0,
    /// the tracks matched last frame): a weak box far into a coast is as likely someone else.
    pub max_invisible: u32,
}

impl Default for WeakConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            min_iou: 0.5,
            max_invisible: 0,
        }
    }
}

/// Pairs (index into `tracks`, index into `weak`) of predicted track boxes and weak boxes,
/// one to one, maximising the total overlap among pairs of IoU >= `min_iou`.
pub fn match_weak(tracks: &[BBox], weak: &[BBox], min_iou: f64) -> Vec<(usize, usize)> {
    if tracks.is_empty() || weak.is_empty() {
        return Vec::new();
    }
    let gate = (1.0 - min_iou).max(0.0);
    let cost = DMatrix::from_fn(tracks.len(), weak.len(), |t, d| {
        let c = 1.0 - tracks[t].iou(&weak[d]);
        if c > gate {
            f64::INFINITY
        } else {
            c
        }
    });
    assign(&cost, gate).matches
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_weak_box_goes_to_the_track_it_overlaps_most_and_only_one() {
        let tracks = [
            BBox::new(0.0, 0.0, 40.0, 100.0),
            BBox::new(45.0, 0.0, 40.0, 100.0),
        ];
        let weak = [
            BBox::new(44.0, 5.0, 40.0, 100.0),  // the second track's person
            BBox::new(300.0, 0.0, 40.0, 100.0), // nobody's
        ];
        assert_eq!(match_weak(&tracks, &weak, 0.5), vec![(1, 0)]);
    }

    #[test]
    fn a_box_under_the_overlap_gate_is_left() {
        let tracks = [BBox::new(0.0, 0.0, 40.0, 100.0)];
        let weak = [BBox::new(25.0, 0.0, 40.0, 100.0)]; // IoU 0.23
        assert!(match_weak(&tracks, &weak, 0.5).is_empty());
        assert_eq!(match_weak(&tracks, &weak, 0.2), vec![(0, 0)]);
    }
}
