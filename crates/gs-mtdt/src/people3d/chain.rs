//! Detection then tracking of one frame: the whole 3D MTDT as the stage, the evaluation and
//! the benchmark run it.

use super::config::People3dConfig;
use super::detector::{FrameDetections, PeopleDetector};
use super::tracker3d::{Measurement3d, TrackState3d, Tracker3d};
use crate::Result;
use gs_core::{ColorImage, DepthImage, Intrinsics, Pose};
use nalgebra::Point3;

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

    /// Gives the detector a pose network, so that sitting and lying people are found too.
    pub fn set_pose_net(&mut self, net: Option<crate::skeleton::PoseNet>) {
        self.detector.set_pose_net(net);
    }

    /// Detects the people of one frame and advances the tracks (camera frame).
    pub fn process(
        &mut self,
        depth: &DepthImage,
        color: Option<&ColorImage>,
        intrinsics: &Intrinsics,
    ) -> Result<(FrameDetections, Vec<TrackState3d>)> {
        self.run(depth, color, intrinsics, None)
    }

    /// As [`People3d::process`], tracking in the world frame of `world_from_camera` (the
    /// camera pose, e.g. from SLAM): people standing still stay still while the camera
    /// moves. Detections stay in the camera frame; the tracks are in the world frame. Use
    /// one of the two methods for the life of a `People3d`.
    pub fn process_in_world(
        &mut self,
        depth: &DepthImage,
        color: Option<&ColorImage>,
        intrinsics: &Intrinsics,
        world_from_camera: &Pose,
    ) -> Result<(FrameDetections, Vec<TrackState3d>)> {
        self.run(depth, color, intrinsics, Some(world_from_camera))
    }

    fn run(
        &mut self,
        depth: &DepthImage,
        color: Option<&ColorImage>,
        intrinsics: &Intrinsics,
        pose: Option<&Pose>,
    ) -> Result<(FrameDetections, Vec<TrackState3d>)> {
        let det = self.detector.detect(depth, color, intrinsics)?;
        let tracks = self.track(&det, pose);
        Ok((det, tracks))
    }

    /// The tracking half of [`People3d::process_in_world`] (`Some` pose) or
    /// [`People3d::process`] (`None`), for a caller that detects now and tracks once the
    /// frame's camera pose is known (the service's 3D stage waits so for SLAM's pose).
    pub fn track(&mut self, det: &FrameDetections, pose: Option<&Pose>) -> Vec<TrackState3d> {
        let to_track = |p: &nalgebra::Vector3<f64>| match pose {
            Some(w) => (w * Point3::from(*p)).coords,
            None => *p,
        };
        if let Some(w) = pose {
            self.tracker.set_viewpoint(w.translation.vector);
        }
        if let Some(g) = &det.ground {
            // n . p + d = 0 in the camera; in the world p = R^T (q - t) gives R n, d - R n . t.
            let (n, d) = match pose {
                Some(w) => {
                    let n = w.rotation * g.n;
                    (n, g.d - n.dot(&w.translation.vector))
                }
                None => (g.n, g.d),
            };
            self.tracker.set_floor(n, d);
        }
        let meas: Vec<Measurement3d> = det
            .people
            .iter()
            .map(|p| Measurement3d {
                head: to_track(&p.head),
                appearance: p.appearance.clone(),
                confidence: p.confidence,
            })
            .collect();
        let non_people: Vec<_> = det.non_people.iter().map(to_track).collect();
        self.tracker.update_with_non_people(&meas, &non_people)
    }
}
