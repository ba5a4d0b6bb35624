//! The 2D pipeline object: a frame in, detections and tracks out, with a selectable detector.

use crate::appearance::{AppearanceConfig, AppearanceExtractor};
use crate::camera_motion::{CameraMotion, CameraMotionConfig};
use crate::cascade::SOURCE as CASCADE_SOURCE;
use crate::flow::{BoxFlow, FlowConfig, SOURCE as FLOW_SOURCE};
use crate::hog::{HogConfig, HogPeople};
use crate::learned::{LearnedConfig, LearnedPeople};
use crate::motion::{Blob, MotionConfig, MotionDetector};
use crate::tracker2d::{TrackEvent, TrackState, Tracker2d, TrackerConfig};
use crate::upper_body::{UpperBodyConfig, UpperBodyDetector};
use crate::{MtdtError, Result};
use gs_core::{BBox, ColorImage, Detection2D, TrackId};
use opencv::core::Mat;
use opencv::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Processing scale of the background model in the default pipeline.
pub const MOTION_SCALE: f64 = 0.5;

/// Box-size smoothing of tracks on external detections in the default pipeline.
pub const EXTERNAL_SIZE_SMOOTHING: f64 = 0.5;
/// Height (pixels) of the people the thesis's Kalman noises were set for: PETS09-S2L1's
/// ground truth, median 80 px (10-90 % 65-106 px).
pub const THESIS_PERSON_HEIGHT_PX: f64 = 80.0;

/// The learned detector's frame interval in the default pipeline (flow in between).
pub const LEARNED_EVERY: u32 = 3;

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
    /// The thesis's Viola-Jones upper-body cascade in motion regions with hue CAMShift.
    UpperBody,
    /// A learned person detector (SSDLite-MobileNetV2) on the whole frame; no background
    /// model, so it works from a moving camera.
    Learned,
    /// Motion + HOG while the camera is still (a hovering drone, a mast camera), the learned
    /// detector while it moves (`camera_motion` decides; the background model starts afresh
    /// each time the camera comes to rest).
    Auto,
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
    /// A track is scanned around only while it overlapped a motion blob within this many
    /// frames (a person who stops is kept 10 s at 10 fps; a static false positive, which no
    /// motion ever explains, stops feeding itself).
    pub track_motion_memory: u32,
    /// Minimum score of external detections.
    pub external_min_score: f64,
    /// Box-size smoothing of tracks on external detections, replacing
    /// `tracker.size_smoothing` there (`None`: keep it). An outside detector's box sizes jitter
    /// from frame to frame (det.txt's matched IoU is 0.67 against HOG's 0.75), and a person's
    /// size changes slowly, so half of each new size is taken.
    pub external_size_smoothing: Option<f64>,
    /// With an outside detector, `tracker.noise_ref_height_px` there (`None`: keep it). A
    /// drone's onboard detector sends people of any size (6 px from 40 m up), and the
    /// thesis's pixel noises let a track of a 10 px person take another's box 25 px away.
    pub external_noise_ref_height_px: Option<f64>,
    /// Colour histograms of the detections for association and re-identification.
    pub appearance: AppearanceConfig,
    /// Upper-body cascade and CAMShift (the `UpperBody` detector).
    pub upper_body: UpperBodyConfig,
    /// The learned detector (the `Learned` detector).
    pub learned: LearnedConfig,
    /// The learned detector runs on every k-th frame (1: every frame); in between, the boxes
    /// of the tracks seen in the previous frame are followed by optical flow.
    pub learned_every: u32,
    /// Optical flow between learned detections.
    pub flow: FlowConfig,
    /// When the camera counts as still (the `Auto` detector).
    pub camera_motion: CameraMotionConfig,
    /// With the auto detector, move the tracks with the image each frame (the camera's motion
    /// from the corners' flow, which it measures anyway) before they are predicted. Measured:
    /// validation_arc MOTA 0.627 -> 0.632, the other flights unchanged (their turns are slow
    /// enough for the constant-velocity prediction).
    pub compensate_camera_motion: bool,
}

impl Default for Mtdt2dConfig {
    fn default() -> Self {
        Self {
            detector: DetectorKind::MotionHog,
            // Background model at half resolution: a quarter of the MOG2 and morphology cost,
            // and people (>= 60 px tall) are still far above the minimum blob area.
            motion: MotionConfig {
                scale: MOTION_SCALE,
                ..MotionConfig::default()
            },
            hog: HogConfig::default(),
            tracker: TrackerConfig::default(),
            hog_around_tracks: true,
            track_motion_memory: 100,
            external_min_score: 0.0,
            external_size_smoothing: Some(EXTERNAL_SIZE_SMOOTHING),
            external_noise_ref_height_px: Some(THESIS_PERSON_HEIGHT_PX),
            appearance: AppearanceConfig::default(),
            upper_body: UpperBodyConfig::default(),
            learned: LearnedConfig::default(),
            // The detector costs ~85-100 ms a VGA frame on one core here, flow and tracking
            // ~5 ms: every 3rd frame is the smallest k above 20 frames/s of CPU (25 measured on
            // PETS09; k = 2 gave 19, k = 4 29 and k = 6 lost 0.07 MOTA; see BENCHMARKS.md).
            learned_every: LEARNED_EVERY,
            flow: FlowConfig::default(),
            camera_motion: CameraMotionConfig::default(),
            compensate_camera_motion: true,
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

    /// The thesis's upper-body cascade with CAMShift.
    pub fn upper_body() -> Self {
        Self {
            detector: DetectorKind::UpperBody,
            ..Self::default()
        }
    }

    /// The learned detector on every frame.
    pub fn learned() -> Self {
        Self {
            detector: DetectorKind::Learned,
            ..Self::default()
        }
    }

    /// Motion + HOG while the camera is still, the learned detector while it moves.
    pub fn auto() -> Self {
        Self {
            detector: DetectorKind::Auto,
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
    appearance: Option<AppearanceExtractor>,
    upper: Option<UpperBodyDetector>,
    learned: Option<LearnedPeople>,
    flow: Option<BoxFlow>,
    /// Boxes of the tracks matched in the previous frame (followed by `flow`).
    last_visible: Vec<BBox>,
    tracker: Tracker2d,
    frame: u64,
    /// Last frame each track overlapped a motion blob.
    motion_seen: HashMap<TrackId, u64>,
    /// Whether the camera moves (the `Auto` detector).
    camera: Option<CameraMotion>,
    /// The `Auto` detector's mode in the last frame: still (motion + HOG) or moving.
    still: bool,
    /// Frames the learned detector or its flow took since it last (re)started.
    learned_frames: u64,
}

impl Mtdt2d {
    /// A pipeline with fresh background and tracks.
    pub fn new(cfg: Mtdt2dConfig) -> Result<Self> {
        let motion = match cfg.detector {
            DetectorKind::External | DetectorKind::Learned => None,
            _ => Some(MotionDetector::new(cfg.motion.clone())?),
        };
        let hog = match cfg.detector {
            DetectorKind::MotionHog | DetectorKind::Auto => Some(HogPeople::new(cfg.hog.clone())?),
            _ => None,
        };
        let uses_learned = matches!(cfg.detector, DetectorKind::Learned | DetectorKind::Auto);
        let upper = match cfg.detector {
            DetectorKind::UpperBody => Some(UpperBodyDetector::new(cfg.upper_body.clone())?),
            _ => None,
        };
        let learned = uses_learned
            .then(|| LearnedPeople::new(cfg.learned.clone()))
            .transpose()?;
        let flow = (uses_learned && cfg.learned_every > 1).then(|| BoxFlow::new(cfg.flow.clone()));
        let camera = (cfg.detector == DetectorKind::Auto)
            .then(|| CameraMotion::new(cfg.camera_motion.clone()));
        let appearance = cfg
            .appearance
            .enabled
            .then(|| AppearanceExtractor::new(cfg.appearance.clone()));
        let mut tracker_cfg = cfg.tracker.clone();
        if cfg.detector == DetectorKind::External {
            if let Some(a) = cfg.external_size_smoothing {
                tracker_cfg.size_smoothing = a;
            }
            if let Some(h) = cfg.external_noise_ref_height_px {
                tracker_cfg.noise_ref_height_px = Some(h);
            }
        }
        Ok(Self {
            tracker: Tracker2d::new(tracker_cfg),
            cfg,
            motion,
            hog,
            appearance,
            upper,
            learned,
            flow,
            last_visible: Vec::new(),
            frame: 0,
            motion_seen: HashMap::new(),
            camera,
            still: false,
            learned_frames: 0,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &Mtdt2dConfig {
        &self.cfg
    }

    /// `n` frames of the stream went by unprocessed before the next one: the tracker predicts
    /// across them (see [`Tracker2d::skip_frames`]).
    pub fn skip_frames(&mut self, n: u32) {
        self.tracker.skip_frames(n);
    }

    /// Processes an RGB frame; `external` detections are used by the external detector.
    pub fn process(&mut self, frame: &ColorImage, external: &[Detection2D]) -> Result<FrameResult> {
        // External detections need the pixels only for their colour histograms.
        let needs_pixels = self.cfg.detector != DetectorKind::External || self.appearance.is_some();
        let bgr = if needs_pixels && frame.width > 0 && frame.height > 0 {
            gs_core::cv::color_to_bgr_mat(frame)?
        } else {
            Mat::default()
        };
        self.process_bgr(&bgr, external)
    }

    /// Processes a BGR `Mat` (OpenCV's order; may be empty for external detections).
    pub fn process_bgr(&mut self, bgr: &Mat, external: &[Detection2D]) -> Result<FrameResult> {
        self.frame += 1;
        let mut blobs = Vec::new();
        let mut weak = Vec::new();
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
            DetectorKind::MotionHog => self.motion_hog(bgr, &mut blobs)?,
            DetectorKind::Learned => self.learned_or_flow(bgr, &mut weak)?,
            DetectorKind::Auto => {
                if self.camera_still(bgr)? {
                    self.motion_hog(bgr, &mut blobs)?
                } else {
                    self.learned_or_flow(bgr, &mut weak)?
                }
            }
            DetectorKind::UpperBody => {
                blobs = self.motion_blobs(bgr)?;
                let motion: Vec<BBox> = blobs.iter().map(|b| b.bbox).collect();
                let predicted = self.tracker.predicted_tracks();
                match &mut self.upper {
                    Some(u) => u.detect(bgr, &motion, &predicted)?,
                    None => Vec::new(),
                }
            }
        };
        let hists = match &mut self.appearance {
            Some(a) if !bgr.empty() => {
                let boxes: Vec<BBox> = detections.iter().map(|d| d.bbox).collect();
                a.histograms(bgr, &boxes)?
            }
            _ => Vec::new(),
        };
        if self.cfg.compensate_camera_motion {
            if let Some(m) = self.camera.as_ref().and_then(CameraMotion::last_motion) {
                self.tracker.compensate(&m);
            }
        }
        // No estimate: background subtraction needs a still camera, the others run on drones.
        let moving = match self.camera {
            Some(_) => !self.still,
            None => matches!(
                self.cfg.detector,
                DetectorKind::External | DetectorKind::Learned
            ),
        };
        self.tracker.set_camera_moving(moving);
        let (tracks, events) = self.tracker.update_with_weak(&detections, &hists, &weak);
        if let Some(u) = &mut self.upper {
            learn_hues(u, &tracks, &detections, self.cfg.upper_body.covered_iou)?;
        }
        if self.flow.is_some() {
            self.last_visible = tracks
                .iter()
                .filter(|t| t.is_visible())
                .map(|t| t.bbox)
                .collect();
        }
        Ok(FrameResult {
            detections,
            blobs,
            tracks,
            events,
        })
    }

    /// HOG person evidence inside motion blobs (and around tracks motion explained).
    fn motion_hog(&mut self, bgr: &Mat, blobs: &mut Vec<Blob>) -> Result<Vec<Detection2D>> {
        *blobs = self.motion_blobs(bgr)?;
        let mut seeds: Vec<BBox> = blobs.iter().map(|b| b.bbox).collect();
        if self.cfg.hog_around_tracks {
            seeds.extend(self.motion_supported_tracks(blobs));
        }
        match &mut self.hog {
            Some(h) => {
                let rois = h.rois(&seeds, (bgr.cols(), bgr.rows()));
                h.detect(bgr, &rois)
            }
            None => Ok(Vec::new()),
        }
    }

    /// Whether the `Auto` detector treats this frame as from a still camera. Coming to rest
    /// starts a fresh background model (the old one learnt a moving scene); starting to move
    /// restarts the learned detector's cadence (its flow has not followed the still frames).
    fn camera_still(&mut self, bgr: &Mat) -> Result<bool> {
        let still = match &mut self.camera {
            Some(c) => c.update(bgr)?,
            None => false,
        };
        if still && !self.still {
            self.motion = Some(MotionDetector::new(self.cfg.motion.clone())?);
            self.motion_seen.clear();
        }
        if !still && self.still {
            self.learned_frames = 0;
        }
        self.still = still;
        Ok(still)
    }

    /// The learned detector on every `learned_every`-th frame, flow-propagated boxes between;
    /// its weak detections go to `weak`.
    fn learned_or_flow(
        &mut self,
        bgr: &Mat,
        weak: &mut Vec<Detection2D>,
    ) -> Result<Vec<Detection2D>> {
        let k = u64::from(self.cfg.learned_every.max(1));
        let detect_now = self.learned_frames.is_multiple_of(k);
        self.learned_frames += 1;
        let follow: &[BBox] = if detect_now { &[] } else { &self.last_visible };
        let moved = match &mut self.flow {
            Some(f) => f.advance(bgr, follow)?,
            None => Vec::new(),
        };
        if !detect_now {
            return Ok(moved
                .into_iter()
                .flatten()
                .map(|bbox| Detection2D {
                    bbox,
                    score: 1.0,
                    source: FLOW_SOURCE.into(),
                })
                .collect());
        }
        let found = match &mut self.learned {
            Some(l) => l.detect(bgr)?,
            None => Vec::new(),
        };
        let bar = self.cfg.learned.min_score;
        let (strong, faint): (Vec<_>, Vec<_>) = found.into_iter().partition(|d| d.score >= bar);
        *weak = faint;
        Ok(strong)
    }

    /// Predicted boxes of the tracks that motion explained recently.
    fn motion_supported_tracks(&mut self, blobs: &[Blob]) -> Vec<BBox> {
        let now = self.frame;
        let predicted = self.tracker.predicted_tracks();
        for (id, b) in &predicted {
            if blobs.iter().any(|bl| bl.bbox.iou(b) > 0.0) {
                self.motion_seen.insert(*id, now);
            }
        }
        self.motion_seen
            .retain(|id, _| predicted.iter().any(|(p, _)| p == id));
        let memory = u64::from(self.cfg.track_motion_memory);
        predicted
            .into_iter()
            .filter(|(id, _)| {
                self.motion_seen
                    .get(id)
                    .is_some_and(|&seen| now - seen <= memory)
            })
            .map(|(_, b)| b)
            .collect()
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

/// Refreshes the hue models of the tracks that a cascade detection confirmed this frame.
fn learn_hues(
    u: &mut UpperBodyDetector,
    tracks: &[TrackState],
    detections: &[Detection2D],
    covered_iou: f64,
) -> Result<()> {
    let visible: Vec<(TrackId, BBox)> = tracks
        .iter()
        .filter(|t| t.is_visible())
        .filter(|t| {
            detections
                .iter()
                .any(|d| d.source == CASCADE_SOURCE && d.bbox.iou(&t.bbox) >= covered_iou)
        })
        .map(|t| (t.id, t.bbox))
        .collect();
    let live: Vec<TrackId> = tracks.iter().map(|t| t.id).collect();
    u.learn(&visible, &live)
}
