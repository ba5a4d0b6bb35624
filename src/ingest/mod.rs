//! The drone API: the tonic `Ingest` service (OpenSession, StreamFrames, CloseSession) over
//! the session manager, plus frame validation/decoding.

pub mod autopilot_clock;
pub mod decode;
#[cfg(test)]
mod hostile_tests;
pub mod limits;
pub mod mavlink;
mod stream;
pub mod synth;
pub mod telemetry;

use crate::pipeline::PipelineKind;
use crate::proto::{self, ingest_server::Ingest};
use crate::service::auth::Principal;
use crate::service::{OpenRequest, Sessions};
use crate::Error;
use tonic::{Request, Response, Status};

/// The tonic service.
#[derive(Clone)]
pub struct IngestService {
    sessions: Sessions,
}

impl IngestService {
    /// Serves the drone API over `sessions`.
    pub fn new(sessions: Sessions) -> Self {
        Self { sessions }
    }

    /// Who sent `request` (its `authorization: Bearer` metadata): UNAUTHENTICATED otherwise.
    async fn caller<T>(&self, request: &Request<T>) -> Result<Principal, Status> {
        let header = request
            .metadata()
            .get("authorization")
            .and_then(|v| v.to_str().ok());
        Ok(self.sessions.auth().authenticate(header).await?)
    }

    /// The tonic server, with a decoding limit sized to the largest legitimate frame (see
    /// [`crate::config::IngestConfig::max_message_bytes`]).
    pub fn into_server(self) -> proto::ingest_server::IngestServer<Self> {
        let max = self.sessions.config().ingest.max_message_bytes();
        proto::ingest_server::IngestServer::new(self).max_decoding_message_size(max)
    }
}

/// Converts the proto request into the service's form.
pub fn open_request(r: proto::OpenSessionRequest) -> Result<OpenRequest, Error> {
    let storage_only = r.pipelines == [proto::Pipeline::None as i32];
    let pipelines = r
        .pipelines
        .iter()
        .filter(|_| !storage_only)
        .map(|&p| {
            PipelineKind::from_proto(p)
                .ok_or_else(|| Error::InvalidArgument(format!("unknown pipeline value {p}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let detector_2d = crate::pipeline::detector2d::name_from_proto(r.detector_2d)
        .map_err(Error::InvalidArgument)?;
    Ok(OpenRequest {
        drone_id: r.drone_id,
        intrinsics: r.intrinsics,
        depth_scale: r.depth_scale,
        frame_rate: r.frame_rate,
        pipelines,
        storage_only,
        resume_session_id: r.resume_session_id,
        store_frames: r.store_frames,
        wait_for_perception: r.wait_for_perception.unwrap_or(false),
        gps_sigma_m: match r.gps_sigma_m {
            Some(s) if !(s.is_finite() && s > 0.0 && s <= MAX_GPS_SIGMA_M) => {
                return Err(Error::InvalidArgument(format!(
                    "gps_sigma_m {s} is not in (0, {MAX_GPS_SIGMA_M}] metres"
                )))
            }
            s => s,
        },
        mavlink_system_id: match r.mavlink_system_id {
            Some(id) if !(1..=u32::from(u8::MAX)).contains(&id) => {
                return Err(Error::InvalidArgument(format!(
                    "mavlink_system_id {id} is not in [1, 255]"
                )))
            }
            id => id,
        },
        camera_pitch_deg: match r.camera_pitch_deg {
            Some(p) if !(p.is_finite() && p.abs() <= 90.0) => {
                return Err(Error::InvalidArgument(format!(
                    "camera_pitch_deg {p} is not in [-90, 90] degrees"
                )))
            }
            p => p,
        },
        detector_2d: detector_2d.map(str::to_string),
    })
}

/// Least precise GNSS a session may declare, metres (beyond it a fix places nobody).
const MAX_GPS_SIGMA_M: f64 = 1000.0;

#[tonic::async_trait]
impl Ingest for IngestService {
    async fn open_session(
        &self,
        request: Request<proto::OpenSessionRequest>,
    ) -> Result<Response<proto::OpenSessionResponse>, Status> {
        let who = self.caller(&request).await?;
        let opened = self
            .sessions
            .open_as(&who, open_request(request.into_inner())?)
            .await?;
        Ok(Response::new(proto::OpenSessionResponse {
            session_id: opened.session_id,
            last_stored_seq: opened.last_stored_seq,
            pipelines: opened
                .pipelines
                .iter()
                .map(|p| p.to_proto() as i32)
                .collect(),
        }))
    }

    type StreamFramesStream = stream::AckStream;

    async fn stream_frames(
        &self,
        request: Request<tonic::Streaming<proto::Frame>>,
    ) -> Result<Response<Self::StreamFramesStream>, Status> {
        let who = self.caller(&request).await?;
        stream::start(self.sessions.clone(), who, request.into_inner())
            .await
            .map(Response::new)
    }

    async fn close_session(
        &self,
        request: Request<proto::CloseSessionRequest>,
    ) -> Result<Response<proto::CloseSessionResponse>, Status> {
        let who = self.caller(&request).await?;
        let id = request.into_inner().session_id;
        let r = self.sessions.close_as(&who, &id).await?;
        Ok(Response::new(proto::CloseSessionResponse {
            session_id: r.id,
            frames_received: r.frames_received,
            frames_stored: r.frames_stored,
            frames_duplicate: r.frames_duplicate,
            frames_dropped: r.frames_dropped,
            frames_rejected: r.frames_rejected,
        }))
    }
}
