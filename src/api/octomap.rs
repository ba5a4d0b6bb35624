//! The SLAM map as an OctoMap occupancy octree (`map.bt`): the 3D map navigation stacks read.
//! The default leaf size is built once per map version with the other map products; another
//! leaf size is built on demand.

use super::slam::{map_product, require_session, OCTREE, OCTREE_MIME};
use super::slam_map::build_octree;
use super::{ApiQuery, ApiState, ErrorBody};
use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use gs_slam::config::OctreeConfig;
use serde::Deserialize;
use utoipa::IntoParams;

/// Which octree to serve.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct OctreeQuery {
    /// Leaf edge in metres (default 0.05); finer than 1 cm would hold more cells than a
    /// keyframe map has points.
    #[param(minimum = 0.01, maximum = 1.0)]
    pub resolution: Option<f64>,
}

/// Leaf sizes served.
const RESOLUTION_RANGE: std::ops::RangeInclusive<f64> = 0.01..=1.0;

/// The map as an OctoMap OcTree in OctoMap's binary format (`.bt`, free / occupied leaves;
/// read by octovis, `octomap::OcTree::readBinary`, ROS octomap_server). Cells along each
/// keyframe's rays are free, their end points occupied (OctoMap's sensor model).
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/map.bt",
    tag = "slam",
    params(("id" = String, Path, description = "Session id"), OctreeQuery),
    responses(
        (status = 200, description = "OctoMap binary octree", body = Vec<u8>, content_type = "application/octet-stream"),
        (status = 400, description = "A resolution out of range", body = ErrorBody),
        (status = 404, description = "Unknown session, or no keyframes yet", body = ErrorBody),
        (status = 409, description = "The map gives no octree (no points)", body = ErrorBody),
    )
)]
pub async fn map_bt(
    State(state): State<ApiState>,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<OctreeQuery>,
) -> crate::Result<Response> {
    let default = OctreeConfig::default().resolution;
    let res = q.resolution.unwrap_or(default);
    if !RESOLUTION_RANGE.contains(&res) {
        return Err(crate::Error::InvalidArgument(format!(
            "resolution: {res} m is outside [{}, {}]",
            RESOLUTION_RANGE.start(),
            RESOLUTION_RANGE.end()
        )));
    }
    if res == default {
        return map_product(&state, &id, OCTREE).await;
    }
    let session = require_session(&state, &id).await?;
    let kfs = state.store.keyframe_images(&id).await?;
    if kfs.is_empty() {
        return Err(crate::Error::NotFound(format!(
            "session {id} has no keyframes (yet)"
        )));
    }
    let (k, scale) = (session.intrinsics.clone(), session.depth_scale);
    let bt = tokio::task::spawn_blocking(move || build_octree(&kfs, &k, scale, res))
        .await
        .map_err(|e| crate::Error::Internal(format!("octree builder: {e}")))??
        .map_err(|e| crate::Error::FailedPrecondition(format!("no octree for this map: {e}")))?;
    Ok(([(header::CONTENT_TYPE, OCTREE_MIME)], bt).into_response())
}
