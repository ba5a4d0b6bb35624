//! The Server-Sent Events endpoint of the live event bus (the bus itself lives in
//! `pipeline::events`, where the session writers publish on it after each commit).

pub use crate::pipeline::events::{
    Event, EventBody, EventBus, FindChangeKind, FindEvent, FrameEvent, MapEvent, MapSource,
    SessionEvent, SightingEvent, StageFailedEvent, EVENT_BUFFER,
};
pub use crate::pipeline::track_events::{TrackChange, TrackEvent};

use super::ApiState;
use axum::extract::{Path, State};
use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
use futures::{Stream, StreamExt};
use std::convert::Infallible;
use tokio_stream::wrappers::errors::BroadcastStreamRecvError;
use tokio_stream::wrappers::BroadcastStream;

/// The SSE stream of one session: each event's `event:` is its kind, `data:` its JSON; a
/// subscriber that fell behind gets a "lagged" event with how many it missed.
pub fn session_stream(
    bus: &EventBus,
    session_id: String,
) -> impl Stream<Item = Result<SseEvent, Infallible>> {
    filtered_stream(bus, move |e| e.session_id == session_id)
}

/// The SSE stream of the events `keep` selects.
fn filtered_stream(
    bus: &EventBus,
    keep: impl Fn(&Event) -> bool + Send + 'static,
) -> impl Stream<Item = Result<SseEvent, Infallible>> {
    BroadcastStream::new(bus.subscribe()).filter_map(move |item| {
        let out = match item {
            Ok(e) if keep(&e) => Some(
                SseEvent::default()
                    .event(e.body.kind())
                    .json_data(&e)
                    .unwrap_or_else(|_| SseEvent::default().event("error")),
            ),
            Ok(_) => None,
            Err(BroadcastStreamRecvError::Lagged(n)) => Some(
                SseEvent::default()
                    .event("lagged")
                    .data(format!("{{\"missed\":{n}}}")),
            ),
        };
        std::future::ready(out.map(Ok))
    })
}

/// Live events of a session as Server-Sent Events.
///
/// Each SSE message has `event:` = the Event's `kind` and `data:` = the Event as JSON
/// (`session_id`, `kind`, `payload`). Events are published only after the frame they describe
/// is committed to the store. Kinds and payloads:
///
/// - `track` (payload TrackEvent): `change` is `created` (a track is confirmed: seen in more
///   than 8 frames), `updated` (a confirmed track matched a detection again), `lost` (its
///   first frame without a detection; the box is now predicted) or `deleted` (it ended);
///   with `kind` ("2d" or "3d"), `track_id`, `seq`, `bbox` {x, y, w, h} (left, top, width,
///   height in pixels, the one box shape of every response; null when deleted), `velocity`,
///   `head` (3D, metres) and `state`.
/// - `frame` (payload FrameEvent): a frame was stored; `seq`, and the newest live results
///   when it was: `tracks`, `people`, `keyframe` with the frames they belong to
///   (`tracks_seq`, `people_seq`, `pose_seq`; perception runs after storage).
/// - `stage_failed` (payload StageFailedEvent): a stage failed and was turned off for the
///   session; `stage`, `reason`. The session, its other stages and storage go on.
/// - `session` (payload SessionEvent): the session was closed; `status`, `frames_stored`.
/// - `map` (payload MapEvent): a new map version (optimised keyframe poses) was stored, by the
///   SLAM backend's live optimisation (e.g. after a loop closed, or its last keyframes at
///   close) or by a job; `session_id`, `map_version`, `keyframes`, `loops` (loop-closure
///   edges), `source` ("backend" or "job"). Refetch the trajectory and map products then.
/// - `sighting` (payload SightingEvent): a confirmed 3D person of a frame placed on Earth
///   (sessions whose frames carry `gps`); `lat`, `lon`, `alt`, `sigma_m`, `track_id`, `seq`,
///   `bbox`.
/// - `find` (payload FindEvent): the search map changed because of this session's sighting;
///   `change` is `new`, `updated` or `merged` (with `merged_from`), `find` the find now.
/// - `lagged` (data `{"missed": N}`): this subscriber fell behind and lost N events.
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/events",
    tag = "sessions",
    params(("id" = String, Path, description = "Session id")),
    responses(
        (status = 200, description = "text/event-stream of Event objects (event: kind, data: Event JSON)", content_type = "text/event-stream", body = Event),
        (status = 404, description = "Unknown session", body = super::ErrorBody),
    )
)]
pub async fn session_events(
    State(state): State<ApiState>,
    Path(id): Path<String>,
) -> crate::Result<Sse<impl Stream<Item = Result<SseEvent, Infallible>>>> {
    if state.store.get_session(&id).await?.is_none() {
        return Err(crate::Error::NotFound(format!("session {id}")));
    }
    Ok(Sse::new(session_stream(&state.events, id)).keep_alive(KeepAlive::default()))
}

/// Live events of every session as Server-Sent Events: the same kinds and payloads as a
/// session's stream (each Event names its `session_id`), for the whole search. `find` events
/// (payload FindEvent: `change` new / updated / merged, `find`, `merged_from`) follow each
/// change of the search map within a second of the frame that caused it.
#[utoipa::path(
    get,
    path = "/api/v1/events",
    tag = "finds",
    responses(
        (status = 200, description = "text/event-stream of Event objects (event: kind, data: Event JSON)", content_type = "text/event-stream", body = Event),
    )
)]
pub async fn all_events(
    State(state): State<ApiState>,
) -> Sse<impl Stream<Item = Result<SseEvent, Infallible>>> {
    Sse::new(filtered_stream(&state.events, |_| true)).keep_alive(KeepAlive::default())
}
