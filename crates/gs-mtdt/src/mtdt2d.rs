//! The 2D pipeline object: a frame in, detections and tracks out, with a selectable detector.

use crate::hog::{HogConfig, HogPeople};
use crate::motion::{Blob, MotionConfig, MotionDetector};
use crate::tracker2d::{TrackEvent, TrackState, Tracker2d, TrackerConfig};
use crate::{MtdtError, Result};
use gs_core::{BBox, ColorImage, Detection2D};
use opencv::core::Mat;
use opencv::prelude::*;
use serde::{Deserialize, Serialize};

/// Source label of motion-blob detections.
pub const MOTION_SOURCE: &str = "motion";

/// Which detector feeds the tracker.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectorKind {
    /// Motion blobs with HOG person evidence inside motion regions and around tracks.
    MotionHog,
    /// The thesis's classical pipeline: every motion blob is a detection.
    Classical,
    /// Detections given with each frame (drone-side detector, det.txt).
    External,
}

/// Configuration of the 2D pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Mtdt2dConfig {
    /// Detector.
    pub detector: DetectorKind,
    /// Motion detector.
    pub motion: MotionConfig,
    /// HOG person evidence.
    pub hog: HogConfig,
    /// Tracker.
    pub tracker: TrackerConfig,
    /// Also scan around the predicted boxes of live tracks (finds people who stop moving).
    pub hog_around_tracks: bool,
    /// Minimum score of external detections.
    pub external_min_score: f64,
}

impl Default for Mtdt2dConfig {
    fn default() -> Self {
        Self {
            detector: DetectorKind::MotionHog,
            motion: MotionConfig::default(),
            hog: HogConfig::default(),
            tracker: TrackerConfig::default(),
            hog_around_tracks: true,
            external_min_score: 0.0,
        }
    }
}

impl Mtdt2dConfig {
    /// The thesis's classical pipeline (blobs as detections).
    pub fn classical() -> Self {
        Self {
            detector: DetectorKind::Classical,
            ..Self::default()
        }
    }

    /// Tracking only, on detections given with each frame.
    pub fn external() -> Self {
        Self {
            detector: DetectorKind::External,
            ..Self::default()
        }
    }
}

/// What one frame produced.
#[derive(Debug, Clone, Default)]
pub struct FrameResult {
    /// Detections fed to the tracker.
    pub detections: Vec<Detection2D>,
    /// Motion blobs (empty for external detections).
    pub blobs: Vec<Blob>,
    /// Every live track (filter on `confirmed` for what operators see).
    pub tracks: Vec<TrackState>,
    /// Events of confirmed tracks.
    pub events: Vec<TrackEvent>,
}

impl FrameResult {
    /// Confirmed tracks (visible or predicted).
    pub fn confirmed(&self) -> impl Iterator<Item = &TrackState> {
        self.tracks.iter().filter(|t| t.confirmed)
    }
}

/// Detection plus tracking for one video stream.
pub struct Mtdt2d {
    cfg: Mtdt2dConfig,
    motion: Option<MotionDetector>,
    hog: Option<HogPeople>,
    tracker: Tracker2d,
}

impl Mtdt2d {
    /// A pipeline with fresh background and tracks.
    pub fn new(cfg: Mtdt2dConfig) -> Result<Self> {
        let motion = match cfg.detector {
            DetectorKind::External => None,
            _ => Some(MotionDetector::new(cfg.motion.clone())?),
        };
        let hog = match cfg.detector {
            DetectorKind::MotionHog => Some(HogPeople::new(cfg.hog.clone())?),
            _ => None,
        };
        Ok(Self {
            tracker: Tracker2d::new(cfg.tracker.clone()),
            cfg,
            motion,
            hog,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &Mtdt2dConfig {
        &self.cfg
    }

    /// Processes an RGB frame; `external` detections are used by the external detector.
    pub fn process(&mut self, frame: &ColorImage, external: &[Detection2D]) -> Result<FrameResult> {
        let bgr = match self.cfg.detector {
            DetectorKind::External => Mat::default(),
            _ => gs_core::cv::color_to_bgr_mat(frame)?,
        };
        self.process_bgr(&bgr, external)
    }

    /// Processes a BGR `Mat` (OpenCV's order; may be empty for external detections).
    pub fn process_bgr(&mut self, bgr: &Mat, external: &[Detection2D]) -> Result<FrameResult> {
        let mut blobs = Vec::new();
        let detections = match self.cfg.detector {
            DetectorKind::External => external
                .iter()
                .filter(|d| d.bbox.is_valid() && d.score >= self.cfg.external_min_score)
                .cloned()
                .collect(),
            DetectorKind::Classical => {
                blobs = self.motion_blobs(bgr)?;
                blobs
                    .iter()
                    .map(|b| Detection2D {
                        bbox: b.bbox,
                        score: 1.0,
                        source: MOTION_SOURCE.into(),
                    })
                    .collect()
            }
            DetectorKind::MotionHog => {
                blobs = self.motion_blobs(bgr)?;
                let mut seeds: Vec<BBox> = blobs.iter().map(|b| b.bbox).collect();
                if self.cfg.hog_around_tracks {
                    seeds.extend(self.tracker.predicted_boxes());
                }
                match &mut self.hog {
                    Some(h) => {
                        let rois = h.rois(&seeds, (bgr.cols(), bgr.rows()));
                        h.detect(bgr, &rois)?
                    }
                    None => Vec::new(),
                }
            }
        };
        let (tracks, events) = self.tracker.update(&detections);
        Ok(FrameResult {
            detections,
            blobs,
            tracks,
            events,
        })
    }

    fn motion_blobs(&mut self, bgr: &Mat) -> Result<Vec<Blob>> {
        if bgr.empty() {
            return Err(MtdtError::InvalidInput("empty frame".into()));
        }
        match &mut self.motion {
            Some(m) => m.detect(bgr),
            None => Ok(Vec::new()),
        }
    }
}
