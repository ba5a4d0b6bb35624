//! The `Stage` trait the perception pipelines implement, and what a stage sees and fills in
//! for each frame.

use crate::pipeline::events::StageEvent;
use crate::pipeline::live::{LiveBoard, LiveParts};
use crate::pipeline::PipelineKind;
use crate::proto;
use crate::store::StageOutputs;
use gs_core::{Intrinsics, RgbdFrame};
use std::sync::Arc;

/// What the server's configuration fixes for every session's stages.
#[derive(Debug, Clone, Copy, Default)]
pub struct StageOptions {
    /// SLAM leaves out the people the drone and the 2D stage found (`pipeline`
    /// `slam_leave_out_people`).
    pub slam_leave_out_people: bool,
}

/// What a session fixes for its stages.
#[derive(Debug, Clone)]
pub struct SessionInfo {
    /// Session id (uuid text).
    pub id: String,
    /// The drone that flies it.
    pub drone_id: String,
    /// Camera model of colour and (registered) depth.
    pub intrinsics: Intrinsics,
    /// Depth units per metre.
    pub depth_scale: f32,
    /// Nominal frame rate, Hz (0 = unknown).
    pub frame_rate: f32,
    /// The pipelines chosen for the session, in run order.
    pub pipelines: Vec<PipelineKind>,
    /// Store colour/depth blobs of every frame.
    pub store_frames: bool,
    /// The built-in 2D detector the session chose (`None` = the default).
    pub detector_2d: Option<gs_mtdt::DetectorKind>,
    /// A replay: acks wait until every stage took the frame, so no stage skips one.
    pub wait_for_perception: bool,
    /// The drone's GNSS accuracy (horizontal standard deviation, metres); `None` = default.
    pub gps_sigma_m: Option<f64>,
}

/// Live results sent back in the frame's ack.
#[derive(Debug, Clone, Default)]
pub struct LiveResults {
    /// Confirmed 2D tracks.
    pub tracks: Vec<proto::Track2D>,
    /// 3D people.
    pub people: Vec<proto::Person3D>,
    /// Current camera pose (T_world_cam).
    pub pose: Option<proto::Pose>,
    /// SLAM tracking state.
    pub tracking: proto::TrackingState,
    /// The frame became a keyframe.
    pub keyframe: bool,
}

/// Per-frame scratch a stage reads and writes. Each stage runs on its own thread; what it sees
/// of another is SLAM's: `live.pose`, set before `process` to the SLAM pose of the same frame
/// when SLAM has already tracked it (the 3D stage's map-frame heads), and `slam`, SLAM's
/// results by seq (for results that wait for a frame's pose).
#[derive(Debug)]
pub struct StageContext {
    /// The session.
    pub session: Arc<SessionInfo>,
    /// Stored in the same transaction as the frame.
    pub outputs: StageOutputs,
    /// Sent in the ack.
    pub live: LiveResults,
    /// The frame `live` belongs to: set by the runner to the frame processed; a stage whose
    /// live results of this call belong to an earlier frame says which, `None` when it has
    /// none new (the acks keep showing the newest it had).
    pub live_seq: Option<u64>,
    /// Boxes the drone detected itself (proto `Frame.detections`), for the 2D tracker.
    pub external: Vec<gs_core::Detection2D>,
    /// Live events (track changes); published on the event bus after the frame commits.
    pub events: Vec<StageEvent>,
    /// The session's SLAM results by seq (`None` outside a running session, e.g. in tests).
    pub slam: Option<Arc<LiveBoard>>,
}

impl StageContext {
    /// Empty outputs for one frame of `session`.
    pub fn new(session: Arc<SessionInfo>) -> Self {
        Self {
            session,
            outputs: StageOutputs::default(),
            live: LiveResults::default(),
            live_seq: None,
            external: Vec::new(),
            events: Vec::new(),
            slam: None,
        }
    }
}

/// A stage failure; the frame is still stored (its data is valid), the error is logged and
/// counted.
#[derive(Debug, thiserror::Error)]
#[error("stage {stage}: {message}")]
pub struct StageError {
    /// The stage's name.
    pub stage: &'static str,
    /// What went wrong.
    pub message: String,
}

/// One perception step of a session pipeline. It runs on a thread of its own (CPU work, never
/// on the async runtime), reads committed frames and keeps its state (trackers, map) between
/// frames.
pub trait Stage: Send {
    /// Short name for logs and metrics, e.g. "mtdt2d".
    fn name(&self) -> &'static str;
    /// True when the stage cannot use colour-only frames (they are then skipped for it).
    fn needs_depth(&self) -> bool {
        false
    }
    /// Which parts of `ctx.live` this stage fills in (the acks show the newest of each part).
    fn live_parts(&self) -> LiveParts {
        LiveParts::NONE
    }
    /// Processes one frame, writing into `ctx.outputs`, `ctx.live` and `ctx.events`.
    fn process(&mut self, frame: &RgbdFrame, ctx: &mut StageContext) -> Result<(), StageError>;
    /// Called once when the session closes, after its last frame: puts what the stage still
    /// holds (e.g. a backend's results in flight, waiting at most `wait`) into `ctx.outputs`
    /// and `ctx.events`; they are stored with the session's last stored frame. Only edges,
    /// map updates and track upserts/states belong here (no detections, keyframe or pose).
    fn finish_session(
        &mut self,
        _ctx: &mut StageContext,
        _wait: std::time::Duration,
    ) -> Result<(), StageError> {
        Ok(())
    }
}
