//! The keyframe arena: keyframes addressed by `KeyFrameId` (their index), no pointers.

use crate::cloud::Cloud;
use crate::features::Features;
use crate::pyramid::Pyramid;
use gs_core::{KeyFrameId, Pose};
use std::sync::Arc;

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
    /// The frontend's pose of the previous keyframe when this one was made (re-anchoring).
    pub anchor: Option<Pose>,
    /// Intensity/depth pyramid for dense alignment; `None` for keyframes restored without
    /// images (they fall back to GICP).
    pub dense: Option<Arc<Pyramid>>,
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
