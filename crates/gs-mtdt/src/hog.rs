//! Person evidence: OpenCV's HOG people detector (Dalal-Triggs, INRIA 64x128 window) run
//! only inside regions of interest (motion blobs, predicted tracks), upscaled so that the
//! small people of a surveillance view fill the window, with each window shrunk to the person
//! inside it by the window's own geometry.

use crate::Result;
use gs_core::{BBox, Detection2D};
use opencv::core::{Mat, Rect, Size, Vector};
use opencv::imgproc;
use opencv::objdetect::HOGDescriptor;
use opencv::prelude::*;
use serde::{Deserialize, Serialize};

/// The people detector's window, pixels.
pub const WINDOW: (f64, f64) = (64.0, 128.0);
/// Margin around the person in the INRIA training windows (16 px each side of 64x128).
pub const WINDOW_MARGIN: f64 = 16.0;
/// Fixed ROI upscale: people 60-110 px tall become 96-176 px, the window's person and up.
pub const DEFAULT_UPSCALE: f64 = 1.6;
/// Source label of HOG detections.
pub const SOURCE: &str = "hog";

/// HOG parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct HogConfig {
    /// Fixed upscale of each ROI (people 60-110 px tall need ~1.6 for 96 px); `None`: chosen
    /// per ROI from its seeds' heights so that only the scales that matter are scanned.
    pub upscale: Option<f64>,
    /// Smallest expected person height as a fraction of a seed box's height (adaptive scale).
    pub seed_height_low: f64,
    /// Largest expected person height as a fraction of a seed box's height (adaptive scale).
    pub seed_height_high: f64,
    /// Bounds of the adaptive upscale.
    pub upscale_range: (f64, f64),
    /// SVM hit threshold.
    pub hit_threshold: f64,
    /// Window stride, pixels (in the upscaled ROI).
    pub win_stride: i32,
    /// Pyramid scale step.
    pub scale_step: f64,
    /// Pyramid levels at most (the scales that matter for the expected person sizes: 7 levels
    /// of 1.1 from the 1.6 upscale cover people 60-107 px tall).
    pub max_levels: i32,
    /// Minimum neighbours for OpenCV's window grouping.
    pub group_threshold: f64,
    /// ROI margin around a blob or predicted box, as a fraction of its height.
    pub roi_margin: f64,
    /// Overlap above which two person boxes are the same person (non-maximum suppression).
    pub nms_iou: f64,
    /// Minimum score of a kept detection (SVM margin).
    pub min_score: f64,
    /// Merge overlapping regions only where that scans no more pixels than apart.
    pub cheap_merge: bool,
}

impl Default for HogConfig {
    fn default() -> Self {
        Self {
            upscale: Some(DEFAULT_UPSCALE),
            seed_height_low: 0.75,
            seed_height_high: 1.2,
            upscale_range: (0.5, 3.0),
            hit_threshold: 0.0,
            win_stride: 8,
            scale_step: 1.1,
            max_levels: 7,
            group_threshold: 2.0,
            roi_margin: 0.25,
            nms_iou: 0.4,
            min_score: 0.0,
            cheap_merge: true,
        }
    }
}

/// The person box inside a detection window, by the window's training geometry.
pub fn shrink_window(w: &BBox) -> BBox {
    let fx = WINDOW_MARGIN / WINDOW.0;
    let fy = WINDOW_MARGIN / WINDOW.1;
    BBox::new(
        w.x + fx * w.w,
        w.y + fy * w.h,
        w.w * (1.0 - 2.0 * fx),
        w.h * (1.0 - 2.0 * fy),
    )
}

/// Height of the person inside the detection window, pixels.
pub const WINDOW_PERSON_H: f64 = WINDOW.1 - 2.0 * WINDOW_MARGIN;

/// A region to scan, with the range of seed heights that led to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Roi {
    /// Image rectangle.
    pub rect: Rect,
    /// Smallest seed height inside, pixels.
    pub min_h: f64,
    /// Largest seed height inside, pixels.
    pub max_h: f64,
}

/// Grows `b` by `margin` of its height on every side, with room for at least one window
/// at `upscale`, inside the image; `None` when nothing is left.
fn roi_of(b: &BBox, margin: f64, upscale: f64, img: (i32, i32)) -> Option<Rect> {
    let m = margin * b.h;
    let min_w = WINDOW.0 / upscale + 2.0;
    let min_h = WINDOW.1 / upscale + 2.0;
    let (cx, cy) = b.center();
    let w = (b.w + 2.0 * m).max(min_w);
    let h = (b.h + 2.0 * m).max(min_h);
    // Shift (rather than cut) a ROI at the border so that it still holds a window.
    let x0 = (cx - w / 2.0).min(img.0 as f64 - w).floor().max(0.0) as i32;
    let y0 = (cy - h / 2.0).min(img.1 as f64 - h).floor().max(0.0) as i32;
    let x1 = ((x0 as f64 + w).ceil() as i32).min(img.0);
    let y1 = ((y0 as f64 + h).ceil() as i32).min(img.1);
    (x1 - x0 >= min_w as i32 && y1 - y0 >= min_h as i32)
        .then(|| Rect::new(x0, y0, x1 - x0, y1 - y0))
}

/// Merges overlapping regions until none overlap (so no pixel is scanned twice).
pub fn merge_rois(rois: Vec<Roi>) -> Vec<Roi> {
    merge_rois_if(rois, |a, b| (a & b).area() > 0)
}

/// Merges overlapping regions only where their bounding rectangle is no larger than the two
/// apart (scanning the union then costs no more than scanning both; diagonal neighbours,
/// whose union would add empty corners, are scanned separately).
pub fn merge_rois_cheaply(rois: Vec<Roi>) -> Vec<Roi> {
    merge_rois_if(rois, |a, b| {
        (a & b).area() > 0 && (a | b).area() <= a.area() + b.area()
    })
}

fn merge_rois_if(mut rois: Vec<Roi>, merge: impl Fn(Rect, Rect) -> bool) -> Vec<Roi> {
    loop {
        let mut merged = false;
        'outer: for i in 0..rois.len() {
            for j in i + 1..rois.len() {
                if merge(rois[i].rect, rois[j].rect) {
                    let u = Roi {
                        rect: rois[i].rect | rois[j].rect,
                        min_h: rois[i].min_h.min(rois[j].min_h),
                        max_h: rois[i].max_h.max(rois[j].max_h),
                    };
                    rois[i] = u;
                    rois.swap_remove(j);
                    merged = true;
                    break 'outer;
                }
            }
        }
        if !merged {
            return rois;
        }
    }
}

/// Greedy non-maximum suppression by score.
pub fn nms(mut dets: Vec<Detection2D>, iou: f64) -> Vec<Detection2D> {
    dets.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut keep: Vec<Detection2D> = Vec::new();
    for d in dets {
        if keep.iter().all(|k| k.bbox.iou(&d.bbox) <= iou) {
            keep.push(d);
        }
    }
    keep
}

/// HOG people detection restricted to regions of interest.
pub struct HogPeople {
    cfg: HogConfig,
    hog: HOGDescriptor,
}

impl HogPeople {
    /// The default people detector of OpenCV.
    pub fn new(cfg: HogConfig) -> Result<Self> {
        let mut hog = HOGDescriptor::default()?;
        hog.set_svm_detector(HOGDescriptor::get_default_people_detector()?);
        hog.set_nlevels(cfg.max_levels);
        Ok(Self { cfg, hog })
    }

    /// The configuration in use.
    pub fn config(&self) -> &HogConfig {
        &self.cfg
    }

    /// Upscale and pyramid levels for a region: its smallest expected person fills the
    /// window at level 0 and its largest is reached by the last level.
    fn scales_for(&self, roi: &Roi) -> (f64, i32) {
        let c = &self.cfg;
        if let Some(u) = c.upscale {
            return (u, c.max_levels);
        }
        let lo = (roi.min_h * c.seed_height_low).max(1.0);
        let hi = (roi.max_h * c.seed_height_high).max(lo);
        let u = (WINDOW_PERSON_H / lo).clamp(c.upscale_range.0, c.upscale_range.1);
        let levels =
            ((hi * u / WINDOW_PERSON_H).max(1.0).ln() / c.scale_step.ln()).ceil() as i32 + 1;
        (u, levels.clamp(1, c.max_levels))
    }

    /// Regions to scan for the given seed boxes (blobs, predicted tracks), merged.
    pub fn rois(&self, seeds: &[BBox], img: (i32, i32)) -> Vec<Roi> {
        let rois = seeds
            .iter()
            .filter(|b| b.is_valid())
            .filter_map(|b| {
                let probe = Roi {
                    rect: Rect::default(),
                    min_h: b.h,
                    max_h: b.h,
                };
                let (u, _) = self.scales_for(&probe);
                roi_of(b, self.cfg.roi_margin, u, img).map(|rect| Roi {
                    rect,
                    min_h: b.h,
                    max_h: b.h,
                })
            })
            .collect();
        if self.cfg.cheap_merge {
            merge_rois_cheaply(rois)
        } else {
            merge_rois(rois)
        }
    }

    /// Person boxes (shrunk windows, full-image pixels) found inside `rois` of `bgr`.
    pub fn detect(&mut self, bgr: &Mat, rois: &[Roi]) -> Result<Vec<Detection2D>> {
        let mut out = Vec::new();
        for roi_in in rois {
            let (upscale, levels) = self.scales_for(roi_in);
            let roi = roi_in.rect;
            if (roi.width as f64 * upscale) < WINDOW.0 || (roi.height as f64 * upscale) < WINDOW.1 {
                continue;
            }
            self.hog.set_nlevels(levels);
            let c = &self.cfg;
            let crop = Mat::roi(bgr, roi)?;
            let mut up = Mat::default();
            imgproc::resize(
                &crop,
                &mut up,
                Size::new(0, 0),
                upscale,
                upscale,
                imgproc::INTER_LINEAR,
            )?;
            let mut found: Vector<Rect> = Vector::new();
            let mut weights: Vector<f64> = Vector::new();
            self.hog.detect_multi_scale_weights(
                &up,
                &mut found,
                &mut weights,
                c.hit_threshold,
                Size::new(c.win_stride, c.win_stride),
                Size::new(0, 0),
                c.scale_step,
                c.group_threshold,
                false,
            )?;
            for (r, w) in found.iter().zip(weights.iter()) {
                if w < c.min_score {
                    continue;
                }
                let win = BBox::new(
                    roi.x as f64 + r.x as f64 / upscale,
                    roi.y as f64 + r.y as f64 / upscale,
                    r.width as f64 / upscale,
                    r.height as f64 / upscale,
                );
                out.push(Detection2D {
                    bbox: shrink_window(&win),
                    score: w,
                    source: SOURCE.into(),
                });
            }
        }
        Ok(nms(out, self.cfg.nms_iou))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shrink_keeps_the_inria_person() {
        let p = shrink_window(&BBox::new(0.0, 0.0, 64.0, 128.0));
        assert_eq!(p, BBox::new(16.0, 16.0, 32.0, 96.0));
    }

    #[test]
    fn overlapping_rois_merge_disjoint_stay() {
        let roi = |x, y, w, h, ph| Roi {
            rect: Rect::new(x, y, w, h),
            min_h: ph,
            max_h: ph,
        };
        let r = merge_rois(vec![
            roi(0, 0, 10, 10, 60.0),
            roi(5, 5, 10, 10, 90.0),
            roi(50, 50, 5, 5, 70.0),
        ]);
        assert_eq!(r.len(), 2);
        let merged = r
            .iter()
            .find(|r| r.rect == Rect::new(0, 0, 15, 15))
            .expect("merged");
        assert_eq!((merged.min_h, merged.max_h), (60.0, 90.0));
    }

    #[test]
    fn cheap_merge_keeps_diagonal_neighbours_apart() {
        let roi = |x, y, w, h| Roi {
            rect: Rect::new(x, y, w, h),
            min_h: 60.0,
            max_h: 60.0,
        };
        // Side by side with a large overlap: the union (20x10) costs less than both (2x 12x10).
        let r = merge_rois_cheaply(vec![roi(0, 0, 12, 10), roi(8, 0, 12, 10)]);
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].rect, Rect::new(0, 0, 20, 10));
        // Diagonal with a small overlap: the union (19x19) adds empty corners.
        let r = merge_rois_cheaply(vec![roi(0, 0, 10, 10), roi(9, 9, 10, 10)]);
        assert_eq!(r.len(), 2);
    }

    #[test]
    fn roi_is_clipped_and_fits_a_window() {
        let r = roi_of(&BBox::new(-5.0, 10.0, 20.0, 40.0), 0.25, 1.6, (100, 100)).expect("roi");
        assert_eq!(r.x, 0);
        assert!(
            r.height as f64 * 1.6 >= WINDOW.1 && r.width as f64 * 1.6 >= WINDOW.0,
            "{r:?}"
        );
    }

    #[test]
    fn adaptive_scale_covers_the_seed_heights() {
        let cfg = HogConfig {
            upscale: None,
            max_levels: 64,
            scale_step: 1.05,
            ..HogConfig::default()
        };
        let hog = HogPeople::new(cfg).expect("hog");
        let (u, levels) = hog.scales_for(&Roi {
            rect: Rect::default(),
            min_h: 64.0,
            max_h: 80.0,
        });
        // Smallest expected person (0.75 * 64 = 48 px) fills the window's 96 px person.
        assert!((u - 2.0).abs() < 1e-9);
        // Largest (1.2 * 80 = 96 px -> 192 px upscaled) is within the last level.
        assert!(
            WINDOW_PERSON_H * 1.05f64.powi(levels - 1) >= 192.0,
            "{levels}"
        );
        assert!(
            WINDOW_PERSON_H * 1.05f64.powi(levels - 2) < 192.0,
            "{levels}"
        );
    }

    #[test]
    fn nms_keeps_the_best_of_overlaps() {
        let d = |x: f64, s: f64| Detection2D {
            bbox: BBox::new(x, 0.0, 10.0, 30.0),
            score: s,
            source: SOURCE.into(),
        };
        let k = nms(vec![d(0.0, 0.5), d(1.0, 0.9), d(40.0, 0.1)], 0.4);
        assert_eq!(k.len(), 2);
        assert_eq!(k[0].score, 0.9);
    }
}
