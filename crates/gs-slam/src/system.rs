//! Frontend and backend run in turn on one thread (evaluation, tests); the service runs the
//! backend on its own worker instead. Keeps each frame's pose relative to its keyframe so the
//! trajectory follows the optimised map.

use crate::backend::{Backend, BackendUpdate};
use crate::config::SlamConfig;
use crate::frontend::{Frontend, TrackOutput, TrackingState};
use crate::keyframes::KeyFrames;
use crate::Result;
use gs_core::{Intrinsics, KeyFrameId, Pose, RgbdFrame};

/// One frame of the trajectory.
#[derive(Debug, Clone)]
pub struct FrameRecord {
    /// Sequence number.
    pub seq: u64,
    /// Capture time, nanoseconds.
    pub timestamp_ns: i64,
    /// Tracking state.
    pub state: TrackingState,
    /// Reference keyframe and `T_kf_cam`, `None` when lost.
    pub reference: Option<(KeyFrameId, Pose)>,
}

/// Per frame: timestamp and `T_world_cam` as its reference keyframe's pose in `kfs` times the
/// frame's pose relative to it (`None` when lost).
pub fn trajectory(frames: &[FrameRecord], kfs: &KeyFrames) -> Vec<(i64, Option<Pose>)> {
    frames
        .iter()
        .map(|f| {
            let pose = f
                .reference
                .and_then(|(id, rel)| kfs.get(id).map(|k| k.pose * rel));
            (f.timestamp_ns, pose)
        })
        .collect()
}

/// The whole SLAM system, synchronous.
pub struct Slam {
    frontend: Frontend,
    backend: Backend,
    frames: Vec<FrameRecord>,
}

impl Slam {
    /// A system for one camera.
    pub fn new(cfg: &SlamConfig, intrinsics: &Intrinsics) -> Result<Self> {
        Ok(Self {
            frontend: Frontend::new(cfg, intrinsics)?,
            backend: Backend::new(cfg),
            frames: Vec::new(),
        })
    }

    /// Tracks a frame; runs the backend when it made a keyframe.
    pub fn process(&mut self, frame: &RgbdFrame) -> Result<TrackOutput> {
        let out = self.track(frame)?;
        if let Some(kf) = out.new_keyframe.clone() {
            self.map_keyframe(kf)?;
        }
        Ok(out)
    }

    /// The frontend half of [`Slam::process`] (time it separately).
    pub fn track(&mut self, frame: &RgbdFrame) -> Result<TrackOutput> {
        let out = self.frontend.track(frame)?;
        self.frames.push(FrameRecord {
            seq: frame.seq,
            timestamp_ns: frame.timestamp_ns,
            state: out.state,
            reference: out.reference,
        });
        Ok(out)
    }

    /// The backend half of [`Slam::process`]; returns what the backend changed (applied to
    /// the frontend already).
    pub fn map_keyframe(&mut self, kf: crate::keyframes::KeyFrame) -> Result<BackendUpdate> {
        let up = self.backend.add_keyframe(kf)?;
        self.frontend.apply_update(&up)?;
        Ok(up)
    }

    /// The backend (keyframes at optimised poses, edges, loops).
    pub fn backend(&self) -> &Backend {
        &self.backend
    }

    /// Per frame: timestamp and `T_world_cam` at the optimised keyframe poses (`None` if lost).
    pub fn trajectory(&self) -> Vec<(i64, Option<Pose>)> {
        trajectory(&self.frames, self.backend.keyframes())
    }

    /// The per-frame records.
    pub fn frames(&self) -> &[FrameRecord] {
        &self.frames
    }
}
