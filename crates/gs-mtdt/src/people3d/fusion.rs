//! Bayesian fusion of the cues (thesis Ch. 5): P(person | cues) ~ exp(sum_j w_j l_j),
//! normalised against the complementary hypothesis, i.e. a logistic of the weighted sum.
//! A cue that was not observed contributes l_j = 0 and so lowers nothing.

use super::config::{CuesConfig, FusionConfig};
use super::cues::{Cue, CueValues};

/// Each cue's weight, in cue index order (0 for a disabled cue).
pub fn weights(cues: &CuesConfig) -> [f64; super::cues::CUE_COUNT] {
    let w = |enabled: bool, weight: f64| if enabled { weight } else { 0.0 };
    let mut out = [0.0; super::cues::CUE_COUNT];
    out[Cue::Hog as usize] = w(cues.hog.enabled, cues.hog.weight);
    out[Cue::Face as usize] = w(cues.face.enabled, cues.face.weight);
    out[Cue::Skin as usize] = w(cues.skin.enabled, cues.skin.weight);
    out[Cue::Motion as usize] = w(cues.motion.enabled, cues.motion.weight);
    out[Cue::Shape as usize] = w(cues.shape.enabled, cues.shape.weight);
    out
}

/// The fused probability that the proposal is a person.
pub fn fuse(
    values: &CueValues,
    weights: &[f64; super::cues::CUE_COUNT],
    cfg: &FusionConfig,
) -> f64 {
    let logit: f64 = cfg.bias
        + values
            .0
            .iter()
            .zip(weights)
            .filter_map(|(v, w)| v.map(|l| w * l))
            .sum::<f64>();
    1.0 / (1.0 + (-logit).exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_cues_lower_nothing_and_evidence_moves_the_probability() {
        let w = weights(&CuesConfig::default());
        let cfg = FusionConfig::default();
        let none = fuse(&CueValues::default(), &w, &cfg);
        assert!((none - 0.5).abs() < 1e-12);
        let mut v = CueValues::default();
        v.set(Cue::Shape, Some(0.8));
        let shape_only = fuse(&v, &w, &cfg);
        assert!(shape_only > none);
        // A face adds evidence; no face (None) leaves it as it was.
        let mut with_face = v;
        with_face.set(Cue::Face, Some(1.0));
        assert!(fuse(&with_face, &w, &cfg) > shape_only);
        v.set(Cue::Face, None);
        assert_eq!(fuse(&v, &w, &cfg), shape_only);
        // Negative HOG evidence lowers it.
        v.set(Cue::Hog, Some(-2.0));
        assert!(fuse(&v, &w, &cfg) < shape_only);
        // The exp form: adding l to one cue multiplies the odds by exp(w l).
        let p0 = shape_only;
        let mut m = CueValues::default();
        m.set(Cue::Shape, Some(0.8));
        m.set(Cue::Motion, Some(1.0));
        let p1 = fuse(&m, &w, &cfg);
        let odds = |p: f64| p / (1.0 - p);
        let wm = crate::people3d::config::MotionConfig::default().weight;
        assert!((odds(p1) / odds(p0) - wm.exp()).abs() < 1e-9);
    }
}
