//! HOG full-body cue: OpenCV's Dalal-Triggs people SVM scored on the one 64x128 window that
//! the proposal projects to (no sliding-window search: that is what makes it cheap).
//! Chosen over PCL's HOG + SVM by measurement: see [`HogConfig`].

use super::patch::crop_resize_bgr;
use crate::people3d::config::HogConfig;
use crate::{MtdtError, Result};
use gs_core::{BBox, ColorImage};
use opencv::core::{Point, Size, Vector};
use opencv::objdetect::HOGDescriptor;
use opencv::prelude::*;

/// Detection window of the default people SVM.
const WIN: (i32, i32) = (64, 128);
/// In the 64x128 training windows a person is about 96 pixels tall.
const PERSON_FRACTION: f64 = 96.0 / 128.0;

/// The HOG cue with its SVM.
pub struct HogCue {
    cfg: HogConfig,
    hog: HOGDescriptor,
    weights: Vec<f32>,
    bias: f32,
}

impl std::fmt::Debug for HogCue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HogCue").field("cfg", &self.cfg).finish()
    }
}

impl HogCue {
    /// Loads OpenCV's default people detector.
    pub fn new(cfg: HogConfig) -> Result<Self> {
        let hog = HOGDescriptor::default()?;
        let svm = HOGDescriptor::get_default_people_detector()?.to_vec();
        let dim = hog.get_descriptor_size()?;
        if svm.len() != dim + 1 {
            return Err(MtdtError::Config(format!(
                "people SVM has {} coefficients, HOG descriptor {dim}",
                svm.len()
            )));
        }
        Ok(Self {
            cfg,
            hog,
            bias: svm[dim],
            weights: svm[..dim].to_vec(),
        })
    }

    /// The detection window around a person box (the person fills the SVM's 96 px).
    pub fn window(person: &BBox) -> BBox {
        let h = person.h / PERSON_FRACTION;
        let w = h * WIN.0 as f64 / WIN.1 as f64;
        let (cx, cy) = person.center();
        BBox::new(cx - w / 2.0, cy - h / 2.0, w, h)
    }

    /// The raw SVM score (positive = person) of the window around `person`.
    pub fn score(&self, img: &ColorImage, person: &BBox) -> Result<f64> {
        let patch = crop_resize_bgr(img, &Self::window(person), WIN.0, WIN.1)?;
        let mut desc = Vector::<f32>::new();
        self.hog.compute(
            &patch,
            &mut desc,
            Size::new(8, 8),
            Size::new(0, 0),
            &Vector::<Point>::new(),
        )?;
        if desc.len() != self.weights.len() {
            return Err(MtdtError::OpenCv(format!(
                "HOG gave {} values, expected {}",
                desc.len(),
                self.weights.len()
            )));
        }
        let dot: f32 = desc.iter().zip(&self.weights).map(|(d, w)| d * w).sum();
        Ok((dot + self.bias) as f64)
    }

    /// The cue's l: the score above the min confidence, clamped.
    pub fn likelihood(&self, score: f64) -> f64 {
        (score - self.cfg.min_confidence).clamp(-self.cfg.clamp, self.cfg.clamp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 640x480 scene: a grey background and a dark stick figure of `h` pixels at `x`.
    fn figure(h: usize) -> (ColorImage, BBox) {
        let (w, hh) = (640usize, 480usize);
        let mut data = vec![170u8; w * hh * 3];
        let top = 100;
        let cx = 320i64;
        let mut put = |x: i64, y: i64| {
            if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < hh {
                let i = (y as usize * w + x as usize) * 3;
                data[i..i + 3].copy_from_slice(&[40, 40, 50]);
            }
        };
        let head = h as i64 / 8;
        for y in 0..h as i64 {
            let half = if y < head {
                head / 2
            } else if y < h as i64 / 2 {
                h as i64 / 7
            } else {
                // Two legs.
                let off = (y - h as i64 / 2) / 5 + 3;
                for dx in -3..=3 {
                    put(cx - off + dx, top + y);
                    put(cx + off + dx, top + y);
                }
                continue;
            };
            for dx in -half..=half {
                put(cx + dx, top + y);
            }
        }
        let bbox = BBox::new(
            cx as f64 - h as f64 / 4.0,
            top as f64,
            h as f64 / 2.0,
            h as f64,
        );
        (ColorImage::new(640, 480, data).expect("img"), bbox)
    }

    #[test]
    fn person_shape_scores_above_a_blank_wall() {
        let cue = HogCue::new(HogConfig::default()).expect("svm");
        let (img, bbox) = figure(240);
        let person = cue.score(&img, &bbox).expect("score");
        let blank = ColorImage::new(640, 480, vec![170; 640 * 480 * 3]).expect("img");
        let wall = cue.score(&blank, &bbox).expect("score");
        assert!(person > wall + 0.5, "person {person}, wall {wall}");
        let cfg = HogConfig::default();
        assert_eq!(cue.likelihood(100.0), cfg.clamp);
        assert_eq!(cue.likelihood(-100.0), -cfg.clamp);
        assert_eq!(cue.likelihood(cfg.min_confidence), 0.0);
    }
}
