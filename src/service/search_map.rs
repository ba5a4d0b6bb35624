//! The search map: every session's sightings (3D people placed on Earth) merged into finds by
//! gs-geo's FindMerger, one map for the whole search. Finds are kept in the store and each
//! change is published as a `find` event (new, updated, merged) right after it is stored.

use super::search_clock::SearchClock;
pub use crate::pipeline::events::FindEvent;
use crate::pipeline::events::{EventBody, EventBus, FindChangeKind, SightingEvent};
use crate::store::{FindRecord, SightingRef, Store};
use chrono::{DateTime, TimeZone, Utc};
use gs_core::GeoFix;
use gs_geo::{EnuFrame, Find, FindChange, FindMerger, MergeConfig, Sighting};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::sync::{Arc, Mutex, MutexGuard};
use tokio::sync::broadcast;

/// Sightings taken into one store transaction at most.
const BATCH: usize = 256;
/// How often held tracks are looked at when no sighting comes.
const HOLD_TICK: std::time::Duration = std::time::Duration::from_millis(100);

struct Inner {
    merger: FindMerger,
    /// Dates sightings by their frames' time.
    clock: SearchClock,
    /// The search's ENU frame: anchored at the first find ever made.
    frame: Option<EnuFrame>,
    /// The newest sighting's frame and box of each find.
    latest: BTreeMap<u64, SightingRef>,
    /// The newest sighting's frame and box of each track just sighted or still held (a held
    /// track's find is made later); emptied of the others after every batch.
    by_track: HashMap<(String, u64), SightingRef>,
    /// The latest posture each (session, track) showed; a find's is its newest track's.
    postures: HashMap<(String, u64), gs_mtdt::posture::Posture>,
}

/// A find change as published: session, change, find id, absorbed id.
type Published = (String, FindChangeKind, u64, Option<u64>);

impl Inner {
    /// Records the merger's `changes` for publishing (under `session`, else the session of the
    /// find's newest sighting) and keeps each changed find's newest frame and box.
    fn note(&mut self, changes: Vec<FindChange>, session: Option<&str>, out: &mut Vec<Published>) {
        for c in changes {
            let (change, id, from) = match c {
                FindChange::New(id) => (FindChangeKind::New, id, None),
                FindChange::Updated(id) => (FindChangeKind::Updated, id, None),
                FindChange::Merged { into, from } => (FindChangeKind::Merged, into, Some(from)),
            };
            if let Some(f) = from {
                self.latest.remove(&f);
            }
            let Some(newest) = self.merger.get(id).map(|f| f.latest.clone()) else {
                continue;
            };
            let key = (newest.session_id.clone(), newest.track_id);
            if let Some(r) = self.by_track.get(&key).filter(|r| r.seq == newest.seq) {
                self.latest.insert(id, r.clone());
            }
            let sess = session.map_or(newest.session_id, str::to_string);
            out.push((sess, change, id, from));
        }
    }
}

/// The finds of the whole search.
pub struct SearchMap {
    inner: Mutex<Inner>,
    store: Store,
    events: EventBus,
    /// Subscribed at construction, so no sighting published after it is missed.
    rx: Mutex<Option<broadcast::Receiver<crate::pipeline::events::Event>>>,
}

fn seconds(t: DateTime<Utc>) -> f64 {
    t.timestamp_micros() as f64 * 1e-6
}

fn time_of(s: f64) -> DateTime<Utc> {
    Utc.timestamp_micros((s * 1e6) as i64)
        .single()
        .unwrap_or_else(Utc::now)
}

impl std::fmt::Debug for SearchMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SearchMap")
            .field("finds", &self.lock().merger.finds().count())
            .finish()
    }
}

impl SearchMap {
    /// An empty map listening to `events` (call [`SearchMap::start`] to load and run it).
    pub fn new(store: Store, events: EventBus) -> Self {
        let rx = events.subscribe();
        Self {
            inner: Mutex::new(Inner {
                merger: FindMerger::new(MergeConfig::default(), 1),
                clock: SearchClock::default(),
                frame: None,
                latest: BTreeMap::new(),
                by_track: HashMap::new(),
                postures: HashMap::new(),
            }),
            store,
            events,
            rx: Mutex::new(Some(rx)),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Loads the stored finds and merges sightings on a task until `stop` turns true.
    pub async fn start(
        self: &Arc<Self>,
        mut stop: tokio::sync::watch::Receiver<bool>,
    ) -> crate::Result<()> {
        let stored = self.store.load_finds().await?;
        {
            let mut g = self.lock();
            for r in stored {
                let frame = g.frame.get_or_insert_with(|| {
                    EnuFrame::new(GeoFix {
                        lat: r.lat,
                        lon: r.lon,
                        alt: r.alt,
                    })
                });
                let enu = frame.to_enu(&GeoFix {
                    lat: r.lat,
                    lon: r.lon,
                    alt: r.alt,
                });
                let latest = sighting_of(
                    &r.latest,
                    seconds(r.last_seen_at),
                    enu,
                    r.sigma_m,
                    r.confidence,
                );
                g.latest.insert(r.id, r.latest.clone());
                if let Some(p) = r.posture {
                    g.postures
                        .insert((r.latest.session_id.clone(), r.latest.track_id), p);
                }
                g.merger.restore(Find {
                    id: r.id,
                    enu,
                    sigma_m: r.sigma_m,
                    best_sigma_m: r.sigma_m,
                    // Stored finds keep their stated uncertainty as what they average from.
                    filter_var: r.sigma_m.powi(2),
                    first_s: seconds(r.first_seen_at),
                    last_s: seconds(r.last_seen_at),
                    sightings: r.sightings,
                    drones: r.drones.iter().cloned().collect::<BTreeSet<_>>(),
                    tracks: r.tracks.clone(),
                    confidence: r.confidence,
                    latest,
                });
            }
        }
        let rx = self.rx.lock().unwrap_or_else(|p| p.into_inner()).take();
        let Some(mut rx) = rx else {
            return Ok(());
        };
        let me = Arc::clone(self);
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(HOLD_TICK);
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            loop {
                let first = tokio::select! {
                    r = rx.recv() => r,
                    _ = tick.tick() => {
                        me.take(Vec::new()).await;
                        continue;
                    }
                    r = stop.changed() => {
                        if r.is_err() || *stop.borrow() {
                            return;
                        }
                        continue;
                    }
                };
                let mut batch = Vec::new();
                let mut next = Some(first);
                while let Some(r) = next {
                    match r {
                        Ok(crate::pipeline::events::Event {
                            session_id,
                            body: EventBody::Sighting(s),
                        }) => batch.push((session_id, s)),
                        Ok(_) => {}
                        Err(broadcast::error::RecvError::Lagged(n)) => {
                            tracing::warn!(missed = n, "search map fell behind the event bus");
                        }
                        Err(broadcast::error::RecvError::Closed) => return,
                    }
                    next = if batch.len() < BATCH {
                        rx.try_recv().ok().map(Ok)
                    } else {
                        None
                    };
                }
                if !batch.is_empty() {
                    me.take(batch).await;
                }
            }
        });
        Ok(())
    }

    /// Merges sightings, stores the finds they changed, then publishes their `find` events.
    async fn take(&self, batch: Vec<(String, SightingEvent)>) {
        let now = seconds(Utc::now());
        let (events, changed, gone) = {
            let mut g = self.lock();
            let mut out: Vec<Published> = Vec::new();
            for (session_id, s) in batch {
                let Inner { frame, clock, .. } = &mut *g;
                let Some((r, sighting)) = place(frame, clock, &session_id, &s, now) else {
                    continue;
                };
                if let Some(p) = s.posture {
                    g.postures.insert((r.session_id.clone(), r.track_id), p);
                }
                g.by_track.insert((r.session_id.clone(), r.track_id), r);
                let changes = g.merger.add(sighting);
                g.note(changes, Some(&session_id), &mut out);
            }
            // Tracks held long enough that no new sighting joined: joined now.
            // Each session's on its own clock (a replay runs ahead, two streams apart).
            let Inner { merger, clock, .. } = &mut *g;
            let due = merger.flush_due_by(|sess| clock.present(sess, now));
            g.note(due, None, &mut out);
            let Inner {
                merger, by_track, ..
            } = &mut *g;
            by_track.retain(|(s, t), _| merger.is_held(s, *t));
            let ids: BTreeSet<u64> = out.iter().map(|o| o.2).collect();
            let gone: Vec<u64> = out.iter().filter_map(|o| o.3).collect();
            let changed: Vec<FindRecord> = ids.iter().filter_map(|id| record_of(&g, *id)).collect();
            (out, changed, gone)
        };
        if changed.is_empty() && gone.is_empty() {
            return;
        }
        if let Err(e) = self.store.save_finds(&changed, &gone).await {
            tracing::error!(error = %e, "storing finds failed; they stay on the live map");
        }
        let by_id: BTreeMap<u64, &FindRecord> = changed.iter().map(|f| (f.id, f)).collect();
        for (session_id, change, id, from) in events {
            if let Some(find) = by_id.get(&id) {
                let ev = FindEvent {
                    change,
                    find: (*find).clone(),
                    merged_from: from,
                };
                self.events.emit(&session_id, EventBody::Find(ev));
            }
        }
    }

    /// Every find now, newest sighting first.
    pub fn list(&self) -> Vec<FindRecord> {
        let g = self.lock();
        let mut v: Vec<FindRecord> = g
            .merger
            .finds()
            .filter_map(|f| record_of(&g, f.id))
            .collect();
        v.sort_by(|a, b| b.last_seen_at.cmp(&a.last_seen_at).then(a.id.cmp(&b.id)));
        v
    }

    /// One find.
    pub fn get(&self, id: u64) -> Option<FindRecord> {
        record_of(&self.lock(), id)
    }
}

/// Sighting `s` of session `session_id`, received at `now_s` (seconds), as the merger takes
/// it: placed in the search's ENU `frame` (anchored at the first sighting ever placed) and
/// dated by its frame's time on the server's clock; `None` for a position off the Earth.
pub fn place(
    frame: &mut Option<EnuFrame>,
    clock: &mut SearchClock,
    session_id: &str,
    s: &SightingEvent,
    now_s: f64,
) -> Option<(SightingRef, Sighting)> {
    let fix = GeoFix::new(s.at.lat, s.at.lon, s.at.alt).ok()?;
    let enu = frame.get_or_insert_with(|| EnuFrame::new(fix)).to_enu(&fix);
    let r = SightingRef {
        session_id: session_id.to_string(),
        drone_id: s.drone_id.clone(),
        track_id: s.track_id,
        seq: s.seq,
        bbox: s.bbox,
    };
    // Dated by its frame's time (a sighting placed late goes back to its frame).
    let taken = s.taken_ns.map(|ns| ns as f64 * 1e-9);
    let t = clock.date(session_id, taken, now_s, s.age_s);
    let sighting = sighting_of(&r, t, enu, s.at.sigma_m, s.confidence);
    Some((r, sighting))
}

fn sighting_of(
    r: &SightingRef,
    t_s: f64,
    enu: nalgebra::Vector3<f64>,
    sigma_m: f64,
    confidence: f64,
) -> Sighting {
    Sighting {
        session_id: r.session_id.clone(),
        drone_id: r.drone_id.clone(),
        track_id: r.track_id,
        seq: r.seq,
        t_s,
        enu,
        sigma_m,
        confidence,
    }
}

fn record_of(g: &Inner, id: u64) -> Option<FindRecord> {
    let f = g.merger.get(id)?;
    let latest = g.latest.get(&id).cloned();
    record_from(
        f,
        g.frame.as_ref()?,
        g.merger.config(),
        latest,
        posture_of(g, f),
    )
}

/// Find `f` as stored and served: placed on Earth through the search's ENU `frame`, its
/// newest sighting `latest` (with its box) when known, else the merger's.
pub fn record_from(
    f: &Find,
    frame: &EnuFrame,
    cfg: &MergeConfig,
    latest: Option<SightingRef>,
    posture: Option<gs_mtdt::posture::Posture>,
) -> Option<FindRecord> {
    let at = frame.to_geo(&f.enu)?;
    let latest = latest.unwrap_or_else(|| SightingRef {
        session_id: f.latest.session_id.clone(),
        drone_id: f.latest.drone_id.clone(),
        track_id: f.latest.track_id,
        seq: f.latest.seq,
        bbox: None,
    });
    Some(FindRecord {
        id: f.id,
        lat: at.lat,
        lon: at.lon,
        alt: at.alt,
        sigma_m: f.sigma_m,
        first_seen_at: time_of(f.first_s),
        last_seen_at: time_of(f.last_s),
        sightings: f.sightings,
        confirmed: f.confirmed(cfg),
        confidence: f.confidence,
        drones: f.drones.iter().cloned().collect(),
        tracks: f.tracks.clone(),
        latest,
        posture,
    })
}

/// A find's posture: that of the newest of its tracks that showed one.
fn posture_of(g: &Inner, f: &Find) -> Option<gs_mtdt::posture::Posture> {
    let mut tracks: Vec<&(String, u64, f64)> = f.tracks.iter().collect();
    tracks.sort_by(|a, b| b.2.total_cmp(&a.2));
    tracks
        .into_iter()
        .find_map(|(s, t, _)| g.postures.get(&(s.clone(), *t)).copied())
}
