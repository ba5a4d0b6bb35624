//! Skin cue: fraction of skin-coloured pixels (HSV range, median filtered) in the face
//! region, or in the head region when no face was found.

use super::patch::crop_resize_bgr;
use crate::people3d::config::SkinConfig;
use crate::Result;
use gs_core::{BBox, ColorImage};
use opencv::core::{self, Mat, Scalar};
use opencv::imgproc;
use opencv::prelude::*;

/// Side of the resampled region, pixels: enough for a median filter and a fraction.
const PATCH: i32 = 32;

/// Fraction of skin pixels in `region` of `img`.
pub fn skin_fraction(img: &ColorImage, region: &BBox, cfg: &SkinConfig) -> Result<f64> {
    if !region.is_valid() {
        return Ok(0.0);
    }
    let patch = crop_resize_bgr(img, region, PATCH, PATCH)?;
    let mut hsv = Mat::default();
    imgproc::cvt_color(&patch, &mut hsv, imgproc::COLOR_BGR2HSV, 0)?;
    let (lo, hi) = (cfg.hsv_low, cfg.hsv_high);
    let mut mask = Mat::default();
    core::in_range(
        &hsv,
        &Scalar::new(lo[0], lo[1], lo[2], 0.0),
        &Scalar::new(hi[0], hi[1], hi[2], 0.0),
        &mut mask,
    )?;
    let bytes = mask.data_bytes()?;
    // Apertures beyond twice the patch see only replicated borders: cap them there.
    let k = (cfg.median.clamp(1, 2 * PATCH + 1) | 1) as usize;
    let on = majority_count(bytes, PATCH as usize, k);
    Ok(on as f64 / (PATCH * PATCH) as f64)
}

/// Pixels left on by a `k` x `k` median filter (borders replicated, as OpenCV's
/// `medianBlur`) of a binary `side` x `side` mask. The median of 0/255 values is the
/// majority, so this counts windows with more than half their pixels on: the same result as
/// `medianBlur`, which took most of the cue's time on these small patches.
fn majority_count(mask: &[u8], side: usize, k: usize) -> usize {
    let r = (k / 2) as i64;
    let clamp = |v: i64| v.clamp(0, side as i64 - 1) as usize;
    // Per row, the count of on pixels in each horizontal window; then sum k rows.
    let mut rows = vec![0u32; side * side];
    for y in 0..side {
        for x in 0..side {
            rows[y * side + x] = (-r..=r)
                .map(|d| u32::from(mask[y * side + clamp(x as i64 + d)] != 0))
                .sum();
        }
    }
    let need = (k * k / 2 + 1) as u32;
    (0..side * side)
        .filter(|&i| {
            let (y, x) = ((i / side) as i64, i % side);
            let total: u32 = (-r..=r).map(|d| rows[clamp(y + d) * side + x]).sum();
            total >= need
        })
        .count()
}

/// The cue's l in [0, 1]: skin is evidence for a person, its absence (a back, a hood) is
/// none against.
pub fn likelihood(fraction: f64, cfg: &SkinConfig) -> f64 {
    (fraction / cfg.full_fraction.max(f64::EPSILON)).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uniform(rgb: [u8; 3]) -> ColorImage {
        let data = rgb.iter().copied().cycle().take(100 * 100 * 3).collect();
        ColorImage::new(100, 100, data).expect("img")
    }

    #[test]
    fn skin_tone_counts_and_blue_does_not() {
        let cfg = SkinConfig::default();
        let region = BBox::new(10.0, 10.0, 50.0, 50.0);
        // A typical skin tone: RGB (190, 130, 100) is H ~ 10, S ~ 120, V ~ 190 on OpenCV's scale.
        let skin = skin_fraction(&uniform([190, 130, 100]), &region, &cfg).expect("run");
        assert!(skin > 0.95, "skin {skin}");
        let blue = skin_fraction(&uniform([40, 60, 200]), &region, &cfg).expect("run");
        assert!(blue < 0.01, "blue {blue}");
        assert_eq!(likelihood(skin, &cfg), 1.0);
        assert_eq!(likelihood(0.0, &cfg), 0.0);
    }

    #[test]
    fn majority_filter_matches_opencv_median_blur() {
        let side = PATCH as usize;
        // A blob, a line and speckles, up to the borders.
        let mask: Vec<u8> = (0..side * side)
            .map(|i| {
                let (y, x) = (i / side, i % side);
                let blob = (x as i64 - 8).pow(2) + (y as i64 - 20).pow(2) < 40;
                let line = y == 3 || x == 30;
                let speck = (x * 7 + y * 13) % 11 == 0;
                if blob || line || speck {
                    255
                } else {
                    0
                }
            })
            .collect();
        let m = Mat::from_slice(&mask).expect("mat");
        let m = m
            .reshape(1, PATCH)
            .expect("reshape")
            .try_clone()
            .expect("clone");
        for k in [3usize, 5] {
            let mut out = Mat::default();
            imgproc::median_blur(&m, &mut out, k as i32).expect("median");
            let want = core::count_non_zero(&out).expect("count") as usize;
            assert_eq!(majority_count(&mask, side, k), want, "aperture {k}");
        }
    }

    #[test]
    fn median_filter_removes_speckles() {
        // Isolated skin pixels on a blue background: the median filter deletes them.
        let mut data = Vec::new();
        for i in 0..100 * 100 {
            let on = i % 7 == 0;
            data.extend_from_slice(if on { &[190, 130, 100] } else { &[40, 60, 200] });
        }
        let img = ColorImage::new(100, 100, data).expect("img");
        let cfg = SkinConfig::default();
        let f = skin_fraction(&img, &BBox::new(0.0, 0.0, 32.0, 32.0), &cfg).expect("run");
        assert!(f < 0.05, "speckles survived: {f}");
    }
}
