//! The plain records the store reads and writes (the contract with the drone side).

use chrono::{DateTime, Utc};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use utoipa::ToSchema;

pub use super::kinds::{
    EdgeKind, SessionStatus, TrackKind, TrackState, TrackStatus, TrackingState,
};

/// What a new session is opened with.
#[derive(Debug, Clone, PartialEq)]
pub struct NewSession {
    /// Session id (uuid v4 text).
    pub id: String,
    /// The drone that opened it.
    pub drone_id: String,
    /// The camera model of the session's frames.
    pub intrinsics: gs_core::Intrinsics,
    /// Depth units per metre (5000 TUM, 1000 millimetres).
    pub depth_scale: f32,
    /// Nominal frame rate, frames per second.
    pub frame_rate: f32,
    /// The pipelines that run, in run order.
    pub pipelines: Vec<crate::pipeline::PipelineKind>,
    /// Whether colour and depth blobs of every frame are stored.
    pub store_frames: bool,
    /// The built-in 2D detector ("auto", "motion_hog", "classical", "upper_body",
    /// "learned"); None = the server's default (auto).
    pub detector_2d: Option<String>,
    /// A replay: acks wait until every stage took the frame (none is skipped).
    pub wait_for_perception: bool,
    /// The drone's GNSS accuracy (horizontal standard deviation, metres); None = the default.
    pub gps_sigma_m: Option<f64>,
    /// The drone's MAVLink system id, whose telemetry positions its frames; None = none.
    pub mavlink_system_id: Option<u32>,
    /// The camera's fixed pitch under a stabilising gimbal, degrees; None = not given.
    pub camera_pitch_deg: Option<f64>,
    /// When it was opened.
    pub started_at: DateTime<Utc>,
}

/// Lens distortion as shown in the API (thesis order k1..k5).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct DistortionDoc {
    /// Radial, r^2.
    pub k1: f64,
    /// Radial, r^4.
    pub k2: f64,
    /// Tangential (p1).
    pub k3: f64,
    /// Tangential (p2).
    pub k4: f64,
    /// Radial, r^6.
    pub k5: f64,
}

/// Camera intrinsics as shown in the API (the JSON form of `gs_core::Intrinsics`).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct IntrinsicsDoc {
    /// Focal length x, pixels.
    pub fx: f64,
    /// Focal length y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Distortion; null for an ideal pinhole.
    pub distortion: Option<DistortionDoc>,
}

/// A stored session with its frame counters.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct SessionRecord {
    /// Session id.
    pub id: String,
    /// The drone that opened it.
    pub drone_id: String,
    /// Life-cycle state.
    pub status: SessionStatus,
    /// When it was opened.
    pub started_at: DateTime<Utc>,
    /// When it was closed, if it was.
    pub ended_at: Option<DateTime<Utc>>,
    /// The camera model.
    #[schema(value_type = IntrinsicsDoc)]
    pub intrinsics: gs_core::Intrinsics,
    /// Depth units per metre.
    pub depth_scale: f32,
    /// Nominal frame rate, frames per second.
    pub frame_rate: f32,
    /// The pipelines that run, in run order.
    pub pipelines: Vec<crate::pipeline::PipelineKind>,
    /// Whether frame blobs are stored.
    pub store_frames: bool,
    /// The built-in 2D detector the session chose; null = the server's default.
    pub detector_2d: Option<String>,
    /// A replay of recorded data: acks wait until every stage took the frame, none is skipped.
    pub wait_for_perception: bool,
    /// The drone's GNSS accuracy (horizontal standard deviation of its fixes, metres); null =
    /// the default 1.5 m.
    pub gps_sigma_m: Option<f64>,
    /// The drone's MAVLink system id (its autopilot's telemetry positions frames without gps).
    pub mavlink_system_id: Option<u32>,
    /// The camera's fixed pitch under a stabilising gimbal, degrees (-90 straight down): with
    /// MAVLink telemetry, frames without camera_attitude look along the vehicle's heading at it.
    pub camera_pitch_deg: Option<f64>,
    /// Frames that arrived on the stream.
    pub frames_received: u64,
    /// Frames committed to the database.
    pub frames_stored: u64,
    /// Re-sent frames that were already stored.
    pub frames_duplicate: u64,
    /// Frames dropped because the pipeline could not keep up.
    pub frames_dropped: u64,
    /// Frames rejected as malformed.
    pub frames_rejected: u64,
    /// Frames each stage processed (perception reads the stored stream and may skip frames).
    pub frames_processed: BTreeMap<String, u64>,
    /// Frames each stage skipped because it was still busy with an earlier one.
    pub frames_skipped: BTreeMap<String, u64>,
    /// Stages turned off for this session after they failed, with the reason.
    pub failed_stages: BTreeMap<String, crate::store::StageFailure>,
}

impl SessionRecord {
    /// Fills in the per-stage counts and failures.
    pub(crate) fn set_progress(&mut self, p: crate::store::StageProgress) {
        self.frames_processed = p.processed;
        self.frames_skipped = p.skipped;
        self.failed_stages = p.failed;
    }
}

/// Increments of a session's counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CountDelta {
    /// Frames that arrived.
    pub received: u64,
    /// Re-sent frames already stored.
    pub duplicate: u64,
    /// Frames dropped.
    pub dropped: u64,
    /// Frames rejected.
    pub rejected: u64,
}

/// An encoded image blob.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Blob {
    /// "image/jpeg" or "image/png".
    pub mime: String,
    /// The encoded bytes.
    pub data: Vec<u8>,
}

/// One accepted frame with everything its stages produced.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRecord {
    /// Session id.
    pub session_id: String,
    /// Sequence number, unique per session.
    pub seq: u64,
    /// Capture time, nanoseconds.
    pub timestamp_ns: i64,
    /// When the server received it.
    pub received_at: DateTime<Utc>,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Whether the frame carried depth.
    pub has_depth: bool,
    /// The GNSS fix it came with, if any.
    pub gps: Option<gs_core::GeoFix>,
    /// Colour blob, stored when the session asks for it.
    pub color: Option<Blob>,
    /// Depth blob, stored when the session asks for it.
    pub depth: Option<Blob>,
    /// The stage outputs, stored in the same transaction.
    pub outputs: StageOutputs,
}

impl FrameRecord {
    /// A record that carries only `outputs` for frame `seq` of a session, finished at `at`
    /// (what `insert_outputs` reads for results stored after their frame); the other frame
    /// fields are not written.
    pub(crate) fn outputs_only(
        session_id: &str,
        seq: u64,
        at: chrono::DateTime<chrono::Utc>,
        outputs: StageOutputs,
    ) -> Self {
        Self {
            session_id: session_id.to_owned(),
            seq,
            timestamp_ns: 0,
            received_at: at,
            width: 0,
            height: 0,
            has_depth: false,
            gps: None,
            color: None,
            depth: None,
            outputs,
        }
    }
}

/// What the perception stages produced for one frame; later stages add fields here.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StageOutputs {
    /// 2D and 3D detections.
    pub detections: Vec<DetectionRecord>,
    /// Track summaries to insert or update.
    pub tracks: Vec<TrackUpsert>,
    /// Per-frame track states.
    pub track_states: Vec<TrackStateRecord>,
    /// A keyframe made from this frame.
    pub keyframe: Option<KeyframeRecord>,
    /// New pose-graph edges.
    pub edges: Vec<EdgeRecord>,
    /// Camera pose T_world_cam, TUM order tx ty tz qx qy qz qw.
    pub pose: Option<[f64; 7]>,
    /// The SLAM tracking state.
    pub tracking_state: Option<TrackingState>,
    /// SLAM outputs beyond the pose: the reference keyframe and a new map version.
    pub slam: SlamOutputs,
}

/// What the SLAM stage stores with a frame besides its pose, keyframe and edges.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SlamOutputs {
    /// The keyframe the frame's pose was tracked against, and the pose relative to it.
    pub reference: Option<KeyframeRef>,
    /// Keyframe poses the pose-graph optimisation moved since the last frame; stored as a new
    /// map version when not empty.
    pub map_update: Vec<KeyframePose>,
    /// Features the backend extracted for keyframes stored earlier without them (SIFT is kept
    /// off the frame path); written into those keyframes' rows.
    pub keyframe_features: Vec<KeyframeFeatures>,
}

/// The serialized features of a stored keyframe, filled in after its row was written.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyframeFeatures {
    /// Keyframe id.
    pub kf_id: u64,
    /// Serialized features (the SLAM crate's format).
    pub features: Vec<u8>,
}

/// A frame's reference keyframe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyframeRef {
    /// Keyframe id.
    pub kf_id: u64,
    /// T_kf_cam, TUM order.
    pub relative: [f64; 7],
}

/// One keyframe's pose in a map version.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct KeyframePose {
    /// Keyframe id.
    pub kf_id: u64,
    /// T_world_cam, TUM order.
    pub pose: [f64; 7],
}

/// One detection of a frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DetectionRecord {
    /// 2D (image) or 3D (people in depth).
    pub kind: TrackKind,
    /// The detector that produced it.
    pub source: String,
    /// Image box, pixels.
    #[schema(value_type = Option<BBoxDoc>)]
    pub bbox: Option<gs_core::BBox>,
    /// 3D position, metres, camera frame.
    pub position: Option<[f64; 3]>,
    /// Detector confidence.
    pub confidence: f64,
    /// Detector-specific attributes.
    #[schema(value_type = Object)]
    pub attrs: serde_json::Value,
}

/// An image box, the one shape of every response (REST, SSE, finds): `x` left, `y` top, `w`
/// width, `h` height, in pixels.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct BBoxDoc {
    /// Left edge.
    pub x: f64,
    /// Top edge.
    pub y: f64,
    /// Width.
    pub w: f64,
    /// Height.
    pub h: f64,
}

/// One skeleton keypoint: OpenPose's 18 parts (nose, neck, right_shoulder, right_elbow,
/// right_wrist, left_shoulder, left_elbow, left_wrist, right_hip, right_knee, right_ankle,
/// left_hip, left_knee, left_ankle, right_eye, left_eye, right_ear, left_ear).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct KeypointDoc {
    /// Body part.
    pub name: String,
    /// Image position, pixels.
    pub x: f64,
    /// Image position, pixels.
    pub y: f64,
    /// Camera-frame position, metres (x right, y down, z forward), when the frame has depth.
    pub xyz: Option<[f64; 3]>,
    /// Heatmap peak, 0-1.
    pub confidence: f64,
}

/// A head's location and orientation from a skeleton's face keypoints.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct HeadPoseDoc {
    /// Head centre, camera frame (x right, y down, z forward), metres.
    pub position: [f64; 3],
    /// Unit direction the face looks to, camera frame.
    pub facing: [f64; 3],
    /// 0 facing the camera, positive turned toward the image's right, +-180 the back of the
    /// head, degrees (about gravity's up when the drone sends its attitude, else the image's).
    pub yaw_deg: Option<f64>,
    /// Elevation of the face's direction, degrees (+90 face up).
    pub pitch_deg: Option<f64>,
}

/// A person's posture.
#[derive(Debug, Clone, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum PostureDoc {
    /// Upright on their legs.
    Standing,
    /// Torso upright, thighs not.
    Sitting,
    /// Torso near horizontal.
    Lying,
    /// Too little of the body was found to tell.
    Unknown,
}

/// A track summary (inserted, or updated when it exists).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct TrackUpsert {
    /// Track id, unique per session and kind.
    pub track_id: u64,
    /// 2D or 3D.
    pub kind: TrackKind,
    /// Its life-cycle status.
    pub status: TrackStatus,
    /// First frame it was seen in (kept from the first insert).
    pub first_seq: u64,
    /// Last frame it was seen in.
    pub last_seq: u64,
    /// Frames from its first to its last detection, `last_seq - first_seq + 1` (bridged gaps
    /// and frames a stage skipped included; predictions after `last_seq` are not).
    pub length: u64,
}

/// A track's state in one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TrackStateRecord {
    /// Track id.
    pub track_id: u64,
    /// 2D or 3D.
    pub kind: TrackKind,
    /// Image box, pixels.
    #[schema(value_type = Option<BBoxDoc>)]
    pub bbox: Option<gs_core::BBox>,
    /// Velocity (pixels/frame in 2D, m/s in 3D).
    pub velocity: Vec<f64>,
    /// Head position, camera frame, metres.
    pub head: Option<[f64; 3]>,
    /// Head position, map frame, metres: SLAM's map when the session runs SLAM (the track
    /// is followed there), else the drone's odometry world when it sends pose hints.
    pub head_map: Option<[f64; 3]>,
    /// The tracker's state of it in this frame.
    pub state: TrackState,
    /// Whether the state is a prediction without a measurement.
    pub predicted: bool,
    /// The person's skeleton estimated on this frame (2D tracks; absent on frames it was not
    /// estimated on: it is refreshed about once a second per person).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Vec<KeypointDoc>>)]
    pub keypoints: Option<Vec<gs_mtdt::skeleton::Keypoint>>,
    /// The person's posture from their latest skeleton (absent until one was estimated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<PostureDoc>)]
    pub posture: Option<gs_mtdt::posture::Posture>,
    /// The head's location and orientation from this frame's skeleton, when its face's
    /// keypoints had depth (camera frame; yaw 0 = facing the camera).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<HeadPoseDoc>)]
    pub head_pose: Option<gs_mtdt::head_pose::HeadPose>,
    /// The earlier frame this state belongs to, when a stage learns it only later (a track's
    /// states before its confirmation, a gap closed by re-detection, a 3D frame tracked once
    /// SLAM's pose of it came); None: the frame itself.
    /// Internal to the commit: the stored state's `seq` says the frame.
    #[serde(skip)]
    pub backfill_seq: Option<u64>,
}

/// A SLAM keyframe with its images.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyframeRecord {
    /// Keyframe id, unique per session.
    pub kf_id: u64,
    /// Pose T_world_cam, TUM order.
    pub pose: [f64; 7],
    /// Colour image, JPEG.
    pub color_jpeg: Vec<u8>,
    /// Depth image, 16-bit PNG.
    pub depth_png: Vec<u8>,
    /// Serialized features (the SLAM crate's format); empty until the backend has extracted
    /// them (see [`SlamOutputs::keyframe_features`]).
    pub features: Vec<u8>,
}

/// A pose-graph edge between two keyframes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EdgeRecord {
    /// Source keyframe.
    pub from_kf: u64,
    /// Target keyframe.
    pub to_kf: u64,
    /// Odometry or loop closure.
    pub kind: EdgeKind,
    /// Relative pose from -> to, TUM order.
    pub relative: [f64; 7],
    /// 6x6 information matrix, row-major.
    pub information: Vec<f64>,
}

/// Whether a committed frame was new.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommitOutcome {
    /// Stored now.
    Inserted,
    /// Already stored; nothing was written.
    Duplicate,
}

/// A frame range query; bounds are inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameQuery {
    /// Lowest seq, inclusive.
    pub from_seq: Option<u64>,
    /// Highest seq, inclusive.
    pub to_seq: Option<u64>,
    /// Most rows returned.
    pub limit: u32,
}

/// A stored frame's metadata.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct FrameMeta {
    /// Sequence number.
    pub seq: u64,
    /// Capture time, nanoseconds.
    pub timestamp_ns: i64,
    /// When the server received it.
    pub received_at: DateTime<Utc>,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Whether the frame carried depth.
    pub has_depth: bool,
    /// Whether its colour image is stored.
    pub has_color_blob: bool,
    /// Whether its depth image is stored.
    pub has_depth_blob: bool,
    /// Camera pose T_world_cam, TUM order, when SLAM ran.
    pub pose: Option<[f64; 7]>,
    /// SLAM tracking state.
    pub tracking_state: Option<TrackingState>,
    /// The GNSS fix it came with (WGS84 `lat`, `lon` degrees, `alt` metres above the
    /// ellipsoid), if any.
    #[schema(value_type = Option<Object>)]
    pub gps: Option<gs_core::GeoFix>,
    /// The stages that processed this frame, in the order they finished.
    pub stages: Vec<String>,
}

/// A stored detection with its frame.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StoredDetection {
    /// The frame's seq.
    pub seq: u64,
    /// The detection.
    #[serde(flatten)]
    pub detection: DetectionRecord,
}

/// A stored track state with its frame.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StoredTrackState {
    /// The frame's seq.
    pub seq: u64,
    /// The state.
    #[serde(flatten)]
    pub state: TrackStateRecord,
}

/// A keyframe without its images.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct KeyframeMeta {
    /// Keyframe id.
    pub kf_id: u64,
    /// The frame it was made from.
    pub seq: u64,
    /// The map version it belongs to.
    pub map_version: u64,
    /// Pose T_world_cam, TUM order.
    pub pose: [f64; 7],
}
