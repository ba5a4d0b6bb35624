//! Opening and resuming sessions: validation of what a drone sends in OpenSession.

use super::limits::{check_drone_id, check_intrinsics};
use super::Sessions;
use crate::pipeline::PipelineKind;
use crate::store::NewSession;
use crate::{Error, Result};
use gs_core::{Distortion, Intrinsics};

/// What a drone asks for (the service-side form of `OpenSessionRequest`).
#[derive(Debug, Clone, Default)]
pub struct OpenRequest {
    /// The drone's id.
    pub drone_id: String,
    /// The camera; `None` when the request had none.
    pub intrinsics: Option<crate::proto::CameraIntrinsics>,
    /// Depth units per metre; 0 = the configured default.
    pub depth_scale: f32,
    /// Nominal frame rate; 0 = unknown.
    pub frame_rate: f32,
    /// Requested pipelines; empty = every pipeline the frames allow.
    pub pipelines: Vec<PipelineKind>,
    /// Run no pipeline at all: the frames are only stored (`PIPELINE_NONE`).
    pub storage_only: bool,
    /// Resume this session instead of opening a new one.
    pub resume_session_id: Option<String>,
    /// Store every frame's blobs; `None` = the configured default.
    pub store_frames: Option<bool>,
    /// A replay: acks wait until every stage took the frame.
    pub wait_for_perception: bool,
    /// The drone's GNSS accuracy, metres; `None` = the default.
    pub gps_sigma_m: Option<f64>,
    /// The drone's MAVLink system id (1-255); `None` = no telemetry.
    pub mavlink_system_id: Option<u32>,
    /// The camera's fixed pitch under a gimbal, degrees; `None` = not given.
    pub camera_pitch_deg: Option<f64>,
    /// The built-in 2D detector's stored name; `None` = the default.
    pub detector_2d: Option<String>,
}

/// The answer to an open or resume.
#[derive(Debug, Clone)]
pub struct Opened {
    /// The session id.
    pub session_id: String,
    /// Highest stored seq, 0 if none.
    pub last_stored_seq: u64,
    /// The pipelines the session runs.
    pub pipelines: Vec<PipelineKind>,
}

/// The session camera of a request, checked against the physical ranges.
pub(crate) fn intrinsics(req: &OpenRequest, max_pixels: u64) -> Result<Intrinsics> {
    let p = req
        .intrinsics
        .as_ref()
        .ok_or_else(|| Error::InvalidArgument("intrinsics are required".into()))?;
    let k = Intrinsics {
        fx: p.fx,
        fy: p.fy,
        cx: p.cx,
        cy: p.cy,
        width: p.width,
        height: p.height,
        distortion: Distortion::from_slice(&p.distortion)?,
    };
    check_intrinsics(&k, max_pixels)?;
    Ok(k)
}

impl Sessions {
    /// [`Sessions::open`] for `who`: a drone token opens and resumes only sessions of its own
    /// drone, an admin any, an operator none.
    pub async fn open_as(&self, who: &super::auth::Principal, req: OpenRequest) -> Result<Opened> {
        match req.resume_session_id.as_deref().filter(|s| !s.is_empty()) {
            Some(id) => who.may_use_session(&self.streamable(id).await?)?,
            None => who.may_fly(req.drone_id.trim())?,
        }
        self.open(req).await
    }

    /// Opens a new session, or resumes `resume_session_id` (NOT_FOUND when unknown,
    /// FAILED_PRECONDITION when closed).
    pub async fn open(&self, req: OpenRequest) -> Result<Opened> {
        if let Some(id) = req.resume_session_id.as_deref().filter(|s| !s.is_empty()) {
            return self.resume(id).await;
        }
        if req.drone_id.trim().is_empty() {
            return Err(Error::InvalidArgument("drone_id is required".into()));
        }
        check_drone_id(req.drone_id.trim())?;
        self.check_room()?;
        let k = intrinsics(&req, self.config().ingest.max_pixels)?;
        // 0 is proto3's "unset": the configured default applies.
        let s = req.depth_scale;
        let depth_scale = if s == 0.0 {
            self.config().ingest.default_depth_scale
        } else if s.is_finite() && s > 0.0 {
            s
        } else {
            return Err(Error::InvalidArgument(format!(
                "depth_scale must be positive (units per metre), got {s}"
            )));
        };
        if !(req.frame_rate.is_finite() && req.frame_rate >= 0.0) {
            return Err(Error::InvalidArgument(format!(
                "frame_rate must be >= 0, got {}",
                req.frame_rate
            )));
        }
        // Empty = all of them; stages that need depth skip colour-only frames at run time.
        let mut pipelines = if req.storage_only {
            Vec::new()
        } else if req.pipelines.is_empty() {
            PipelineKind::ALL.to_vec()
        } else {
            req.pipelines.clone()
        };
        pipelines.sort();
        pipelines.dedup();
        let rec = self
            .store()
            .create_session(&NewSession {
                id: uuid::Uuid::new_v4().to_string(),
                drone_id: req.drone_id.trim().to_string(),
                intrinsics: k,
                depth_scale,
                frame_rate: req.frame_rate,
                pipelines: pipelines.clone(),
                store_frames: req
                    .store_frames
                    .unwrap_or(self.config().ingest.store_frames),
                wait_for_perception: req.wait_for_perception,
                gps_sigma_m: req.gps_sigma_m,
                mavlink_system_id: req.mavlink_system_id,
                camera_pitch_deg: req.camera_pitch_deg,
                detector_2d: req.detector_2d.clone(),
                started_at: chrono::Utc::now(),
            })
            .await?;
        tracing::info!(session = %rec.id, drone = %rec.drone_id, "session opened");
        Ok(Opened {
            session_id: rec.id,
            last_stored_seq: 0,
            pipelines,
        })
    }

    async fn resume(&self, id: &str) -> Result<Opened> {
        let rec = self.streamable(id).await?;
        // Attaching makes sure the pipeline runs (restarted after a crash if needed).
        let p = self.attach(id).await?;
        let last = self.store().max_stored_seq(id).await?.unwrap_or(0);
        tracing::info!(session = %id, last_stored_seq = last, "session resumed");
        Ok(Opened {
            session_id: rec.id,
            last_stored_seq: last,
            pipelines: p.info().pipelines.clone(),
        })
    }
}
