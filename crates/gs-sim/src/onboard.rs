//! The drone's own person detector, simulated: what an onboard network would send as
//! `Frame.detections` for the people it sees, with the faults of one (boxes off by a few
//! pixels, people missed now and then, a false box on clutter), seeded per frame.

use crate::noise::NoiseRng;
use crate::simulator::SimFrame;
use gs_core::BBox;

/// How good the onboard detector is.
#[derive(Debug, Clone, PartialEq)]
pub struct OnboardDetector {
    /// People less visible than this are not detected.
    pub min_visibility: f64,
    /// People smaller than this (box height, pixels) are not detected.
    pub min_height_px: f64,
    /// Standard deviation of each box edge, pixels.
    pub edge_sigma_px: f64,
    /// Probability of missing a person it could see, per frame.
    pub miss_rate: f64,
    /// Probability of one false box (a bush, a bag) per frame.
    pub false_rate: f64,
    /// Seed of its faults.
    pub seed: u64,
}

impl Default for OnboardDetector {
    fn default() -> Self {
        Self {
            min_visibility: 0.4,
            min_height_px: 6.0,
            edge_sigma_px: 1.5,
            miss_rate: 0.15,
            false_rate: 0.05,
            seed: 0x0b0a,
        }
    }
}

/// Score an onboard detector gives its true boxes (a false one gets less).
const TRUE_SCORE: f64 = 0.8;
/// Score of a false box.
const FALSE_SCORE: f64 = 0.55;
/// A false box's size, pixels (small, like a person far away).
const FALSE_BOX_PX: [f64; 2] = [10.0, 16.0];

impl OnboardDetector {
    /// The boxes (left, top, width, height) and scores it sends for frame `index`.
    pub fn detect(&self, f: &SimFrame, index: usize) -> Vec<(BBox, f64)> {
        let mut rng = NoiseRng::for_frame(self.seed, index);
        let mut out = Vec::new();
        for p in &f.people {
            let Some(b) = p.bbox else { continue };
            // Draw every person's noise so one person's luck does not shift another's.
            let (miss, e) = (
                rng.uniform(),
                [rng.gauss(), rng.gauss(), rng.gauss(), rng.gauss()],
            );
            if p.visibility < self.min_visibility
                || b.h < self.min_height_px
                || miss < self.miss_rate
            {
                continue;
            }
            let s = self.edge_sigma_px;
            let (x0, y0) = (b.x + s * e[0], b.y + s * e[1]);
            let (x1, y1) = (b.x + b.w + s * e[2], b.y + b.h + s * e[3]);
            if x1 > x0 + 1.0 && y1 > y0 + 1.0 {
                out.push((BBox::new(x0, y0, x1 - x0, y1 - y0), TRUE_SCORE));
            }
        }
        if rng.uniform() < self.false_rate {
            let k = &f.frame.color;
            let (x, y) = (
                rng.uniform() * (k.width as f64 - FALSE_BOX_PX[0]),
                rng.uniform() * (k.height as f64 - FALSE_BOX_PX[1]),
            );
            out.push((
                BBox::new(x, y, FALSE_BOX_PX[0], FALSE_BOX_PX[1]),
                FALSE_SCORE,
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{SimConfig, Simulator};

    #[test]
    fn it_finds_most_visible_people_near_their_true_boxes_and_misses_some() {
        let sim = Simulator::new(SimConfig::aerial().scaled(0.5)).expect("sim");
        let det = OnboardDetector::default();
        let (mut visible, mut found) = (0, 0);
        for i in (0..sim.len()).step_by(30) {
            let f = sim.render(i).expect("render");
            let boxes = det.detect(&f, i);
            assert_eq!(boxes, det.detect(&f, i), "seeded");
            for p in f.people.iter().filter(|p| p.visibility >= 0.4) {
                let Some(b) = p.bbox.filter(|b| b.h >= 6.0) else {
                    continue;
                };
                visible += 1;
                found += usize::from(boxes.iter().any(|(d, _)| d.iou(&b) > 0.3));
            }
        }
        let recall = found as f64 / visible.max(1) as f64;
        assert!(visible > 50, "{visible}");
        assert!(recall > 0.7 && recall < 0.95, "recall {recall}");
    }
}
