//! The "map" event: published once a new map version is committed (the SLAM backend's live
//! optimisation, its last results at close, or a job), with the map's size read back from
//! the store so the numbers are those an operator then fetches.

use super::events::{EventBody, EventBus, MapEvent, MapSource};
use crate::store::Store;

/// Who stored the version: the SLAM stage's backend.
pub const SOURCE_BACKEND: MapSource = MapSource::Backend;
/// Who stored the version: a job.
pub const SOURCE_JOB: MapSource = MapSource::Job;

/// Reads the session's map summary and publishes its "map" event; a failed read is logged
/// (the version is stored either way, only the notification is lost).
pub async fn publish_map(events: &EventBus, store: &Store, session_id: &str, source: MapSource) {
    match store.map_summary(session_id).await {
        Ok(m) => {
            let ev = MapEvent {
                session_id: session_id.to_owned(),
                map_version: m.version,
                keyframes: m.keyframes,
                loops: m.loops,
                source,
            };
            events.emit(session_id, EventBody::Map(ev));
        }
        Err(e) => tracing::warn!(session = %session_id, "map event not published: {e}"),
    }
}
