//! The live event bus (frames, tracks, poses) and its Server-Sent Events endpoint.

use super::ApiState;
use axum::extract::{Path, State};
use axum::response::sse::{Event as SseEvent, KeepAlive, Sse};
use futures::{Stream, StreamExt};
use serde::Serialize;
use std::convert::Infallible;
use tokio::sync::broadcast;
use tokio_stream::wrappers::errors::BroadcastStreamRecvError;
use tokio_stream::wrappers::BroadcastStream;

/// Events buffered per subscriber before a slow one starts missing events.
pub const EVENT_BUFFER: usize = 1024;

/// One live event of a session.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Event {
    /// The session it belongs to.
    pub session_id: String,
    /// What happened: "frame", "track", "pose", "session", ...
    pub kind: String,
    /// The event's data.
    #[schema(value_type = Object)]
    pub payload: serde_json::Value,
}

/// A broadcast bus of live events; publishers never block, slow subscribers lose old events.
#[derive(Debug, Clone)]
pub struct EventBus {
    tx: broadcast::Sender<Event>,
}

impl Default for EventBus {
    fn default() -> Self {
        Self::new(EVENT_BUFFER)
    }
}

impl EventBus {
    /// A bus keeping `capacity` events per subscriber.
    pub fn new(capacity: usize) -> Self {
        let (tx, _) = broadcast::channel(capacity.max(1));
        Self { tx }
    }

    /// Publishes an event to every subscriber (none listening is fine).
    pub fn publish(&self, event: Event) {
        // An error only means nobody is subscribed right now.
        let _ = self.tx.send(event);
    }

    /// Publishes `kind` with `payload` for `session_id`.
    pub fn emit(&self, session_id: &str, kind: &str, payload: serde_json::Value) {
        self.publish(Event {
            session_id: session_id.to_owned(),
            kind: kind.to_owned(),
            payload,
        });
    }

    /// A new subscription to every event from now on.
    pub fn subscribe(&self) -> broadcast::Receiver<Event> {
        self.tx.subscribe()
    }

    /// How many subscribers listen now.
    pub fn subscribers(&self) -> usize {
        self.tx.receiver_count()
    }
}

/// The SSE stream of one session: each event's `event:` is its kind, `data:` its JSON; a
/// subscriber that fell behind gets a "lagged" event with how many it missed.
pub fn session_stream(
    bus: &EventBus,
    session_id: String,
) -> impl Stream<Item = Result<SseEvent, Infallible>> {
    BroadcastStream::new(bus.subscribe()).filter_map(move |item| {
        let out = match item {
            Ok(e) if e.session_id == session_id => Some(
                SseEvent::default()
                    .event(e.kind.clone())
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
