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

/// The values a cue's l can take when observed, [low, high].
pub fn cue_range(cues: &CuesConfig, c: Cue) -> (f64, f64) {
    match c {
        Cue::Hog => (-cues.hog.clamp, cues.hog.clamp),
        // Face: seen (1) or not (no evidence); skin, motion: fractions; shape: an NCC.
        Cue::Face | Cue::Skin | Cue::Motion => (0.0, 1.0),
        Cue::Shape => (-1.0, 1.0),
    }
}

/// True when no values of the `pending` cues (each unobserved or anywhere in its range)
/// can move the fused probability of `values` across `cfg.min_confidence`.
pub fn decided(
    values: &CueValues,
    weights: &[f64; super::cues::CUE_COUNT],
    pending: &[Cue],
    cues: &CuesConfig,
    cfg: &FusionConfig,
) -> bool {
    let logit = logit_of(values, weights, cfg);
    let (mut lo, mut hi) = (logit, logit);
    for &c in pending {
        let (a, b) = cue_range(cues, c);
        let w = weights[c as usize];
        // An unobserved cue adds 0, so 0 is always reachable.
        lo += (w * a).min(w * b).min(0.0);
        hi += (w * a).max(w * b).max(0.0);
    }
    let p = cfg.min_confidence;
    let threshold = (p / (1.0 - p)).ln();
    lo >= threshold || hi < threshold
}

fn logit_of(
    values: &CueValues,
    weights: &[f64; super::cues::CUE_COUNT],
    cfg: &FusionConfig,
) -> f64 {
    cfg.bias
        + values
            .0
            .iter()
            .zip(weights)
            .filter_map(|(v, w)| v.map(|l| w * l))
            .sum::<f64>()
}

/// The fused probability that the proposal is a person.
pub fn fuse(
    values: &CueValues,
    weights: &[f64; super::cues::CUE_COUNT],
    cfg: &FusionConfig,
) -> f64 {
    1.0 / (1.0 + (-logit_of(values, weights, cfg)).exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_cues_lower_nothing_and_evidence_moves_the_probability() {
        let w = weights(&CuesConfig::default());
        let cfg = FusionConfig::default();
        let none = fuse(&CueValues::default(), &w, &cfg);
        assert!((none - 1.0 / (1.0 + (-cfg.bias).exp())).abs() < 1e-12);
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

    #[test]
    fn decided_only_when_no_pending_cue_can_flip_the_decision() {
        // Fixed weights, so the cases below do not move with a refit of the defaults.
        let mut cues = CuesConfig::default();
        (cues.hog.weight, cues.skin.weight, cues.shape.weight) = (0.8, 0.5, 2.0);
        (cues.face.weight, cues.motion.weight) = (1.0, 0.5);
        let w = weights(&cues);
        let cfg = FusionConfig {
            bias: 0.0,
            ..FusionConfig::default()
        };
        let colour = [Cue::Hog, Cue::Face, Cue::Skin];
        // Nothing observed: HOG alone can go either way.
        assert!(!decided(&CueValues::default(), &w, &colour, &cues, &cfg));
        // A clear head-and-shoulders that moves: even the worst HOG cannot reject it.
        let mut sure = CueValues::default();
        sure.set(Cue::Shape, Some(0.9));
        sure.set(Cue::Motion, Some(1.0));
        assert!(decided(&sure, &w, &colour, &cues, &cfg));
        // Check against brute force: the extreme values of the pending cues.
        let mut worst = sure;
        worst.set(Cue::Hog, Some(-cues.hog.clamp));
        assert!(fuse(&worst, &w, &cfg) >= cfg.min_confidence);
        // A flat blob HOG rejects: neither a face nor skin can make it a person.
        let mut flat = CueValues::default();
        flat.set(Cue::Shape, Some(-1.0));
        flat.set(Cue::Hog, Some(-cues.hog.clamp));
        assert!(decided(&flat, &w, &colour[1..], &cues, &cfg));
        let mut best = flat;
        best.set(Cue::Face, Some(1.0));
        best.set(Cue::Skin, Some(1.0));
        assert!(fuse(&best, &w, &cfg) < cfg.min_confidence);
        // In between, the colour cues decide.
        let mut unsure = CueValues::default();
        unsure.set(Cue::Shape, Some(0.5));
        assert!(!decided(&unsure, &w, &colour, &cues, &cfg));
        assert!(decided(&unsure, &w, &[], &cues, &cfg));
    }
}
