//! Session endpoints: list, one session, its frames.

use super::{ApiQuery, ApiState, ErrorBody};
use crate::store::{FrameMeta, FrameQuery, SessionRecord};
use axum::extract::{Path, State};
use axum::Json;
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};

/// Sessions per page when `limit` is absent.
pub const DEFAULT_SESSION_LIMIT: u32 = 50;
/// Most sessions one page may ask for.
pub const MAX_SESSION_LIMIT: u32 = 500;
/// Frames per page when `limit` is absent.
pub const DEFAULT_FRAME_LIMIT: u32 = 100;
/// Largest `offset` of the session list (the spec's int32 range).
pub const MAX_OFFSET: u32 = i32::MAX as u32;
/// Most frames one page may ask for.
pub const MAX_FRAME_LIMIT: u32 = 10_000;

/// Paging of the session list.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct SessionListQuery {
    /// Sessions per page (1..=500, default 50).
    #[param(minimum = 1, maximum = 500)]
    pub limit: Option<u32>,
    /// Sessions to skip (default 0).
    #[param(minimum = 0, maximum = 2147483647)]
    pub offset: Option<u32>,
}

/// One page of sessions, newest first.
#[derive(Debug, Serialize, ToSchema)]
pub struct SessionPage {
    /// The sessions of this page.
    pub sessions: Vec<SessionRecord>,
    /// Sessions in total.
    pub total: u64,
    /// The page size used.
    pub limit: u32,
    /// The offset used.
    pub offset: u32,
}

/// A frame range of a session.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct FrameListQuery {
    /// Lowest seq, inclusive.
    pub from_seq: Option<u64>,
    /// Highest seq, inclusive.
    pub to_seq: Option<u64>,
    /// Frames per page (1..=10000, default 100).
    #[param(minimum = 1, maximum = 10000)]
    pub limit: Option<u32>,
}

/// Frames of a session in seq order.
#[derive(Debug, Serialize, ToSchema)]
pub struct FramePage {
    /// The session.
    pub session_id: String,
    /// The frames, by seq.
    pub frames: Vec<FrameMeta>,
    /// The page size used.
    pub limit: u32,
    /// The seq to pass as `from_seq` for the next page; null when this page was the last.
    pub next_from_seq: Option<u64>,
}

/// Checks a page size against its bounds.
fn limit(value: Option<u32>, default: u32, max: u32) -> crate::Result<u32> {
    match value.unwrap_or(default) {
        0 => Err(crate::Error::InvalidArgument(
            "limit: must be at least 1".into(),
        )),
        n if n > max => Err(crate::Error::InvalidArgument(format!(
            "limit: {n} is over the maximum {max}"
        ))),
        n => Ok(n),
    }
}

/// Sessions, newest first, paginated.
#[utoipa::path(
    get,
    path = "/api/v1/sessions",
    tag = "sessions",
    params(SessionListQuery),
    responses(
        (status = 200, description = "A page of sessions, newest first", body = SessionPage),
        (status = 400, description = "Malformed or out-of-range query", body = ErrorBody),
    )
)]
pub async fn list_sessions(
    State(state): State<ApiState>,
    ApiQuery(q): ApiQuery<SessionListQuery>,
) -> crate::Result<Json<SessionPage>> {
    let limit = limit(q.limit, DEFAULT_SESSION_LIMIT, MAX_SESSION_LIMIT)?;
    let offset = q.offset.unwrap_or(0);
    if offset > MAX_OFFSET {
        return Err(crate::Error::InvalidArgument(format!(
            "offset: {offset} is over the maximum {MAX_OFFSET}"
        )));
    }
    let sessions = state.store.list_sessions(limit, offset).await?;
    let total = state.store.count_sessions().await?;
    Ok(Json(SessionPage {
        sessions,
        total,
        limit,
        offset,
    }))
}

/// One session with its counters.
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}",
    tag = "sessions",
    params(("id" = String, Path, description = "Session id")),
    responses(
        (status = 200, description = "The session", body = SessionRecord),
        (status = 404, description = "Unknown session", body = ErrorBody),
    )
)]
pub async fn get_session(
    State(state): State<ApiState>,
    Path(id): Path<String>,
) -> crate::Result<Json<SessionRecord>> {
    state
        .store
        .get_session(&id)
        .await?
        .map(Json)
        .ok_or_else(|| crate::Error::NotFound(format!("session {id}")))
}

/// A session's frames in an inclusive seq range, in seq order.
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/frames",
    tag = "sessions",
    params(("id" = String, Path, description = "Session id"), FrameListQuery),
    responses(
        (status = 200, description = "Frame metadata by seq", body = FramePage),
        (status = 400, description = "Malformed or out-of-range query", body = ErrorBody),
        (status = 404, description = "Unknown session", body = ErrorBody),
    )
)]
pub async fn list_frames(
    State(state): State<ApiState>,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<FrameListQuery>,
) -> crate::Result<Json<FramePage>> {
    let limit = limit(q.limit, DEFAULT_FRAME_LIMIT, MAX_FRAME_LIMIT)?;
    if state.store.get_session(&id).await?.is_none() {
        return Err(crate::Error::NotFound(format!("session {id}")));
    }
    // from_seq after to_seq is an empty range, answered as one (the spec cannot forbid it).
    if let (Some(from), Some(to)) = (q.from_seq, q.to_seq) {
        if from > to {
            return Ok(Json(FramePage {
                session_id: id,
                frames: Vec::new(),
                limit,
                next_from_seq: None,
            }));
        }
    }
    let query = FrameQuery {
        from_seq: q.from_seq,
        to_seq: q.to_seq,
        limit,
    };
    let frames = state.store.list_frames(&id, &query).await?;
    let full_page = frames.len() == limit as usize;
    let next_from_seq = match frames.last() {
        Some(last) if full_page && q.to_seq.is_none_or(|to| last.seq < to) => {
            last.seq.checked_add(1)
        }
        _ => None,
    };
    Ok(Json(FramePage {
        session_id: id,
        frames,
        limit,
        next_from_seq,
    }))
}
