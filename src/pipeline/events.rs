//! The live event bus of the service (frames, tracks, sessions) and the events stages emit.
//!
//! Stages push [`StageEvent`]s into their frame's context; the session's store writer
//! publishes them on the [`EventBus`] only after the frame's transaction committed, so an
//! operator never sees an event for something that is not stored.

use serde::Serialize;
use tokio::sync::broadcast;

/// Events buffered per subscriber before a slow one starts missing events (two colour-only
/// drones at 30 fps with eight people each publish ~500 sightings a second, and the search map
/// stores its finds between batches).
pub const EVENT_BUFFER: usize = 8192;
/// One live event of a session: `session_id` beside the tagged body (`kind` names the
/// payload's type, `payload` its data), as SSE and the dashboard receive it.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Event {
    /// The session it belongs to.
    pub session_id: String,
    /// What happened.
    #[serde(flatten)]
    pub body: EventBody,
}

/// What happened, by kind: serialised as `{"kind": "track", "payload": {...}}`.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
#[serde(tag = "kind", content = "payload", rename_all = "snake_case")]
pub enum EventBody {
    /// A track changed (created, updated, lost, deleted).
    Track(crate::pipeline::track_events::TrackEvent),
    /// A frame was stored.
    Frame(FrameEvent),
    /// A session's status changed.
    Session(SessionEvent),
    /// A new map version was stored.
    Map(MapEvent),
    /// A stage was turned off for the session after it failed.
    StageFailed(StageFailedEvent),
    /// A confirmed person of a frame placed on Earth (the search map merges these).
    Sighting(SightingEvent),
    /// The search map changed (a find new, updated or merged).
    Find(FindEvent),
}

impl EventBody {
    /// The kind's name (SSE's `event:` field).
    pub fn kind(&self) -> &'static str {
        match self {
            EventBody::Track(_) => "track",
            EventBody::Frame(_) => "frame",
            EventBody::Session(_) => "session",
            EventBody::Map(_) => "map",
            EventBody::StageFailed(_) => "stage_failed",
            EventBody::Sighting(_) => "sighting",
            EventBody::Find(_) => "find",
        }
    }
}

/// An event a stage emits for its frame (the session id is added when it is published).
pub type StageEvent = EventBody;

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

    /// Publishes `body` for `session_id`.
    pub fn emit(&self, session_id: &str, body: EventBody) {
        self.publish(Event {
            session_id: session_id.to_owned(),
            body,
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

/// Payload of a "frame" event: a frame was stored (and acked). Perception runs after storage,
/// so the counts are those of the newest results of each stage, of the frames named by the
/// `*_seq` fields (0: none yet); a stage's own results come as "track" and "map" events.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct FrameEvent {
    /// The stored frame's sequence number.
    pub seq: u64,
    /// Confirmed 2D tracks live in frame `tracks_seq`.
    pub tracks: usize,
    /// 3D people live in frame `people_seq`.
    pub people: usize,
    /// Frame `pose_seq` became a SLAM keyframe.
    pub keyframe: bool,
    /// The frame the 2D tracks belong to.
    pub tracks_seq: u64,
    /// The frame the 3D people belong to.
    pub people_seq: u64,
    /// The frame the SLAM pose belongs to.
    pub pose_seq: u64,
}

/// Payload of a "stage_failed" event: a stage of the session failed and was turned off; the
/// session and its other stages go on, and frames are still stored.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct StageFailedEvent {
    /// The stage: "mtdt2d", "mtdt3d" or "slam".
    pub stage: String,
    /// Why.
    pub reason: String,
}

/// Payload of a "session" event.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct SessionEvent {
    /// The new status.
    pub status: crate::store::SessionStatus,
    /// Frames stored in the session so far.
    pub frames_stored: u64,
}

/// Payload of a "map" event: a new map version (optimised keyframe poses) was stored.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct MapEvent {
    /// The session whose map it is.
    pub session_id: String,
    /// The new map version (what `GET .../trajectory` reports as `map_version`).
    pub map_version: u64,
    /// Keyframes in the session's map.
    pub keyframes: u64,
    /// Loop-closure edges in the session's pose graph.
    pub loops: u64,
    /// Who made it: the live backend (e.g. after a loop closed) or a job.
    pub source: MapSource,
}

/// Who made a map version.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum MapSource {
    /// The live SLAM backend's optimisation.
    Backend,
    /// A job (re-optimise).
    Job,
}

/// What changed on the search map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FindChangeKind {
    /// A new find.
    New,
    /// A find got a sighting.
    Updated,
    /// `merged_from` was found to be this find and is gone.
    Merged,
}

/// Payload of a "find" event.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct FindEvent {
    /// What changed.
    pub change: FindChangeKind,
    /// The find as it is now.
    pub find: crate::store::FindRecord,
    /// For a merge: the id that no longer exists.
    pub merged_from: Option<u64>,
}

/// Payload of a "sighting" event: a confirmed person of a frame placed on Earth (a 3D head
/// through the session's local map aligned to its GPS track, or, for a colour-only drone, the
/// person's feet on the ground). The search map merges sightings of
/// all sessions into finds.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct SightingEvent {
    /// The drone.
    pub drone_id: String,
    /// The session's track (3D, or 2D for a colour-only drone).
    pub track_id: u64,
    /// The frame.
    pub seq: u64,
    /// Where: latitude, longitude (WGS84 degrees), height above the ellipsoid (m), and the
    /// horizontal standard deviation (m).
    #[serde(flatten)]
    pub at: crate::pipeline::stages::geo_locate::Located,
    /// The person's box in the colour image, if seen.
    #[schema(value_type = Option<crate::store::BBoxDoc>)]
    pub bbox: Option<gs_core::BBox>,
    /// The detector's confidence.
    pub confidence: f64,
    /// How long before the newest frame the 3D stage had taken when it placed this sighting
    /// its frame was taken, seconds (by the drone's timestamps): sightings placed late (their
    /// frame waited for SLAM's pose, or was placed again once the drone's map was aligned to
    /// its GPS track) are dated back by it on the search map.
    #[serde(default)]
    pub age_s: f64,
    /// When its frame was taken, nanoseconds on the drone's clock (the frame's timestamp):
    /// the search map dates sightings by it, mapped onto its own clock at each session's
    /// first sighting, so a flight replayed faster than it was flown keeps its own time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub taken_ns: Option<i64>,
    /// The person's posture from their skeleton, when known (2D stage).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<crate::store::PostureDoc>)]
    pub posture: Option<gs_mtdt::posture::Posture>,
}

impl SightingEvent {
    /// The sighting as its stage's event.
    pub fn to_stage_event(&self) -> StageEvent {
        EventBody::Sighting(self.clone())
    }
}
