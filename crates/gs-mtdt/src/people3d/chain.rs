//! Detection then tracking of one frame: the whole 3D MTDT as the stage, the evaluation and
//! the benchmark run it.

use super::config::People3dConfig;
use super::detector::{FrameDetections, PeopleDetector};
use super::tracker3d::{Measurement3d, TrackState3d, Tracker3d};
use crate::Result;
use gs_core::{ColorImage, DepthImage, Intrinsics};

/// Detector and tracker of one camera.
#[derive(Debug)]
pub struct People3d {
    /// The detector (keeps the floor and motion voxels).
    pub detector: PeopleDetector,
    /// The tracker.
    pub tracker: Tracker3d,
}

impl People3d {
    /// Builds both from one config.
    pub fn new(cfg: People3dConfig) -> Result<Self> {
        let tracker = Tracker3d::new(cfg.tracker.clone());
        Ok(Self {
            detector: PeopleDetector::new(cfg)?,
            tracker,
        })
    }

    /// Detects the people of one frame and advances the tracks (camera frame).
    pub fn process(
        &mut self,
        depth: &DepthImage,
        color: Option<&ColorImage>,
        intrinsics: &Intrinsics,
    ) -> Result<(FrameDetections, Vec<TrackState3d>)> {
        let det = self.detector.detect(depth, color, intrinsics)?;
        let meas: Vec<Measurement3d> = det
            .people
            .iter()
            .map(|p| Measurement3d {
                head: p.head,
                appearance: p.appearance.clone(),
                confidence: p.confidence,
            })
            .collect();
        let tracks = self.tracker.update_with_non_people(&meas, &det.non_people);
        Ok((det, tracks))
    }
}
