//! Viola-Jones upper-body detector (thesis Ch. 3): OpenCV's Haar cascade
//! `haarcascade_upperbody.xml` (Debian's opencv-data), run in upscaled regions of interest,
//! with each head-and-shoulders box grown to the whole person by body proportions.

use crate::hog::Roi;
use crate::{MtdtError, Result};
use gs_core::{BBox, Detection2D};
use opencv::core::{Mat, Rect, Size, Vector};
use opencv::imgproc;
use opencv::objdetect::CascadeClassifier;
use opencv::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Where Debian's opencv-data installs the upper-body cascade.
pub const DEFAULT_CASCADE: &str = "/usr/share/opencv4/haarcascades/haarcascade_upperbody.xml";
/// Widest head-and-shoulders box per its height that is searched (the window is 22x18).
const MAX_WIDTH_PER_HEIGHT: f64 = 1.5;
/// Source label of cascade detections.
pub const SOURCE: &str = "upper_body";

/// Cascade parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CascadeConfig {
    /// The cascade file.
    pub path: PathBuf,
    /// Upscale of each region (the cascade's 22x18 window needs heads-and-shoulders of ~20 px
    /// and more; a 60 px person's is ~20 px).
    pub upscale: f64,
    /// Pyramid scale step.
    pub scale_factor: f64,
    /// Neighbouring detections needed to keep one.
    pub min_neighbors: i32,
    /// Person height per head-and-shoulders box height (the window reaches the chest, about
    /// a third of a standing person).
    pub person_height: f64,
    /// Person box width per head-and-shoulders box width (the window holds the shoulders
    /// with some margin; a walking person's box is about as wide as the shoulders).
    pub person_width: f64,
    /// Tallest person searched for, pixels (bounds the cascade's pyramid; 0: unbounded).
    pub max_person_h: f64,
}

impl Default for CascadeConfig {
    fn default() -> Self {
        Self {
            path: PathBuf::from(DEFAULT_CASCADE),
            upscale: 2.0,
            scale_factor: 1.1,
            min_neighbors: 3,
            person_height: 3.0,
            person_width: 0.7,
            max_person_h: 150.0,
        }
    }
}

/// The whole-person box of a head-and-shoulders box, by the configured proportions.
pub fn person_of(upper: &BBox, cfg: &CascadeConfig) -> BBox {
    let (cx, _) = upper.center();
    let w = upper.w * cfg.person_width;
    BBox::new(cx - w / 2.0, upper.y, w, upper.h * cfg.person_height)
}

/// The upper-body cascade.
pub struct UpperBodyCascade {
    cfg: CascadeConfig,
    cascade: CascadeClassifier,
}

impl UpperBodyCascade {
    /// Loads the cascade file; a missing or broken file is a config error.
    pub fn new(cfg: CascadeConfig) -> Result<Self> {
        let path = cfg
            .path
            .to_str()
            .ok_or_else(|| MtdtError::Config(format!("cascade path {:?}", cfg.path)))?;
        let cascade = CascadeClassifier::new(path)?;
        if cascade.empty()? {
            return Err(MtdtError::Config(format!("cascade {path} did not load")));
        }
        Ok(Self { cfg, cascade })
    }

    /// The configuration in use.
    pub fn config(&self) -> &CascadeConfig {
        &self.cfg
    }

    /// Person boxes (full-image pixels) from upper bodies found inside `rois` of a grey frame.
    pub fn detect(&mut self, gray: &Mat, rois: &[Roi]) -> Result<Vec<Detection2D>> {
        let u = self.cfg.upscale;
        let max_h = self.cfg.max_person_h / self.cfg.person_height * u;
        let max_size = Size::new(
            (max_h * MAX_WIDTH_PER_HEIGHT).round().max(0.0) as i32,
            max_h.round().max(0.0) as i32,
        );
        let mut out = Vec::new();
        for roi in rois {
            let r: Rect = roi.rect & Rect::new(0, 0, gray.cols(), gray.rows());
            if r.width <= 0 || r.height <= 0 {
                continue;
            }
            let crop = Mat::roi(gray, r)?;
            let mut up = Mat::default();
            imgproc::resize(&crop, &mut up, Size::new(0, 0), u, u, imgproc::INTER_LINEAR)?;
            let mut found: Vector<Rect> = Vector::new();
            self.cascade.detect_multi_scale(
                &up,
                &mut found,
                self.cfg.scale_factor,
                self.cfg.min_neighbors,
                0,
                Size::new(0, 0),
                max_size,
            )?;
            for f in found {
                let upper = BBox::new(
                    r.x as f64 + f.x as f64 / u,
                    r.y as f64 + f.y as f64 / u,
                    f.width as f64 / u,
                    f.height as f64 / u,
                );
                out.push(Detection2D {
                    bbox: person_of(&upper, &self.cfg),
                    score: 1.0,
                    source: SOURCE.into(),
                });
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Scalar, CV_8UC1};

    #[test]
    fn person_box_hangs_below_the_shoulders() {
        let p = person_of(
            &BBox::new(100.0, 50.0, 30.0, 25.0),
            &CascadeConfig::default(),
        );
        assert_eq!(p.y, 50.0);
        assert!((p.h - 75.0).abs() < 1e-9 && (p.w - 21.0).abs() < 1e-9);
        assert!((p.center().0 - 115.0).abs() < 1e-9);
    }

    #[test]
    fn loads_debian_cascade_and_rejects_missing_file() {
        if !std::path::Path::new(DEFAULT_CASCADE).exists() {
            eprintln!("note: {DEFAULT_CASCADE} absent, skipping");
            return;
        }
        let mut c = UpperBodyCascade::new(CascadeConfig::default()).expect("cascade");
        // A flat frame holds no upper body.
        let flat =
            Mat::new_rows_cols_with_default(120, 160, CV_8UC1, Scalar::all(128.0)).expect("mat");
        let roi = Roi {
            rect: Rect::new(0, 0, 160, 120),
            min_h: 60.0,
            max_h: 60.0,
        };
        assert!(c.detect(&flat, &[roi]).expect("detect").is_empty());
        let missing = CascadeConfig {
            path: PathBuf::from("/nonexistent/cascade.xml"),
            ..CascadeConfig::default()
        };
        assert!(UpperBodyCascade::new(missing).is_err());
    }
}
