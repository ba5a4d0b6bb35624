//! Frontal face cue: Viola-Jones (haarcascade_frontalface_alt) on the head region only.

use super::patch::crop_resize_bgr;
use crate::people3d::config::FaceConfig;
use crate::{MtdtError, Result};
use gs_core::{BBox, ColorImage};
use opencv::core::{Mat, Rect, Size, Vector};
use opencv::imgproc;
use opencv::objdetect::{CascadeClassifier, CascadeClassifierTrait, CascadeClassifierTraitConst};

/// The head box is enlarged by this factor: the depth head centre is only approximate.
const HEAD_MARGIN: f64 = 1.4;
/// Cascade scale step.
const SCALE_FACTOR: f64 = 1.1;

/// The face cue with its cascade.
pub struct FaceCue {
    cfg: FaceConfig,
    cascade: CascadeClassifier,
}

impl std::fmt::Debug for FaceCue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FaceCue").field("cfg", &self.cfg).finish()
    }
}

impl FaceCue {
    /// Loads the cascade named in the config.
    pub fn new(cfg: FaceConfig) -> Result<Self> {
        if !std::path::Path::new(&cfg.cascade).is_file() {
            return Err(MtdtError::Config(format!(
                "face cascade {} not found (Debian package opencv-data)",
                cfg.cascade
            )));
        }
        let cascade = CascadeClassifier::new(&cfg.cascade)?;
        if cascade.empty()? {
            return Err(MtdtError::Config(format!(
                "face cascade {} did not load",
                cfg.cascade
            )));
        }
        Ok(Self { cfg, cascade })
    }

    /// The enlarged head region that is searched.
    pub fn search_region(head: &BBox) -> BBox {
        let (cx, cy) = head.center();
        let (w, h) = (head.w * HEAD_MARGIN, head.h * HEAD_MARGIN);
        BBox::new(cx - w / 2.0, cy - h / 2.0, w, h)
    }

    /// True when the head is large enough in the image to show a face to the cascade.
    pub fn searchable(&self, head: &BBox) -> bool {
        head.w.min(head.h) >= self.cfg.min_head_px
    }

    /// The largest frontal face in the head region, in image pixels (`None` also for a head
    /// too small to show one).
    pub fn detect(&mut self, img: &ColorImage, head: &BBox) -> Result<Option<BBox>> {
        let region = Self::search_region(head);
        if !region.is_valid() || !self.searchable(head) {
            return Ok(None);
        }
        let side = self.cfg.patch;
        let patch = crop_resize_bgr(img, &region, side, side)?;
        let mut gray = Mat::default();
        imgproc::cvt_color(&patch, &mut gray, imgproc::COLOR_BGR2GRAY, 0)?;
        let mut faces = Vector::<Rect>::new();
        CascadeClassifierTrait::detect_multi_scale(
            &mut self.cascade,
            &gray,
            &mut faces,
            SCALE_FACTOR,
            self.cfg.min_neighbors,
            0,
            Size::new(self.cfg.min_face, self.cfg.min_face),
            Size::new(0, 0),
        )?;
        let Some(best) = faces.iter().max_by_key(|r| r.width * r.height) else {
            return Ok(None);
        };
        let s = region.w / side as f64;
        Ok(Some(BBox::new(
            region.x + best.x as f64 * s,
            region.y + best.y as f64 * s,
            best.width as f64 * s,
            best.height as f64 * s,
        )))
    }

    /// The cue's l: full evidence when a face is seen; no face is no evidence either way
    /// (people facing away are people).
    pub fn likelihood(face: Option<&BBox>) -> Option<f64> {
        face.map(|_| 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_face_on_a_blank_head_is_no_evidence_and_missing_cascade_is_an_error() {
        let mut cue = FaceCue::new(FaceConfig::default()).expect("cascade from opencv-data");
        let img = ColorImage::new(640, 480, vec![128; 640 * 480 * 3]).expect("img");
        let face = cue
            .detect(&img, &BBox::new(300.0, 100.0, 40.0, 40.0))
            .expect("run");
        assert!(face.is_none());
        let min = FaceConfig::default().min_head_px;
        assert!(cue.searchable(&BBox::new(0.0, 0.0, min, min)));
        assert!(!cue.searchable(&BBox::new(0.0, 0.0, min - 1.0, min)));
        assert_eq!(FaceCue::likelihood(face.as_ref()), None);
        assert_eq!(
            FaceCue::likelihood(Some(&BBox::new(0.0, 0.0, 1.0, 1.0))),
            Some(1.0)
        );
        let bad = FaceConfig {
            cascade: "/nonexistent.xml".into(),
            ..FaceConfig::default()
        };
        assert!(matches!(FaceCue::new(bad), Err(MtdtError::Config(_))));
    }
}
