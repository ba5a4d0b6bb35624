//! Re-identification of lost people: a confirmed track that track management deleted is
//! remembered for a while, and a new detection that looks like it (colour histogram) and is
//! where it could have walked to gives its id back instead of starting a new identity.

use crate::appearance::Histogram;
use gs_core::{BBox, TrackId};
use serde::{Deserialize, Serialize};

/// Re-identification parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ReidConfig {
    /// Give ids back at all.
    pub enabled: bool,
    /// Frames after its last detection during which a deleted track can be re-identified.
    pub window: u32,
    /// Largest Bhattacharyya distance between the track's and the detection's histograms.
    pub gate: f64,
    /// Search radius at the moment of loss, in box heights of the lost person.
    pub base_radius: f64,
    /// Growth of the search radius per frame since the last detection, in box heights
    /// (walking ~1.5 m/s at 10 fps is ~0.09 heights of a 1.7 m person per frame).
    pub speed: f64,
    /// While the camera moves, also give a confirmed track still coasting (not yet
    /// deleted) its id back: a person back from behind someone is where they were, but the
    /// moving camera's prediction has drifted off them, and a new identity would start. Apart
    /// from `enabled`: on PETS09's still camera it swapped people (see docs/BENCHMARKS.md).
    pub coasting: bool,
    /// Largest Bhattacharyya distance for a coasting track: a person coming out from behind
    /// someone shows only part of their clothes (measured 0.40-0.58 for the right person).
    pub coasting_gate: f64,
}

impl Default for ReidConfig {
    fn default() -> Self {
        Self {
            // Off by default: on PETS09 it gave ids back to the wrong person as often as to
            // the right one (IDF1 0.757 -> 0.693 at equal ID switches); see docs/BENCHMARKS.md.
            enabled: false,
            window: 100,
            gate: 0.35,
            base_radius: 0.5,
            speed: 0.1,
            coasting: true,
            coasting_gate: 0.6,
        }
    }
}

impl ReidConfig {
    /// `window` and `speed` (per frame at `reference_fps`) at the stream's `frame_rate`: the
    /// same time and the same walking speed.
    pub fn at_frame_rate(&self, reference_fps: f64, frame_rate: Option<f64>) -> Self {
        match frame_rate {
            Some(f) if f.is_finite() && f > 0.0 && reference_fps > 0.0 => {
                let r = f / reference_fps;
                Self {
                    window: (f64::from(self.window) * r).round() as u32,
                    speed: self.speed / r,
                    ..self.clone()
                }
            }
            _ => self.clone(),
        }
    }

    /// The rule for coasting tracks: on, with the coasting gate.
    pub fn for_coasting(&self) -> Self {
        Self {
            enabled: true,
            gate: self.coasting_gate,
            ..self.clone()
        }
    }
}

/// A deleted confirmed track, remembered for re-identification.
#[derive(Debug, Clone)]
struct Lost {
    id: TrackId,
    bbox: BBox,
    appearance: Histogram,
    last_seen: u64,
}

/// Recently deleted confirmed tracks.
#[derive(Debug, Clone, Default)]
pub struct LostTracks {
    lost: Vec<Lost>,
}

impl LostTracks {
    /// Remembers a deleted track last seen at frame `last_seen` with box `bbox`.
    pub fn remember(&mut self, id: TrackId, bbox: BBox, appearance: Histogram, last_seen: u64) {
        self.lost.push(Lost {
            id,
            bbox,
            appearance,
            last_seen,
        });
    }

    /// Number of remembered tracks.
    pub fn len(&self) -> usize {
        self.lost.len()
    }

    /// True when nothing is remembered.
    pub fn is_empty(&self) -> bool {
        self.lost.is_empty()
    }

    /// Forgets tracks last seen more than the window before `now`.
    pub fn expire(&mut self, now: u64, cfg: &ReidConfig) {
        self.lost
            .retain(|l| now.saturating_sub(l.last_seen) <= u64::from(cfg.window));
    }

    /// For each candidate (box, histogram) at frame `now`, the id it takes back, if any; each
    /// remembered track is given to at most one candidate, best matches first, and forgotten.
    pub fn reidentify(
        &mut self,
        now: u64,
        candidates: &[(BBox, Option<&Histogram>)],
        cfg: &ReidConfig,
    ) -> Vec<Option<TrackId>> {
        let mut out = vec![None; candidates.len()];
        if !cfg.enabled || self.lost.is_empty() {
            return out;
        }
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (ci, (bbox, hist)) in candidates.iter().enumerate() {
            let Some(hist) = hist else { continue };
            for (li, l) in self.lost.iter().enumerate() {
                let gap = now.saturating_sub(l.last_seen) as f64;
                let radius = l.bbox.h * (cfg.base_radius + cfg.speed * gap);
                let (cx, cy) = bbox.center();
                let (lx, ly) = l.bbox.center();
                let d = l.appearance.distance(hist);
                if (cx - lx).hypot(cy - ly) <= radius && d <= cfg.gate {
                    pairs.push((d, ci, li));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut taken = vec![false; self.lost.len()];
        for (_, ci, li) in pairs {
            if out[ci].is_none() && !taken[li] {
                out[ci] = Some(self.lost[li].id);
                taken[li] = true;
            }
        }
        let mut i = 0;
        self.lost.retain(|_| {
            i += 1;
            !taken[i - 1]
        });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn h(v: &[f32]) -> Histogram {
        Histogram(v.to_vec())
    }

    #[test]
    fn gives_id_back_to_the_look_alike_within_reach() {
        let cfg = ReidConfig {
            enabled: true,
            ..ReidConfig::default()
        };
        let mut lost = LostTracks::default();
        let person = BBox::new(100.0, 100.0, 30.0, 80.0);
        lost.remember(TrackId(7), person, h(&[1.0, 0.0]), 10);
        // 10 frames later: radius 80 * (0.5 + 1.0) = 120 px.
        let near_other = BBox::new(150.0, 100.0, 30.0, 80.0);
        let near_same = BBox::new(160.0, 110.0, 30.0, 80.0);
        let far_same = BBox::new(400.0, 100.0, 30.0, 80.0);
        let red = h(&[1.0, 0.0]);
        let blue = h(&[0.0, 1.0]);
        let got = lost.reidentify(
            20,
            &[
                (near_other, Some(&blue)),
                (far_same, Some(&red)),
                (near_same, Some(&red)),
            ],
            &cfg,
        );
        assert_eq!(got, vec![None, None, Some(TrackId(7))]);
        assert!(lost.is_empty(), "an id is given back once");
        lost.remember(TrackId(8), person, h(&[1.0, 0.0]), 10);
        let off = lost.reidentify(11, &[(person, Some(&red))], &ReidConfig::default());
        assert_eq!(off, vec![None], "disabled by default");
    }

    #[test]
    fn forgets_after_the_window() {
        let cfg = ReidConfig::default();
        let mut lost = LostTracks::default();
        lost.remember(TrackId(1), BBox::new(0.0, 0.0, 10.0, 20.0), h(&[1.0]), 5);
        lost.expire(5 + u64::from(cfg.window), &cfg);
        assert_eq!(lost.len(), 1);
        lost.expire(6 + u64::from(cfg.window), &cfg);
        assert!(lost.is_empty());
    }
}
