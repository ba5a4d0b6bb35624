//! Colour-histogram appearance of a person (hue-saturation, from its voxels' colours), used
//! to recover a lost track's id and to break ties in association.

use serde::{Deserialize, Serialize};

/// Hue bins.
const HUE_BINS: usize = 8;
/// Saturation bins.
const SAT_BINS: usize = 4;
/// Below this saturation or value, hue is noise: such colours go to the grey bins by value.
const GREY_LIMIT: f32 = 0.15;
/// Grey bins (by value).
const GREY_BINS: usize = 4;
/// Total bins.
pub const BINS: usize = HUE_BINS * SAT_BINS + GREY_BINS;

/// A normalised colour histogram (sums to 1, or all zeros when empty).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Appearance(pub Vec<f32>);

impl Appearance {
    /// The histogram of `colours` (RGB), each weighted by `weights` (e.g. points per voxel).
    pub fn from_colours<'a>(colours: impl Iterator<Item = (&'a [u8; 3], f32)>) -> Self {
        let mut h = vec![0.0f32; BINS];
        for (rgb, w) in colours {
            h[bin(rgb)] += w;
        }
        let total: f32 = h.iter().sum();
        if total > 0.0 {
            h.iter_mut().for_each(|v| *v /= total);
        }
        Self(h)
    }

    /// Bhattacharyya distance sqrt(1 - sum sqrt(p q)) in [0, 1]; 1 when either is empty.
    pub fn distance(&self, o: &Appearance) -> f64 {
        let bc: f32 = self.0.iter().zip(&o.0).map(|(a, b)| (a * b).sqrt()).sum();
        if bc <= 0.0 {
            return 1.0;
        }
        (1.0 - bc.min(1.0) as f64).sqrt()
    }

    /// Running blend towards `o` with weight `alpha` (appearance drifts with lighting).
    pub fn blend(&mut self, o: &Appearance, alpha: f32) {
        for (a, b) in self.0.iter_mut().zip(&o.0) {
            *a = (1.0 - alpha) * *a + alpha * b;
        }
    }
}

fn bin(rgb: &[u8; 3]) -> usize {
    let [r, g, b] = rgb.map(|c| c as f32 / 255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let s = if max > 0.0 { (max - min) / max } else { 0.0 };
    if s < GREY_LIMIT || max < GREY_LIMIT {
        let vb = ((max * GREY_BINS as f32) as usize).min(GREY_BINS - 1);
        return HUE_BINS * SAT_BINS + vb;
    }
    let d = max - min;
    let h = if max == r {
        ((g - b) / d).rem_euclid(6.0)
    } else if max == g {
        (b - r) / d + 2.0
    } else {
        (r - g) / d + 4.0
    } / 6.0;
    let hb = ((h * HUE_BINS as f32) as usize).min(HUE_BINS - 1);
    let sb = ((s * SAT_BINS as f32) as usize).min(SAT_BINS - 1);
    hb * SAT_BINS + sb
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_clothes_are_close_and_different_clothes_far() {
        let red_blue = [[200u8, 30, 30], [30, 30, 200]];
        let green = [[30u8, 200, 30], [20, 20, 20]];
        let a = Appearance::from_colours(red_blue.iter().map(|c| (c, 1.0)));
        let b = Appearance::from_colours(red_blue.iter().rev().map(|c| (c, 1.0)));
        let c = Appearance::from_colours(green.iter().map(|c| (c, 1.0)));
        assert!(a.distance(&b) < 1e-3);
        assert!(a.distance(&c) > 0.9);
        let empty = Appearance::from_colours(std::iter::empty());
        assert_eq!(a.distance(&empty), 1.0);
        let mut m = a.clone();
        m.blend(&c, 0.5);
        assert!(m.distance(&a) < a.distance(&c));
    }
}
