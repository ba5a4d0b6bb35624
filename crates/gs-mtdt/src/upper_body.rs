//! The thesis's upper-body detector (Ch. 3): Viola-Jones head-and-shoulders detections inside
//! motion regions, and for tracks the cascade misses in a frame, a hue-histogram CAMShift from
//! the track's predicted box (the cascade fails on people seen from behind or side-on).

use crate::camshift::{CamShift, CamShiftConfig, HueModel};
use crate::cascade::{CascadeConfig, UpperBodyCascade};
use crate::hog::{merge_rois, Roi};
use crate::Result;
use gs_core::{BBox, Detection2D, TrackId};
use opencv::core::{Mat, Rect};
use opencv::imgproc;
use opencv::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Source label of CAMShift detections.
pub const CAMSHIFT_SOURCE: &str = "camshift";

/// Parameters of the cascade + CAMShift detector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct UpperBodyConfig {
    /// The cascade.
    pub cascade: CascadeConfig,
    /// CAMShift.
    pub camshift: CamShiftConfig,
    /// Region margin around a motion blob, as a fraction of its height.
    pub roi_margin: f64,
    /// A track counts as detected by the cascade when a detection overlaps it this much.
    pub covered_iou: f64,
    /// Score given to CAMShift detections (the cascade's are 1).
    pub camshift_score: f64,
}

impl Default for UpperBodyConfig {
    fn default() -> Self {
        Self {
            cascade: CascadeConfig::default(),
            camshift: CamShiftConfig::default(),
            roi_margin: 0.25,
            covered_iou: 0.3,
            camshift_score: 0.5,
        }
    }
}

/// Cascade detections plus CAMShift for the tracks the cascade missed.
pub struct UpperBodyDetector {
    cfg: UpperBodyConfig,
    cascade: UpperBodyCascade,
    camshift: CamShift,
    models: HashMap<TrackId, HueModel>,
    gray: Mat,
    hsv: Mat,
}

fn rect_of(b: &BBox) -> Rect {
    Rect::new(
        b.x.round() as i32,
        b.y.round() as i32,
        b.w.round().max(1.0) as i32,
        b.h.round().max(1.0) as i32,
    )
}

impl UpperBodyDetector {
    /// Loads the cascade.
    pub fn new(cfg: UpperBodyConfig) -> Result<Self> {
        Ok(Self {
            cascade: UpperBodyCascade::new(cfg.cascade.clone())?,
            camshift: CamShift::new(cfg.camshift.clone()),
            cfg,
            models: HashMap::new(),
            gray: Mat::default(),
            hsv: Mat::default(),
        })
    }

    /// Person detections in a BGR frame: the cascade inside `motion` boxes, and CAMShift from
    /// each `predicted` track box that no cascade detection covers.
    pub fn detect(
        &mut self,
        bgr: &Mat,
        motion: &[BBox],
        predicted: &[(TrackId, BBox)],
    ) -> Result<Vec<Detection2D>> {
        imgproc::cvt_color_def(bgr, &mut self.gray, imgproc::COLOR_BGR2GRAY)?;
        imgproc::cvt_color_def(bgr, &mut self.hsv, imgproc::COLOR_BGR2HSV)?;
        let img = Rect::new(0, 0, self.gray.cols(), self.gray.rows());
        let rois: Vec<Roi> = motion
            .iter()
            .map(|b| {
                let m = self.cfg.roi_margin * b.h;
                let grown = BBox::new(b.x - m, b.y - m, b.w + 2.0 * m, b.h + 2.0 * m);
                Roi {
                    rect: rect_of(&grown) & img,
                    min_h: b.h,
                    max_h: b.h,
                }
            })
            .filter(|r| r.rect.width > 0 && r.rect.height > 0)
            .collect();
        let mut out = self.cascade.detect(&self.gray, &merge_rois(rois))?;
        let covered = |b: &BBox, dets: &[Detection2D]| {
            dets.iter().any(|d| d.bbox.iou(b) >= self.cfg.covered_iou)
        };
        let mut followed = Vec::new();
        for (id, b) in predicted {
            if covered(b, &out) {
                continue;
            }
            let Some(model) = self.models.get(id) else {
                continue;
            };
            if let Some(r) = self.camshift.follow(&self.hsv, model, rect_of(b))? {
                // CAMShift finds the colour's centre; the box keeps the track's size.
                let (cx, cy) = (
                    r.x as f64 + r.width as f64 / 2.0,
                    r.y as f64 + r.height as f64 / 2.0,
                );
                followed.push(Detection2D {
                    bbox: BBox::new(cx - b.w / 2.0, cy - b.h / 2.0, b.w, b.h),
                    score: self.cfg.camshift_score,
                    source: CAMSHIFT_SOURCE.into(),
                });
            }
        }
        out.extend(followed);
        Ok(out)
    }

    /// Learns (or refreshes) the hue model of each visible track from its box in the frame
    /// last passed to `detect`, and forgets tracks that are gone.
    pub fn learn(&mut self, visible: &[(TrackId, BBox)], live: &[TrackId]) -> Result<()> {
        self.models.retain(|id, _| live.contains(id));
        for (id, b) in visible {
            if let Some(m) = self.camshift.model(&self.hsv, rect_of(b))? {
                self.models.insert(*id, m);
            }
        }
        Ok(())
    }
}
