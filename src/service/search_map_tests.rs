//! The search map keeps a person's posture: a find takes the posture its newest track showed,
//! keeps it through sightings that do not tell, stores it, and has it again after a restart.

use super::search_map::SearchMap;
use crate::pipeline::events::{EventBody, EventBus, SightingEvent};
use crate::pipeline::stages::geo_locate::Located;
use crate::store::Store;
use gs_mtdt::posture::Posture;
use std::sync::Arc;
use std::time::Duration;

/// How long a find may take to appear (the merger holds a new track for half a second).
const WAIT: Duration = Duration::from_secs(10);

fn sighting(track_id: u64, seq: u64, posture: Option<Posture>) -> EventBody {
    EventBody::Sighting(SightingEvent {
        drone_id: "d1".into(),
        track_id,
        seq,
        at: Located {
            lat: 46.5,
            lon: 7.25,
            alt: 1200.0,
            sigma_m: 0.5,
        },
        bbox: None,
        confidence: 0.8,
        age_s: 0.0,
        taken_ns: None,
        posture,
    })
}

/// A fresh SQLite store in `dir`.
async fn sqlite_in(dir: &tempfile::TempDir) -> Store {
    Store::connect(&format!("sqlite://{}/f.db", dir.path().display()))
        .await
        .expect("store")
}

async fn started(
    store: &Store,
    events: &EventBus,
) -> (Arc<SearchMap>, tokio::sync::watch::Sender<bool>) {
    let map = Arc::new(SearchMap::new(store.clone(), events.clone()));
    let (stop_tx, stop) = tokio::sync::watch::channel(false);
    map.start(stop).await.expect("start");
    (map, stop_tx)
}

/// Waits until the map's single find satisfies `ok`.
async fn find_where(map: &SearchMap, ok: impl Fn(&crate::store::FindRecord) -> bool) {
    let t0 = std::time::Instant::now();
    loop {
        let finds = map.list();
        if finds.len() == 1 && ok(&finds[0]) {
            return;
        }
        assert!(t0.elapsed() < WAIT, "finds now: {finds:?}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_find_keeps_the_posture_its_track_showed_through_a_restart() {
    let dir = tempfile::tempdir().expect("tempdir");
    let store = sqlite_in(&dir).await;
    let events = EventBus::new(64);
    let (map, stop) = started(&store, &events).await;
    for seq in 1..=3 {
        events.emit("s1", sighting(1, seq, Some(Posture::Lying)));
    }
    find_where(&map, |f| f.sightings >= 3).await;
    assert_eq!(map.list()[0].posture, Some(Posture::Lying));
    // Sightings whose frame had no skeleton keep what the person showed.
    for seq in 4..=6 {
        events.emit("s1", sighting(1, seq, None));
    }
    find_where(&map, |f| f.sightings >= 6).await;
    assert_eq!(map.list()[0].posture, Some(Posture::Lying));
    let stored = store.load_finds().await.expect("load");
    assert_eq!(stored.len(), 1);
    assert_eq!(stored[0].posture, Some(Posture::Lying));
    // A newer posture of the same track replaces it (the person sat up).
    events.emit("s1", sighting(1, 7, Some(Posture::Sitting)));
    find_where(&map, |f| f.posture == Some(Posture::Sitting)).await;
    // The live map shows a change before its store write returns: restart once it is stored.
    let t0 = std::time::Instant::now();
    loop {
        let stored = store.load_finds().await.expect("load");
        if stored.first().and_then(|f| f.posture) == Some(Posture::Sitting) {
            break;
        }
        assert!(t0.elapsed() < WAIT, "stored now: {stored:?}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let _ = stop.send(true);

    // A restarted server has it from the store.
    let (again, _stop) = started(&store, &EventBus::new(8)).await;
    let finds = again.list();
    assert_eq!(finds.len(), 1);
    assert_eq!(finds[0].posture, Some(Posture::Sitting));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_flight_replayed_in_a_burst_keeps_its_frames_time_on_the_map() {
    let dir = tempfile::tempdir().expect("tempdir");
    let store = sqlite_in(&dir).await;
    let events = EventBus::new(256);
    let (map, _stop) = started(&store, &events).await;
    // Three seconds of a drone's flight at 30 fps, sent as fast as the server takes it.
    let t0_ns = 5_000_000_000_i64;
    for seq in 1..=90u64 {
        let EventBody::Sighting(mut s) = sighting(1, seq, None) else {
            unreachable!("a sighting");
        };
        s.taken_ns = Some(t0_ns + (seq as i64 - 1) * 1_000_000_000 / 30);
        events.emit("s1", EventBody::Sighting(s));
    }
    find_where(&map, |f| f.sightings >= 90).await;
    let f = &map.list()[0];
    let span = (f.last_seen_at - f.first_seen_at).num_milliseconds();
    // The frames' 2.97 s, not the few milliseconds they took to arrive.
    assert!((2960..=2980).contains(&span), "seen over {span} ms");
    // It starts where the server got the flight's first sighting, not in the drone's epoch.
    let lag = (chrono::Utc::now() - f.first_seen_at).num_seconds().abs();
    assert!(
        lag < 10,
        "first seen {} (now {})",
        f.first_seen_at,
        chrono::Utc::now()
    );
}
