//! Raw rows as both backends return them, and their checked conversion to the records.

use super::{from_json, to_u32, to_u64, types::*, SessionStatus};
use chrono::{DateTime, Utc};

/// The columns of `sessions` that `SessionRow` reads (a macro so `concat!` keeps SQL static).
macro_rules! session_columns {
    () => {
        "id, drone_id, status, started_at, ended_at, intrinsics, depth_scale, frame_rate, \
         pipelines, store_frames, detector_2d, wait_for_perception, gps_sigma_m, mavlink_system_id, camera_pitch_deg, frames_received, frames_stored, \
         frames_duplicate, frames_dropped, frames_rejected"
    };
}
pub(crate) use session_columns;

/// A `sessions` row.
#[derive(sqlx::FromRow)]
pub(crate) struct SessionRow {
    id: String,
    drone_id: String,
    status: String,
    started_at: DateTime<Utc>,
    ended_at: Option<DateTime<Utc>>,
    intrinsics: String,
    depth_scale: f64,
    frame_rate: f64,
    pipelines: String,
    store_frames: bool,
    detector_2d: Option<String>,
    wait_for_perception: bool,
    gps_sigma_m: Option<f64>,
    mavlink_system_id: Option<i64>,
    camera_pitch_deg: Option<f64>,
    frames_received: i64,
    frames_stored: i64,
    frames_duplicate: i64,
    frames_dropped: i64,
    frames_rejected: i64,
}

impl SessionRow {
    /// The record, with every stored value checked.
    pub(crate) fn into_record(self) -> crate::Result<SessionRecord> {
        Ok(SessionRecord {
            status: SessionStatus::parse(&self.status)?,
            intrinsics: from_json(&self.intrinsics, "intrinsics")?,
            pipelines: from_json(&self.pipelines, "pipelines")?,
            // Stored as f64 so PostgreSQL and SQLite bind the same type; the values came from f32.
            depth_scale: self.depth_scale as f32,
            frame_rate: self.frame_rate as f32,
            store_frames: self.store_frames,
            detector_2d: self.detector_2d,
            wait_for_perception: self.wait_for_perception,
            gps_sigma_m: self.gps_sigma_m,
            mavlink_system_id: self
                .mavlink_system_id
                .map(|v| to_u32(v, "mavlink_system_id"))
                .transpose()?,
            camera_pitch_deg: self.camera_pitch_deg,
            frames_received: to_u64(self.frames_received, "frames_received")?,
            frames_stored: to_u64(self.frames_stored, "frames_stored")?,
            frames_duplicate: to_u64(self.frames_duplicate, "frames_duplicate")?,
            frames_dropped: to_u64(self.frames_dropped, "frames_dropped")?,
            frames_rejected: to_u64(self.frames_rejected, "frames_rejected")?,
            frames_processed: Default::default(),
            frames_skipped: Default::default(),
            failed_stages: Default::default(),
            id: self.id,
            drone_id: self.drone_id,
            started_at: self.started_at,
            ended_at: self.ended_at,
        })
    }
}

/// A `frames` row with its blob flags.
#[derive(sqlx::FromRow)]
pub(crate) struct FrameRow {
    seq: i64,
    timestamp_ns: i64,
    received_at: DateTime<Utc>,
    width: i64,
    height: i64,
    has_depth: bool,
    has_color_blob: bool,
    has_depth_blob: bool,
    pose: Option<String>,
    tracking_state: Option<String>,
    stages: String,
    gps_lat: Option<f64>,
    gps_lon: Option<f64>,
    gps_alt: Option<f64>,
}

impl FrameRow {
    /// The metadata record.
    pub(crate) fn into_meta(self) -> crate::Result<FrameMeta> {
        Ok(FrameMeta {
            seq: to_u64(self.seq, "seq")?,
            timestamp_ns: self.timestamp_ns,
            received_at: self.received_at,
            width: to_u32(self.width, "width")?,
            height: to_u32(self.height, "height")?,
            has_depth: self.has_depth,
            has_color_blob: self.has_color_blob,
            has_depth_blob: self.has_depth_blob,
            pose: self
                .pose
                .as_deref()
                .map(|p| from_json(p, "pose"))
                .transpose()?,
            tracking_state: self
                .tracking_state
                .as_deref()
                .map(super::TrackingState::parse)
                .transpose()?,
            gps: match (self.gps_lat, self.gps_lon, self.gps_alt) {
                (Some(lat), Some(lon), Some(alt)) => gs_core::GeoFix::new(lat, lon, alt).ok(),
                _ => None,
            },
            stages: self
                .stages
                .split(',')
                .filter(|s| !s.is_empty())
                .map(str::to_owned)
                .collect(),
        })
    }
}

/// Rebuilds an optional box from its four nullable columns.
/// A stored posture name (an unknown one is an error naming the column, not a panic).
fn parse_posture(s: &str) -> crate::Result<gs_mtdt::posture::Posture> {
    gs_mtdt::posture::Posture::parse(s).ok_or_else(|| {
        crate::Error::Internal(format!("unknown posture {s:?} in track_states.posture"))
    })
}

fn bbox(x: Option<f64>, y: Option<f64>, w: Option<f64>, h: Option<f64>) -> Option<gs_core::BBox> {
    Some(gs_core::BBox::new(x?, y?, w?, h?))
}

/// A `detections` row.
#[derive(sqlx::FromRow)]
pub(crate) struct DetectionRow {
    seq: i64,
    kind: String,
    source: String,
    bbox_x: Option<f64>,
    bbox_y: Option<f64>,
    bbox_w: Option<f64>,
    bbox_h: Option<f64>,
    position: Option<String>,
    confidence: f64,
    attrs: String,
}

impl DetectionRow {
    /// The record with its frame.
    pub(crate) fn into_record(self) -> crate::Result<StoredDetection> {
        Ok(StoredDetection {
            seq: to_u64(self.seq, "seq")?,
            detection: DetectionRecord {
                bbox: bbox(self.bbox_x, self.bbox_y, self.bbox_w, self.bbox_h),
                position: self
                    .position
                    .as_deref()
                    .map(|p| from_json(p, "position"))
                    .transpose()?,
                attrs: from_json(&self.attrs, "attrs")?,
                kind: TrackKind::parse(&self.kind)?,
                source: self.source,
                confidence: self.confidence,
            },
        })
    }
}

/// A `tracks` row.
#[derive(sqlx::FromRow)]
pub(crate) struct TrackRow {
    track_id: i64,
    kind: String,
    status: String,
    first_seq: i64,
    last_seq: i64,
    length: i64,
}

impl TrackRow {
    /// The track summary.
    pub(crate) fn into_record(self) -> crate::Result<TrackUpsert> {
        Ok(TrackUpsert {
            track_id: to_u64(self.track_id, "track_id")?,
            first_seq: to_u64(self.first_seq, "first_seq")?,
            last_seq: to_u64(self.last_seq, "last_seq")?,
            length: to_u64(self.length, "length")?,
            kind: TrackKind::parse(&self.kind)?,
            status: TrackStatus::parse(&self.status)?,
        })
    }
}

/// A `track_states` row.
#[derive(sqlx::FromRow)]
pub(crate) struct TrackStateRow {
    seq: i64,
    track_id: i64,
    kind: String,
    bbox_x: Option<f64>,
    bbox_y: Option<f64>,
    bbox_w: Option<f64>,
    bbox_h: Option<f64>,
    velocity: String,
    head: Option<String>,
    head_map: Option<String>,
    state: String,
    predicted: bool,
    keypoints: Option<String>,
    posture: Option<String>,
    head_pose: Option<String>,
}

impl TrackStateRow {
    /// The state with its frame.
    pub(crate) fn into_record(self) -> crate::Result<StoredTrackState> {
        let point = |p: Option<String>, what| p.as_deref().map(|p| from_json(p, what)).transpose();
        Ok(StoredTrackState {
            seq: to_u64(self.seq, "seq")?,
            state: TrackStateRecord {
                track_id: to_u64(self.track_id, "track_id")?,
                bbox: bbox(self.bbox_x, self.bbox_y, self.bbox_w, self.bbox_h),
                velocity: from_json(&self.velocity, "velocity")?,
                head: point(self.head, "head")?,
                head_map: point(self.head_map, "head_map")?,
                kind: TrackKind::parse(&self.kind)?,
                state: TrackState::parse(&self.state)?,
                predicted: self.predicted,
                keypoints: self
                    .keypoints
                    .as_deref()
                    .map(|k| from_json(k, "keypoints"))
                    .transpose()?,
                posture: self.posture.as_deref().map(parse_posture).transpose()?,
                head_pose: self
                    .head_pose
                    .as_deref()
                    .map(|h| from_json(h, "head_pose"))
                    .transpose()?,
                backfill_seq: None,
            },
        })
    }
}

/// A `keyframes` row without its blobs.
#[derive(sqlx::FromRow)]
pub(crate) struct KeyframeMetaRow {
    kf_id: i64,
    seq: i64,
    map_version: i64,
    pose: String,
}

impl KeyframeMetaRow {
    /// The keyframe metadata.
    pub(crate) fn into_meta(self) -> crate::Result<KeyframeMeta> {
        Ok(KeyframeMeta {
            kf_id: to_u64(self.kf_id, "kf_id")?,
            seq: to_u64(self.seq, "seq")?,
            map_version: to_u64(self.map_version, "map_version")?,
            pose: from_json(&self.pose, "pose")?,
        })
    }
}

/// A full `keyframes` row.
#[derive(sqlx::FromRow)]
pub(crate) struct KeyframeRow {
    kf_id: i64,
    pose: String,
    color_jpeg: Vec<u8>,
    depth_png: Vec<u8>,
    features: Vec<u8>,
}

impl KeyframeRow {
    /// The keyframe with its images.
    pub(crate) fn into_record(self) -> crate::Result<KeyframeRecord> {
        Ok(KeyframeRecord {
            kf_id: to_u64(self.kf_id, "kf_id")?,
            pose: from_json(&self.pose, "pose")?,
            color_jpeg: self.color_jpeg,
            depth_png: self.depth_png,
            features: self.features,
        })
    }
}

/// A `pose_graph_edges` row.
#[derive(sqlx::FromRow)]
pub(crate) struct EdgeRow {
    from_kf: i64,
    to_kf: i64,
    kind: String,
    relative: String,
    information: String,
}

impl EdgeRow {
    /// The edge.
    pub(crate) fn into_record(self) -> crate::Result<EdgeRecord> {
        Ok(EdgeRecord {
            from_kf: to_u64(self.from_kf, "from_kf")?,
            to_kf: to_u64(self.to_kf, "to_kf")?,
            relative: from_json(&self.relative, "relative")?,
            information: from_json(&self.information, "information")?,
            kind: EdgeKind::parse(&self.kind)?,
        })
    }
}
