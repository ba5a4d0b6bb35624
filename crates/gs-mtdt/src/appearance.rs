//! Colour appearance of people (thesis Ch. 5): an HSV colour histogram of the torso and legs
//! of each box, compared by the Bhattacharyya distance and kept per track as a running average.

use crate::Result;
use gs_core::BBox;
use opencv::core::{Mat, Rect, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use serde::{Deserialize, Serialize};

/// OpenCV's 8-bit hue range (degrees / 2).
const HUE_RANGE: f32 = 180.0;
/// Range of 8-bit saturation and value.
const BYTE_RANGE: f32 = 256.0;
/// Parts smaller than this many pixels give no histogram (too few pixels to trust).
const MIN_PART_PIXELS: i32 = 16;

/// How colour histograms are taken from a box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AppearanceConfig {
    /// Compute histograms and use them in the association cost.
    pub enabled: bool,
    /// Bins of hue, saturation and value.
    pub bins: [i32; 3],
    /// Horizontal band of the box sampled, as fractions of its width (drops background).
    pub x_band: (f64, f64),
    /// Vertical bands (fractions of the box height), each its own histogram: torso, legs.
    pub parts: Vec<(f64, f64)>,
}

impl Default for AppearanceConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            bins: [8, 4, 4],
            x_band: (0.25, 0.75),
            parts: vec![(0.15, 0.5), (0.5, 0.85)],
        }
    }
}

/// How appearance enters the tracker's association and re-identification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AppearanceCost {
    /// Weight of the Bhattacharyya distance (0..1) added to the Kalman cost.
    pub weight: f64,
    /// Distance that neither favours nor penalises a pair: `weight * (d - neutral)` is added,
    /// so a look-alike costs less and a stranger more without moving the non-assignment gate
    /// (between the typical distances of a person to itself, ~0.3, and to others, ~0.55).
    pub neutral: f64,
    /// Pairs more distant than this are never matched.
    pub gate: f64,
    /// Weight of a new observation in the track's running-average histogram.
    pub update_rate: f64,
}

impl Default for AppearanceCost {
    fn default() -> Self {
        Self {
            weight: 20.0,
            neutral: 0.4,
            gate: 0.7,
            update_rate: 0.1,
        }
    }
}

/// A normalised colour histogram (bins of all parts, summing to 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram(pub Vec<f32>);

impl Histogram {
    /// Bhattacharyya distance `sqrt(1 - sum sqrt(p q))` in 0..1 (OpenCV's HISTCMP_BHATTACHARYYA
    /// for normalised histograms); histograms of different lengths are maximally distant.
    pub fn distance(&self, other: &Histogram) -> f64 {
        if self.0.len() != other.0.len() {
            return 1.0;
        }
        let bc: f64 = self
            .0
            .iter()
            .zip(&other.0)
            .map(|(a, b)| (f64::from(*a) * f64::from(*b)).sqrt())
            .sum();
        (1.0 - bc).max(0.0).sqrt()
    }

    /// Running average: moves towards `obs` by `rate` (0 keeps, 1 replaces).
    pub fn blend(&mut self, obs: &Histogram, rate: f64) {
        if self.0.len() != obs.0.len() {
            *self = obs.clone();
            return;
        }
        let r = rate.clamp(0.0, 1.0) as f32;
        for (a, b) in self.0.iter_mut().zip(&obs.0) {
            *a = (1.0 - r) * *a + r * *b;
        }
    }
}

/// Takes colour histograms of boxes from one frame.
pub struct AppearanceExtractor {
    cfg: AppearanceConfig,
    hsv: Mat,
}

impl AppearanceExtractor {
    /// An extractor with `cfg`.
    pub fn new(cfg: AppearanceConfig) -> Self {
        Self {
            cfg,
            hsv: Mat::default(),
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &AppearanceConfig {
        &self.cfg
    }

    /// One histogram per box of the BGR frame (`None` for boxes too small or outside it).
    pub fn histograms(&mut self, bgr: &Mat, boxes: &[BBox]) -> Result<Vec<Option<Histogram>>> {
        if bgr.empty() || boxes.is_empty() {
            return Ok(vec![None; boxes.len()]);
        }
        boxes.iter().map(|b| self.histogram_of(bgr, b)).collect()
    }

    /// Only the sampled parts are converted to HSV (a few boxes cover little of the frame).
    fn histogram_of(&mut self, bgr: &Mat, b: &BBox) -> Result<Option<Histogram>> {
        let c = &self.cfg;
        let per_part: usize = c.bins.iter().map(|&n| n.max(1) as usize).product();
        let mut out = Vec::with_capacity(per_part * c.parts.len());
        let weight = 1.0 / c.parts.len().max(1) as f32;
        for &(top, bottom) in &c.parts {
            let band = BBox::new(
                b.x + c.x_band.0 * b.w,
                b.y + top * b.h,
                (c.x_band.1 - c.x_band.0) * b.w,
                (bottom - top) * b.h,
            );
            let Some(rect) = clip(&band, bgr.cols(), bgr.rows()) else {
                return Ok(None);
            };
            let part = Mat::roi(bgr, rect)?;
            imgproc::cvt_color_def(&part, &mut self.hsv, imgproc::COLOR_BGR2HSV)?;
            let h = hsv_histogram(self.hsv.try_clone()?, c.bins)?;
            let total: f32 = h.iter().sum();
            if total <= 0.0 {
                return Ok(None);
            }
            out.extend(h.iter().map(|v| v / total * weight));
        }
        Ok((!out.is_empty()).then_some(Histogram(out)))
    }
}

/// The pixel rectangle of `b` inside a `w` x `h` image, `None` when too small.
fn clip(b: &BBox, w: i32, h: i32) -> Option<Rect> {
    let x0 = b.x.round().max(0.0) as i32;
    let y0 = b.y.round().max(0.0) as i32;
    let x1 = ((b.x + b.w).round() as i32).min(w);
    let y1 = ((b.y + b.h).round() as i32).min(h);
    let r = Rect::new(x0, y0, x1 - x0, y1 - y0);
    (r.width > 0 && r.height > 0 && r.area() >= MIN_PART_PIXELS).then_some(r)
}

/// Dense 3D HSV histogram of an 8-bit HSV image, flattened (hue slowest).
fn hsv_histogram(hsv: Mat, bins: [i32; 3]) -> Result<Vec<f32>> {
    let mut images: Vector<Mat> = Vector::new();
    images.push(hsv);
    let mut hist = Mat::default();
    imgproc::calc_hist(
        &images,
        &Vector::from_slice(&[0, 1, 2]),
        &opencv::core::no_array(),
        &mut hist,
        &Vector::from_slice(&bins.map(|n| n.max(1))),
        &Vector::from_slice(&[0.0, HUE_RANGE, 0.0, BYTE_RANGE, 0.0, BYTE_RANGE]),
        false,
    )?;
    Ok(hist.data_typed::<f32>()?.to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Scalar, CV_8UC3};

    /// A grey frame with two people-sized boxes: red shirt / blue trousers and green / grey.
    fn scene() -> (Mat, BBox, BBox) {
        let mut m =
            Mat::new_rows_cols_with_default(200, 200, CV_8UC3, Scalar::all(128.0)).expect("mat");
        let paint = |m: &mut Mat, r: Rect, bgr: (f64, f64, f64)| {
            imgproc::rectangle(
                m,
                r,
                Scalar::new(bgr.0, bgr.1, bgr.2, 0.0),
                imgproc::FILLED,
                imgproc::LINE_8,
                0,
            )
            .expect("draw");
        };
        paint(&mut m, Rect::new(20, 20, 30, 40), (0.0, 0.0, 220.0));
        paint(&mut m, Rect::new(20, 60, 30, 40), (200.0, 30.0, 30.0));
        paint(&mut m, Rect::new(120, 20, 30, 40), (30.0, 200.0, 30.0));
        paint(&mut m, Rect::new(120, 60, 30, 40), (90.0, 90.0, 90.0));
        let a = BBox::new(20.0, 10.0, 30.0, 100.0);
        let b = BBox::new(120.0, 10.0, 30.0, 100.0);
        (m, a, b)
    }

    #[test]
    fn same_person_is_close_different_is_far() {
        let (m, a, b) = scene();
        let mut ex = AppearanceExtractor::new(AppearanceConfig::default());
        let shifted = BBox::new(a.x + 2.0, a.y + 1.0, a.w, a.h);
        let h = ex.histograms(&m, &[a, b, shifted]).expect("hist");
        let (ha, hb, hs) = (
            h[0].as_ref().expect("a"),
            h[1].as_ref().expect("b"),
            h[2].as_ref().expect("s"),
        );
        assert!((ha.0.iter().sum::<f32>() - 1.0).abs() < 1e-4);
        assert!(ha.distance(ha) < 1e-3);
        assert!(ha.distance(hs) < 0.3, "{}", ha.distance(hs));
        assert!(ha.distance(hb) > 0.9, "{}", ha.distance(hb));
    }

    #[test]
    fn torso_and_legs_are_told_apart() {
        // Same colours, swapped between torso and legs: a whole-box histogram would match.
        let (mut m, a, _) = scene();
        let mut ex = AppearanceExtractor::new(AppearanceConfig::default());
        let before = ex.histograms(&m, &[a]).expect("h")[0].clone().expect("a");
        let torso = Mat::roi(&m, Rect::new(20, 20, 30, 40))
            .expect("roi")
            .try_clone()
            .expect("clone");
        let legs = Mat::roi(&m, Rect::new(20, 60, 30, 40))
            .expect("roi")
            .try_clone()
            .expect("clone");
        legs.copy_to(&mut Mat::roi_mut(&mut m, Rect::new(20, 20, 30, 40)).expect("roi"))
            .expect("copy");
        torso
            .copy_to(&mut Mat::roi_mut(&mut m, Rect::new(20, 60, 30, 40)).expect("roi"))
            .expect("copy");
        let after = ex.histograms(&m, &[a]).expect("h")[0].clone().expect("a");
        assert!(before.distance(&after) > 0.5, "{}", before.distance(&after));
    }

    #[test]
    fn outside_or_tiny_boxes_have_no_histogram() {
        let (m, _, _) = scene();
        let mut ex = AppearanceExtractor::new(AppearanceConfig::default());
        let h = ex
            .histograms(
                &m,
                &[
                    BBox::new(500.0, 500.0, 30.0, 80.0),
                    BBox::new(10.0, 10.0, 2.0, 4.0),
                ],
            )
            .expect("hist");
        assert!(h.iter().all(Option::is_none));
    }

    #[test]
    fn blend_is_a_running_average() {
        let mut a = Histogram(vec![1.0, 0.0]);
        a.blend(&Histogram(vec![0.0, 1.0]), 0.25);
        assert_eq!(a, Histogram(vec![0.75, 0.25]));
        assert_eq!(a.distance(&Histogram(vec![1.0])), 1.0);
    }
}
