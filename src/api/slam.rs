//! SLAM endpoints: a session's trajectory (JSON or TUM), keyframes and their images, and the
//! map products (PLY, PCD, occupancy PNG, OctoMap octree) built from the keyframes at their latest poses.

use super::occupancy_frame::GridFrame;
use super::query::{page_of, Paging, MAX_PAGE};
use super::slam_map::{build_products, latest_trajectory, MapProducts};
use super::{ApiQuery, ApiState, ErrorBody};
use crate::store::{Blob, KeyframeMeta, SessionRecord, SessionStatus, SlamRestart};
use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use utoipa::{IntoParams, ToSchema};

/// Nanoseconds per second (TUM timestamps are seconds).
const NS_PER_S: f64 = 1e9;
/// Cached product formats in the maps table.
const PLY: &str = "ply";
const PCD: &str = "pcd";
const OCCUPANCY: &str = "occupancy";
const OCCUPANCY_FRAME: &str = "occupancy_frame";
/// The OctoMap octree at the default leaf size.
pub(super) const OCTREE: &str = "octree";
/// OctoMap's binary files have no registered media type.
pub(super) const OCTREE_MIME: &str = "application/octet-stream";

/// How to serve the trajectory.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryQuery {
    /// "json" (default) or "tum" (text: timestamp tx ty tz qx qy qz qw per tracked frame).
    #[param(inline)]
    pub format: Option<TrajectoryFormat>,
    /// Poses per page (default and maximum 100000: 55 minutes at 30 fps in one page).
    #[param(minimum = 1, maximum = 100000)]
    pub limit: Option<u32>,
    /// Poses to skip.
    #[param(minimum = 0, maximum = 2147483647)]
    pub offset: Option<u32>,
}

/// Paging of the keyframe list.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct KeyframeQuery {
    /// Keyframes per page (default 1000).
    #[param(minimum = 1, maximum = 100000)]
    pub limit: Option<u32>,
    /// Keyframes to skip.
    #[param(minimum = 0, maximum = 2147483647)]
    pub offset: Option<u32>,
}

/// Keyframes per page when `limit` is absent.
pub const DEFAULT_KEYFRAME_LIMIT: u32 = 1000;

/// How a trajectory is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum TrajectoryFormat {
    /// The JSON document.
    Json,
    /// TUM RGB-D text.
    Tum,
}

/// One frame of the trajectory.
#[derive(Debug, Serialize, ToSchema)]
pub struct TrajectoryPoint {
    /// Frame seq.
    pub seq: u64,
    /// Capture time, seconds.
    pub timestamp: f64,
    /// T_world_cam at the latest optimised keyframe poses, TUM order; null when lost.
    pub pose: Option<[f64; 7]>,
    /// SLAM's tracking state of the frame.
    pub tracking_state: crate::store::TrackingState,
}

/// A session's SLAM trajectory.
#[derive(Debug, Serialize, ToSchema)]
pub struct Trajectory {
    /// The session.
    pub session_id: String,
    /// The map version the poses follow (0 before the first optimisation).
    pub map_version: u64,
    /// Frames SLAM ran on, by seq (this page).
    pub poses: Vec<TrajectoryPoint>,
    /// Where this page lies in the whole trajectory.
    pub page: Paging,
    /// Where SLAM began a fresh map (the session resumed after a service restart): poses after
    /// each `after_seq` are in a new world frame, not aligned to those before it.
    pub restarts: Vec<SlamRestart>,
}

/// The occupancy grid of a map version with its place in the world: pixel (col, row) of a
/// world point p is (p·x_axis / cell − origin[0], p·y_axis / cell − origin[1]).
#[derive(Debug, Serialize, ToSchema)]
pub struct OccupancyInfo {
    /// The session.
    pub session_id: String,
    /// The map version the grid was built from.
    pub map_version: u64,
    /// Grid size, cells (= PNG pixels).
    pub width: u32,
    /// Grid size, cells.
    pub height: u32,
    /// Where the grid lies in the world.
    #[serde(flatten)]
    pub frame: GridFrame,
}

/// A session's keyframes.
#[derive(Debug, Serialize, ToSchema)]
pub struct KeyframeList {
    /// The session.
    pub session_id: String,
    /// Keyframes at their latest poses, by id; `map_version` is the version of that pose
    /// (this page).
    pub keyframes: Vec<KeyframeMeta>,
    /// Where this page lies in all keyframes.
    pub page: Paging,
}

pub(super) async fn require_session(state: &ApiState, id: &str) -> crate::Result<SessionRecord> {
    state
        .store
        .get_session(id)
        .await?
        .ok_or_else(|| crate::Error::NotFound(format!("session {id}")))
}

/// The session's camera trajectory at the latest optimised keyframe poses.
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/trajectory",
    tag = "slam",
    params(("id" = String, Path, description = "Session id"), TrajectoryQuery),
    responses(
        (status = 200, description = "Poses by seq (JSON), or TUM text with ?format=tum",
         content((Trajectory = "application/json"), (String = "text/plain"))),
        (status = 400, description = "Unknown format", body = ErrorBody),
        (status = 404, description = "Unknown session", body = ErrorBody),
    )
)]
pub async fn get_trajectory(
    State(state): State<ApiState>,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<TrajectoryQuery>,
) -> crate::Result<Response> {
    let tum = q.format == Some(TrajectoryFormat::Tum);
    require_session(&state, &id).await?;
    let map_version = state.store.latest_map_version(&id).await?;
    let rows = state.store.trajectory(&id).await?;
    let kfs = state.store.latest_keyframes(&id).await?;
    let poses = latest_trajectory(&rows, &kfs)?;
    let points: Vec<TrajectoryPoint> = rows
        .into_iter()
        .zip(poses)
        .map(|(r, pose)| TrajectoryPoint {
            seq: r.seq,
            timestamp: r.timestamp_ns as f64 / NS_PER_S,
            pose,
            tracking_state: r.tracking_state,
        })
        .collect();
    let (points, page) = page_of(points, q.limit, q.offset, MAX_PAGE)?;
    if !tum {
        let restarts = state.store.slam_restarts(&id).await?;
        return Ok(Json(Trajectory {
            session_id: id,
            map_version,
            poses: points,
            page,
            restarts,
        })
        .into_response());
    }
    let mut text = String::from("# timestamp tx ty tz qx qy qz qw\n");
    for p in &points {
        let Some(v) = p.pose else { continue };
        // Writing to a String cannot fail.
        let _ = writeln!(
            text,
            "{:.6} {:.7} {:.7} {:.7} {:.7} {:.7} {:.7} {:.7}",
            p.timestamp, v[0], v[1], v[2], v[3], v[4], v[5], v[6]
        );
    }
    Ok(([(header::CONTENT_TYPE, "text/plain; charset=utf-8")], text).into_response())
}

/// The session's keyframes at their latest poses.
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/keyframes",
    tag = "slam",
    params(("id" = String, Path, description = "Session id"), KeyframeQuery),
    responses(
        (status = 200, description = "Keyframes by id", body = KeyframeList),
        (status = 400, description = "Malformed paging", body = ErrorBody),
        (status = 404, description = "Unknown session", body = ErrorBody),
    )
)]
pub async fn list_keyframes(
    State(state): State<ApiState>,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<KeyframeQuery>,
) -> crate::Result<Json<KeyframeList>> {
    require_session(&state, &id).await?;
    let keyframes = state.store.latest_keyframes(&id).await?;
    let (keyframes, page) = page_of(keyframes, q.limit, q.offset, DEFAULT_KEYFRAME_LIMIT)?;
    Ok(Json(KeyframeList {
        session_id: id,
        keyframes,
        page,
    }))
}

fn parse_kf(kf: &str) -> crate::Result<u64> {
    kf.parse()
        .map_err(|e| crate::Error::InvalidArgument(format!("kf: {kf:?} is not a keyframe id: {e}")))
}

async fn keyframe_image(
    state: &ApiState,
    id: &str,
    kf: &str,
    depth: bool,
) -> crate::Result<Response> {
    let kf_id = parse_kf(kf)?;
    require_session(state, id).await?;
    let k = state
        .store
        .get_keyframe(id, kf_id)
        .await?
        .ok_or_else(|| crate::Error::NotFound(format!("keyframe {kf_id} of session {id}")))?;
    Ok(if depth {
        ([(header::CONTENT_TYPE, "image/png")], k.depth_png).into_response()
    } else {
        ([(header::CONTENT_TYPE, "image/jpeg")], k.color_jpeg).into_response()
    })
}

/// A keyframe's colour image.
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/keyframes/{kf}/color.jpg",
    tag = "slam",
    params(
        ("id" = String, Path, description = "Session id"),
        ("kf" = u64, Path, minimum = 0, description = "Keyframe id")
    ),
    responses(
        (status = 200, description = "JPEG", body = Vec<u8>, content_type = "image/jpeg"),
        (status = 400, description = "Malformed keyframe id", body = ErrorBody),
        (status = 404, description = "Unknown session or keyframe", body = ErrorBody),
    )
)]
pub async fn keyframe_color(
    State(state): State<ApiState>,
    Path((id, kf)): Path<(String, String)>,
) -> crate::Result<Response> {
    keyframe_image(&state, &id, &kf, false).await
}

/// A keyframe's depth image (16-bit grey PNG in the session's depth units).
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/keyframes/{kf}/depth.png",
    tag = "slam",
    params(
        ("id" = String, Path, description = "Session id"),
        ("kf" = u64, Path, minimum = 0, description = "Keyframe id")
    ),
    responses(
        (status = 200, description = "16-bit PNG", body = Vec<u8>, content_type = "image/png"),
        (status = 400, description = "Malformed keyframe id", body = ErrorBody),
        (status = 404, description = "Unknown session or keyframe", body = ErrorBody),
    )
)]
pub async fn keyframe_depth(
    State(state): State<ApiState>,
    Path((id, kf)): Path<(String, String)>,
) -> crate::Result<Response> {
    keyframe_image(&state, &id, &kf, true).await
}

/// Builds the products of the session's latest map (on a blocking thread) and returns them
/// with the map version.
pub(super) async fn make_products(
    state: &ApiState,
    session: &SessionRecord,
) -> crate::Result<(u64, MapProducts)> {
    let version = state.store.latest_map_version(&session.id).await?;
    let kfs = state.store.keyframe_images(&session.id).await?;
    if kfs.is_empty() {
        return Err(crate::Error::NotFound(format!(
            "session {} has no keyframes (yet)",
            session.id
        )));
    }
    let (k, scale) = (session.intrinsics.clone(), session.depth_scale);
    let products = tokio::task::spawn_blocking(move || build_products(&kfs, &k, scale))
        .await
        .map_err(|e| crate::Error::Internal(format!("map builder: {e}")))??;
    Ok((version, products))
}

/// Stores the products of `version` in the maps table.
pub(super) async fn cache_products(
    state: &ApiState,
    session_id: &str,
    version: u64,
    p: &MapProducts,
) -> crate::Result<()> {
    let now = chrono::Utc::now();
    let mut items = vec![
        (PLY, "application/x-ply", p.ply.clone()),
        (PCD, "application/x-pcd", p.pcd.clone()),
    ];
    if let Ok(png) = &p.occupancy {
        items.push((OCCUPANCY, "image/png", png.clone()));
    }
    if let Ok(bt) = &p.octree {
        items.push((OCTREE, OCTREE_MIME, bt.clone()));
    }
    if let Some(info) = occupancy_info(session_id, version, p)? {
        items.push((OCCUPANCY_FRAME, "application/json", info));
    }
    for (format, mime, data) in items {
        let blob = Blob {
            mime: mime.into(),
            data,
        };
        state
            .store
            .put_map_product(session_id, version, format, &blob, now)
            .await?;
    }
    Ok(())
}

/// The JSON body of `occupancy.json` for these products (None without a grid frame).
fn occupancy_info(
    session_id: &str,
    version: u64,
    p: &MapProducts,
) -> crate::Result<Option<Vec<u8>>> {
    let Some(frame) = p.frame.clone() else {
        return Ok(None);
    };
    let info = OccupancyInfo {
        session_id: session_id.into(),
        map_version: version,
        width: p.grid.0,
        height: p.grid.1,
        frame,
    };
    serde_json::to_vec(&info)
        .map(Some)
        .map_err(|e| crate::Error::Internal(format!("encoding the occupancy frame: {e}")))
}

/// One map product: from the store's cache when the session is no longer recording (its map
/// changes only through jobs, which make new versions); for an open session from the memory
/// cache, built at most once per map state (version, keyframes), concurrent GETs sharing it.
pub(super) async fn map_product(
    state: &ApiState,
    id: &str,
    format: &'static str,
) -> crate::Result<Response> {
    let session = require_session(state, id).await?;
    let settled = session.status != SessionStatus::Open;
    if settled {
        let version = state.store.latest_map_version(id).await?;
        if let Some(b) = state.store.get_map_product(id, version, format).await? {
            return Ok(([(header::CONTENT_TYPE, b.mime)], b.data).into_response());
        }
    }
    let m = state.store.map_summary(id).await?;
    let built = state
        .products
        .get_or_build(id, (m.version, m.keyframes), || async {
            let (version, p) = make_products(state, &session).await?;
            if settled {
                cache_products(state, id, version, &p).await?;
            }
            Ok((version, p))
        })
        .await?;
    let (version, p) = (built.0, &built.1);
    let (mime, data) = match format {
        PLY => ("application/x-ply", p.ply.clone()),
        PCD => ("application/x-pcd", p.pcd.clone()),
        OCTREE => (
            OCTREE_MIME,
            p.octree.clone().map_err(|e| {
                crate::Error::FailedPrecondition(format!("no octree for this map: {e}"))
            })?,
        ),
        OCCUPANCY_FRAME => (
            "application/json",
            occupancy_info(id, version, p)?.ok_or_else(|| {
                crate::Error::FailedPrecondition(format!(
                    "no occupancy grid frame for this map: {}",
                    p.occupancy
                        .as_ref()
                        .err()
                        .map_or("it could not be placed", |e| e)
                ))
            })?,
        ),
        _ => (
            "image/png",
            p.occupancy.clone().map_err(|e| {
                crate::Error::FailedPrecondition(format!("no occupancy grid for this map: {e}"))
            })?,
        ),
    };
    Ok(([(header::CONTENT_TYPE, mime)], data).into_response())
}

/// The map as a coloured point cloud, ASCII PLY.
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/map.ply",
    tag = "slam",
    params(("id" = String, Path, description = "Session id")),
    responses(
        (status = 200, description = "PLY", body = String, content_type = "application/x-ply"),
        (status = 404, description = "Unknown session, or no keyframes yet", body = ErrorBody),
    )
)]
pub async fn map_ply(
    State(state): State<ApiState>,
    Path(id): Path<String>,
) -> crate::Result<Response> {
    map_product(&state, &id, PLY).await
}

/// The map as a coloured point cloud, ASCII PCD v0.7.
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/map.pcd",
    tag = "slam",
    params(("id" = String, Path, description = "Session id")),
    responses(
        (status = 200, description = "PCD", body = String, content_type = "application/x-pcd"),
        (status = 404, description = "Unknown session, or no keyframes yet", body = ErrorBody),
    )
)]
pub async fn map_pcd(
    State(state): State<ApiState>,
    Path(id): Path<String>,
) -> crate::Result<Response> {
    map_product(&state, &id, PCD).await
}

/// The top-down occupancy grid of obstacles in the drone's height band (0 occupied, 255
/// free, 128 unknown).
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/map/occupancy.png",
    tag = "slam",
    params(("id" = String, Path, description = "Session id")),
    responses(
        (status = 200, description = "8-bit grey PNG", body = Vec<u8>, content_type = "image/png"),
        (status = 404, description = "Unknown session, or no keyframes yet", body = ErrorBody),
        (status = 409, description = "The map gives no grid (e.g. far too large)", body = ErrorBody),
    )
)]
pub async fn map_occupancy(
    State(state): State<ApiState>,
    Path(id): Path<String>,
) -> crate::Result<Response> {
    map_product(&state, &id, OCCUPANCY).await
}

/// Where the occupancy grid lies in the world (to draw the trajectory or people on its PNG);
/// the same map version as `occupancy.png` at the same moment.
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/map/occupancy.json",
    tag = "slam",
    params(("id" = String, Path, description = "Session id")),
    responses(
        (status = 200, description = "The grid's size and world frame", body = OccupancyInfo),
        (status = 404, description = "Unknown session, or no keyframes yet", body = ErrorBody),
        (status = 409, description = "The map gives no grid", body = ErrorBody),
    )
)]
pub async fn map_occupancy_frame(
    State(state): State<ApiState>,
    Path(id): Path<String>,
) -> crate::Result<Response> {
    map_product(&state, &id, OCCUPANCY_FRAME).await
}
