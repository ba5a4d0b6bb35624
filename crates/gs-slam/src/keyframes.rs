//! The keyframe arena: keyframes addressed by `KeyFrameId` (their index), no pointers.

use crate::cloud::Cloud;
use crate::features::{Descriptors, FeatureExtractor, Features};
use crate::pyramid::Pyramid;
use crate::Result;
use gs_core::{ColorImage, DepthImage, Intrinsics, KeyFrameId, Pose};
use std::sync::Arc;

/// The images a keyframe's features are extracted from, kept until they are (feature
/// extraction is the costliest part of a keyframe, so it is done off the frame path).
#[derive(Debug)]
pub struct KeyFrameSource {
    /// Colour image.
    pub color: ColorImage,
    /// Registered depth.
    pub depth: DepthImage,
    /// The camera.
    pub intrinsics: Intrinsics,
}

impl Features {
    /// No features (a keyframe whose features are still to be extracted).
    pub fn empty() -> Self {
        Self {
            keypoints: Vec::new(),
            points: Vec::new(),
            descriptors: Descriptors::Float {
                cols: 0,
                data: Vec::new(),
            },
        }
    }
}

/// One keyframe: its pose (updated by the backend), cloud and features.
#[derive(Debug, Clone)]
pub struct KeyFrame {
    /// Id, equal to its index in the arena.
    pub id: KeyFrameId,
    /// Sequence number of the frame it was made from.
    pub seq: u64,
    /// Capture time of that frame, nanoseconds.
    pub timestamp_ns: i64,
    /// `T_world_cam`, the latest estimate.
    pub pose: Pose,
    /// Downsampled cloud with covariances, camera frame.
    pub cloud: Arc<Cloud>,
    /// Features with 3D points, camera frame.
    pub features: Arc<Features>,
    /// The keyframe this one was tracked against and the frontend's pose of it when this one
    /// was made (the backend re-anchors on its optimised pose and links the two).
    pub anchor: Option<(KeyFrameId, Pose)>,
    /// Intensity/depth pyramid for dense alignment; `None` for keyframes restored without
    /// images (they fall back to GICP).
    pub dense: Option<Arc<Pyramid>>,
    /// Set while `features` is still to be extracted (see [`KeyFrame::complete`]).
    pub pending: Option<Arc<KeyFrameSource>>,
}

impl KeyFrame {
    /// Extracts the features of a keyframe made with them deferred; true when it did.
    pub fn complete(&mut self, extractor: &mut FeatureExtractor) -> Result<bool> {
        let Some(src) = self.pending.take() else {
            return Ok(false);
        };
        self.features = Arc::new(extractor.extract(&src.color, &src.depth, &src.intrinsics)?);
        Ok(true)
    }
}

/// Keyframes in creation order.
#[derive(Debug, Clone, Default)]
pub struct KeyFrames {
    frames: Vec<KeyFrame>,
}

impl KeyFrames {
    /// The id the next keyframe gets.
    pub fn next_id(&self) -> KeyFrameId {
        KeyFrameId(self.frames.len() as u64)
    }

    /// Adds a keyframe (its id must be `next_id()`); returns the id.
    pub fn push(&mut self, mut kf: KeyFrame) -> KeyFrameId {
        kf.id = self.next_id();
        let id = kf.id;
        self.frames.push(kf);
        id
    }

    /// The keyframe with this id.
    pub fn get(&self, id: KeyFrameId) -> Option<&KeyFrame> {
        self.frames.get(id.0 as usize)
    }

    /// Sets a keyframe's pose; false for an unknown id.
    pub fn set_pose(&mut self, id: KeyFrameId, pose: Pose) -> bool {
        match self.frames.get_mut(id.0 as usize) {
            Some(kf) => {
                kf.pose = pose;
                true
            }
            None => false,
        }
    }

    /// Gives a deferred keyframe the features extracted elsewhere; false for an unknown id.
    pub fn set_features(&mut self, id: KeyFrameId, features: Arc<Features>) -> bool {
        match self.frames.get_mut(id.0 as usize) {
            Some(kf) => {
                kf.features = features;
                kf.pending = None;
                true
            }
            None => false,
        }
    }

    /// All keyframes, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &KeyFrame> {
        self.frames.iter()
    }

    /// The last `n` keyframes, oldest first.
    pub fn recent(&self, n: usize) -> &[KeyFrame] {
        &self.frames[self.frames.len().saturating_sub(n)..]
    }

    /// The newest keyframe.
    pub fn last(&self) -> Option<&KeyFrame> {
        self.frames.last()
    }

    /// Number of keyframes.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True before the first keyframe.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}
