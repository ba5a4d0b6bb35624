//! Track endpoints: a session's confirmed tracks, one track with its states, each person's
//! latest skeleton and posture, and the 2D tracks as a MOTChallenge CSV.

use super::query::{page_of, Paging};
use super::{ApiQuery, ApiState, ErrorBody};
use crate::store::{StoredTrackState, TrackKind, TrackUpsert};
use axum::extract::{Path, State};
use axum::http::header;
use axum::response::IntoResponse;
use axum::Json;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fmt::Write as _;
use utoipa::{IntoParams, ToSchema};

/// The kind served as tracks.csv.
const CSV_KIND: TrackKind = TrackKind::TwoD;
/// MOTChallenge's confidence of a reported state (the tracker reports, it does not score).
const CSV_CONFIDENCE: f64 = 1.0;

/// Which tracks to list.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct TrackKindQuery {
    /// "2d" or "3d"; both when absent (for one track: the first kind that has the id).
    #[param(inline)]
    pub kind: Option<TrackKind>,
    /// Page size: tracks of the list, or states of one track (default 1000 tracks, 10000 states).
    #[param(minimum = 1, maximum = 100000)]
    pub limit: Option<u32>,
    /// Tracks (or states) to skip.
    #[param(minimum = 0, maximum = 2147483647)]
    pub offset: Option<u32>,
}

/// Tracks per page when `limit` is absent.
pub const DEFAULT_TRACK_LIMIT: u32 = 1000;
/// States per page of one track when `limit` is absent (over 5 minutes at 30 fps).
pub const DEFAULT_STATE_LIMIT: u32 = 10_000;

/// A session's confirmed tracks.
#[derive(Debug, Serialize, ToSchema)]
pub struct TrackList {
    /// The session.
    pub session_id: String,
    /// Track summaries, by kind then id (this page).
    pub tracks: Vec<TrackUpsert>,
    /// Where this page lies in the whole list.
    pub page: Paging,
}

/// One track with its per-frame states.
#[derive(Debug, Serialize, ToSchema)]
pub struct TrackDetail {
    /// The session.
    pub session_id: String,
    /// The track's summary.
    pub track: TrackUpsert,
    /// Its states by seq (2D: bbox; 3D: head, head_map), predicted ones flagged (this page).
    pub states: Vec<StoredTrackState>,
    /// Where this page of states lies in all of them.
    pub page: Paging,
}

async fn require_session(state: &ApiState, id: &str) -> crate::Result<()> {
    match state.store.get_session(id).await? {
        Some(_) => Ok(()),
        None => Err(crate::Error::NotFound(format!("session {id}"))),
    }
}

/// The session's confirmed tracks with first/last seq, status and length.
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/tracks",
    tag = "tracks",
    params(("id" = String, Path, description = "Session id"), TrackKindQuery),
    responses(
        (status = 200, description = "Track summaries", body = TrackList),
        (status = 400, description = "Unknown kind", body = ErrorBody),
        (status = 404, description = "Unknown session", body = ErrorBody),
    )
)]
pub async fn list_tracks(
    State(state): State<ApiState>,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<TrackKindQuery>,
) -> crate::Result<Json<TrackList>> {
    require_session(&state, &id).await?;
    let mut tracks = state.store.list_tracks(&id).await?;
    if let Some(k) = q.kind {
        tracks.retain(|t| t.kind == k);
    }
    let (tracks, page) = page_of(tracks, q.limit, q.offset, DEFAULT_TRACK_LIMIT)?;
    Ok(Json(TrackList {
        session_id: id,
        tracks,
        page,
    }))
}

/// One track with its states.
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/tracks/{track_id}",
    tag = "tracks",
    params(
        ("id" = String, Path, description = "Session id"),
        ("track_id" = u64, Path, minimum = 0, description = "Track id"),
        TrackKindQuery
    ),
    responses(
        (status = 200, description = "The track and its states by seq", body = TrackDetail),
        (status = 400, description = "Malformed track id or kind", body = ErrorBody),
        (status = 404, description = "Unknown session or track", body = ErrorBody),
    )
)]
pub async fn get_track(
    State(state): State<ApiState>,
    Path((id, track_id)): Path<(String, String)>,
    ApiQuery(q): ApiQuery<TrackKindQuery>,
) -> crate::Result<Json<TrackDetail>> {
    let tid: u64 = track_id.parse().map_err(|e| {
        crate::Error::InvalidArgument(format!("track_id: {track_id:?} is not a track id: {e}"))
    })?;
    require_session(&state, &id).await?;
    let tracks = state.store.list_tracks(&id).await?;
    let found = TrackKind::ALL
        .iter()
        .filter(|k| q.kind.is_none_or(|want| want == **k))
        .find_map(|k| tracks.iter().find(|t| t.track_id == tid && t.kind == *k));
    let Some(track) = found.cloned() else {
        return Err(crate::Error::NotFound(format!(
            "track {tid} of session {id}"
        )));
    };
    let states = state
        .store
        .list_track_states(&id, track.kind, track.track_id)
        .await?;
    let (states, page) = page_of(states, q.limit, q.offset, DEFAULT_STATE_LIMIT)?;
    Ok(Json(TrackDetail {
        session_id: id,
        track,
        states,
        page,
    }))
}

/// Each person's latest skeleton.
#[derive(Debug, Serialize, ToSchema)]
pub struct SkeletonList {
    /// The session.
    pub session_id: String,
    /// Per track, its latest state with keypoints (and the posture they show), by kind then
    /// track id; people never estimated (too small, no pose model) are absent.
    pub skeletons: Vec<StoredTrackState>,
}

/// Each person's latest skeleton and posture.
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/skeletons",
    tag = "tracks",
    params(("id" = String, Path, description = "Session id")),
    responses(
        (status = 200, description = "Latest skeleton per track", body = SkeletonList),
        (status = 404, description = "Unknown session", body = ErrorBody),
    )
)]
pub async fn list_skeletons(
    State(state): State<ApiState>,
    Path(id): Path<String>,
) -> crate::Result<Json<SkeletonList>> {
    require_session(&state, &id).await?;
    let skeletons = state.store.latest_skeletons(&id).await?;
    Ok(Json(SkeletonList {
        session_id: id,
        skeletons,
    }))
}

/// MOTChallenge rows of the 2D states: predicted states after a track's last detection are
/// left out (only gaps that a re-detection closed count as the person's position).
pub fn mot_csv(states: &[StoredTrackState]) -> String {
    let mut last_seen: HashMap<u64, u64> = HashMap::new();
    for s in states.iter().filter(|s| !s.state.predicted) {
        let e = last_seen.entry(s.state.track_id).or_insert(s.seq);
        *e = (*e).max(s.seq);
    }
    let mut out = String::new();
    for s in states {
        let (Some(b), Some(&last)) = (s.state.bbox, last_seen.get(&s.state.track_id)) else {
            continue;
        };
        if s.seq > last {
            continue;
        }
        // Writing to a String cannot fail.
        let _ = writeln!(
            out,
            "{},{},{:.2},{:.2},{:.2},{:.2},{},-1,-1,-1",
            s.seq, s.state.track_id, b.x, b.y, b.w, b.h, CSV_CONFIDENCE
        );
    }
    out
}

/// The session's 2D tracks in MOTChallenge format (frame = seq): left, top, width, height are
/// the JSON box's `x`, `y`, `w`, `h`.
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/tracks.csv",
    tag = "tracks",
    params(("id" = String, Path, description = "Session id")),
    responses(
        (status = 200, description = "frame,id,left,top,width,height,conf,-1,-1,-1 rows (left, top, width, height = the JSON box's x, y, w, h)",
         body = String, content_type = "text/csv"),
        (status = 404, description = "Unknown session", body = ErrorBody),
    )
)]
pub async fn tracks_csv(
    State(state): State<ApiState>,
    Path(id): Path<String>,
) -> crate::Result<impl IntoResponse> {
    require_session(&state, &id).await?;
    let states = state.store.list_session_track_states(&id, CSV_KIND).await?;
    Ok((
        [(header::CONTENT_TYPE, "text/csv; charset=utf-8")],
        mot_csv(&states),
    ))
}
