//! The session manager shared by ingest (gRPC) and the API: opens, resumes and closes
//! sessions and owns the running pipeline of each. A session left open by a crash or a
//! restart is resumable: its pipeline is rebuilt from the store on first use.

pub mod auth;
pub mod job_recovery;
pub mod jobs;
pub mod limits;
pub(crate) mod open;
pub mod products;
pub mod search_clock;
pub mod search_map;
#[cfg(test)]
mod search_map_tests;

pub use open::{OpenRequest, Opened};

use crate::config::Config;
use crate::pipeline::events::{EventBody, EventBus, SessionEvent};
use crate::pipeline::{Pipeline, PipelineKind, SessionInfo};
use crate::store::{SessionRecord, SessionStatus, Store};
use crate::{Error, Result};
use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex, MutexGuard};

/// Runs `f` every `period` on a task until `stop` turns true (the service's background
/// sweeps: revoked tokens, idle sessions).
pub fn every_until<F, Fut>(
    period: std::time::Duration,
    mut stop: tokio::sync::watch::Receiver<bool>,
    mut f: F,
) where
    F: FnMut() -> Fut + Send + 'static,
    Fut: std::future::Future<Output = ()> + Send,
{
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(period);
        loop {
            tokio::select! {
                _ = tick.tick() => {}
                r = stop.changed() => {
                    if r.is_err() || *stop.borrow() {
                        return;
                    }
                    continue;
                }
            }
            f().await;
        }
    });
}

/// Live sessions of this process.
#[derive(Default)]
struct Live {
    pipelines: HashMap<String, Arc<Pipeline>>,
    closing: HashSet<String>,
}

/// The shared core of the service.
#[derive(Clone)]
pub struct Sessions {
    store: Store,
    cfg: Arc<Config>,
    live: Arc<Mutex<Live>>,
    events: EventBus,
    products: Arc<products::ProductCache<crate::api::slam_map::VersionedProducts>>,
    jobs: Arc<jobs::JobRunner>,
    auth: Arc<auth::Auth>,
    search: Arc<search_map::SearchMap>,
    /// MAVLink telemetry heard by `serve --mavlink-udp` (empty without a listener).
    telemetry: Arc<crate::ingest::telemetry::Telemetry>,
}

impl Sessions {
    /// A manager over `store` with the service configuration and a fresh event bus.
    pub fn new(store: Store, cfg: Arc<Config>) -> Self {
        let live = Arc::new(Mutex::new(Live::default()));
        let l = Arc::clone(&live);
        let live_slam: jobs::LiveSlam = Arc::new(move |id: &str| {
            l.lock()
                .unwrap_or_else(|p| p.into_inner())
                .pipelines
                .get(id)
                .is_some_and(|p| p.info().pipelines.contains(&PipelineKind::Slam))
        });
        let jobs = Arc::new(jobs::JobRunner::new(
            store.clone(),
            cfg.jobs.concurrency,
            std::time::Duration::from_millis(cfg.jobs.shutdown_grace_ms),
            live_slam,
        ));
        let auth = Arc::new(if cfg.auth.enabled {
            auth::Auth::with_store(store.clone())
        } else {
            auth::Auth::insecure()
        });
        let events = EventBus::default();
        let search = Arc::new(search_map::SearchMap::new(store.clone(), events.clone()));
        Self {
            store,
            cfg,
            live,
            events,
            products: Arc::default(),
            jobs,
            auth,
            search,
            telemetry: Arc::new(crate::ingest::telemetry::Telemetry::default()),
        }
    }

    /// The search map (finds of every session).
    pub fn search(&self) -> &Arc<search_map::SearchMap> {
        &self.search
    }

    /// Who may call, for gRPC and REST alike.
    pub fn auth(&self) -> &Arc<auth::Auth> {
        &self.auth
    }

    /// The batch job runner.
    pub fn jobs(&self) -> &Arc<jobs::JobRunner> {
        &self.jobs
    }

    /// The map products built for open sessions, once per map state.
    pub fn products(
        &self,
    ) -> &Arc<products::ProductCache<crate::api::slam_map::VersionedProducts>> {
        &self.products
    }

    /// The live event bus every session's pipeline publishes on (the SSE endpoint reads it).
    pub fn events(&self) -> &EventBus {
        &self.events
    }

    /// The store behind it.
    pub fn store(&self) -> &Store {
        &self.store
    }

    /// The service configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    fn lock(&self) -> MutexGuard<'_, Live> {
        self.live.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Queue depth of every live session (for metrics).
    pub fn queue_depths(&self) -> Vec<(String, usize)> {
        self.lock()
            .pipelines
            .iter()
            .map(|(id, p)| (id.clone(), p.queue_depth()))
            .collect()
    }

    /// RESOURCE_EXHAUSTED when `max_open_sessions` pipelines run already.
    pub fn check_room(&self) -> Result<()> {
        let max = self.cfg.ingest.max_open_sessions;
        if self.lock().pipelines.len() >= max {
            return Err(Error::ResourceExhausted(format!(
                "{max} sessions are open (max_open_sessions); close one or wait for an idle \
                 one to time out"
            )));
        }
        Ok(())
    }

    /// Closes every session whose pipeline took no frame for `session_idle_timeout_s`,
    /// checking every `every` until `stop` turns true.
    pub fn spawn_idle_sweeper(
        &self,
        every: std::time::Duration,
        stop: tokio::sync::watch::Receiver<bool>,
    ) {
        let timeout = std::time::Duration::from_secs(self.cfg.ingest.session_idle_timeout_s);
        if timeout.is_zero() {
            return;
        }
        let me = self.clone();
        every_until(every, stop, move || {
            let me = me.clone();
            async move {
                let idle: Vec<String> = me
                    .lock()
                    .pipelines
                    .iter()
                    .filter(|(_, p)| p.idle_for() >= timeout)
                    .map(|(id, _)| id.clone())
                    .collect();
                for id in idle {
                    tracing::warn!(session = %id, ?timeout, "no frame for the idle timeout: closing");
                    if let Err(e) = me.close(&id).await {
                        tracing::warn!(session = %id, "closing an idle session: {e}");
                    }
                }
            }
        });
    }

    /// Loads a session that may take frames: NOT_FOUND when unknown, FAILED_PRECONDITION
    /// when closed.
    pub async fn streamable(&self, id: &str) -> Result<SessionRecord> {
        let rec = self
            .store
            .get_session(id)
            .await?
            .ok_or_else(|| Error::NotFound(format!("session {id:?}")))?;
        if rec.status == SessionStatus::Closed {
            return Err(Error::FailedPrecondition(format!("session {id} is closed")));
        }
        Ok(rec)
    }

    /// The MAVLink telemetry the sessions read (the listener writes it).
    pub fn telemetry(&self) -> Arc<crate::ingest::telemetry::Telemetry> {
        Arc::clone(&self.telemetry)
    }

    /// The running pipeline of a session, started (or restarted after a crash) on demand.
    pub async fn attach(&self, id: &str) -> Result<Arc<Pipeline>> {
        {
            let live = self.lock();
            if live.closing.contains(id) {
                return Err(Error::FailedPrecondition(format!(
                    "session {id} is closing"
                )));
            }
            if let Some(p) = live.pipelines.get(id) {
                return Ok(Arc::clone(p));
            }
        }
        self.check_room()?;
        let rec = self.streamable(id).await?;
        if rec.status == SessionStatus::Interrupted {
            self.store
                .set_session_status(id, SessionStatus::Open)
                .await?;
        }
        let p = Pipeline::start(
            info_from_record(&rec),
            self.store.clone(),
            self.cfg.ingest.clone(),
            &self.cfg.pipeline,
            self.events.clone(),
        )
        .await?;
        let (winner, extra) = {
            let mut live = self.lock();
            if live.closing.contains(id) {
                (None, Some(p))
            } else if let Some(existing) = live.pipelines.get(id) {
                // Another stream attached at the same time; keep its pipeline.
                (Some(Arc::clone(existing)), Some(p))
            } else {
                live.pipelines.insert(id.to_string(), Arc::clone(&p));
                crate::metrics::sessions_open(live.pipelines.len());
                (Some(p), None)
            }
        };
        if let (Some(p), None) = (&winner, &extra) {
            if let Some(sys) = rec.mavlink_system_id.and_then(|s| u8::try_from(s).ok()) {
                let tel = Arc::clone(&self.telemetry);
                let pitch = rec.camera_pitch_deg;
                p.set_position_source(Arc::new(move |t| crate::pipeline::Nav {
                    gps: tel.position_at(sys, t),
                    height_agl_m: tel.height_at(sys, t),
                    // The gimbal's own report, else a fixed pitch along the heading.
                    attitude: tel.camera_attitude_at(sys, t, pitch),
                }));
            }
            self.note_slam_restart(p).await;
        }
        if let Some(extra) = extra {
            extra.shutdown().await;
        }
        winner.ok_or_else(|| Error::FailedPrecondition(format!("session {id} is closing")))
    }

    /// A pipeline started on a session that already stored SLAM keyframes (a resume after a
    /// restart) runs SLAM from a fresh map: says so in the log and records the seam, which
    /// the trajectory reports. A failure to record it is logged; SLAM goes on either way.
    async fn note_slam_restart(&self, p: &Pipeline) {
        let info = p.info();
        let Some(after_seq) = p.resumed_after() else {
            return;
        };
        if !info.pipelines.contains(&PipelineKind::Slam) {
            return;
        }
        let keyframes_before = match self.store.map_summary(&info.id).await {
            Ok(m) if m.keyframes > 0 => m.keyframes,
            Ok(_) => return,
            Err(e) => {
                tracing::warn!(session = %info.id, "checking for a SLAM restart: {e}");
                return;
            }
        };
        tracing::warn!(
            session = %info.id,
            after_seq,
            keyframes_before,
            "resumed session: SLAM starts a fresh map; later frames are not aligned to the \
             keyframes stored before the restart"
        );
        let r = crate::store::SlamRestart {
            after_seq,
            keyframes_before,
            at: chrono::Utc::now(),
        };
        if let Err(e) = self.store.record_slam_restart(&info.id, &r).await {
            tracing::warn!(session = %info.id, "recording the SLAM restart: {e}");
        }
    }

    /// Closes a session for `who`: its own drone (by the token's bound drone_id) or an admin.
    pub async fn close_as(&self, who: &auth::Principal, id: &str) -> Result<SessionRecord> {
        let rec = self
            .store
            .get_session(id)
            .await?
            .ok_or_else(|| Error::NotFound(format!("session {id:?}")))?;
        who.may_use_session(&rec)?;
        self.close(id).await
    }

    /// Checks that `who` may stream into session `id` (NOT_FOUND, FAILED_PRECONDITION or
    /// PERMISSION_DENIED otherwise).
    pub async fn may_stream(&self, who: &auth::Principal, id: &str) -> Result<()> {
        who.may_use_session(&self.streamable(id).await?)
    }

    /// Closes a session: drains and commits its queue, writes the counters, marks it closed
    /// and returns the final record. Closing a closed session returns it again.
    pub async fn close(&self, id: &str) -> Result<SessionRecord> {
        let rec = self
            .store
            .get_session(id)
            .await?
            .ok_or_else(|| Error::NotFound(format!("session {id:?}")))?;
        if rec.status == SessionStatus::Closed {
            return Ok(rec);
        }
        let pipeline = {
            let mut live = self.lock();
            live.closing.insert(id.to_string());
            let p = live.pipelines.remove(id);
            crate::metrics::sessions_open(live.pipelines.len());
            p
        };
        if let Some(p) = pipeline {
            p.shutdown().await;
        }
        let res = self.store.close_session(id, chrono::Utc::now()).await;
        self.lock().closing.remove(id);
        res?;
        let rec = self
            .store
            .get_session(id)
            .await?
            .ok_or_else(|| Error::Internal(format!("session {id} vanished while closing")))?;
        let ev = SessionEvent {
            status: rec.status,
            frames_stored: rec.frames_stored,
        };
        self.events.emit(id, EventBody::Session(ev));
        Ok(rec)
    }

    /// Drains every live pipeline (graceful shutdown); the sessions stay open, so drones
    /// resume them after the restart.
    pub async fn shutdown(&self) {
        let all: Vec<_> = self.lock().pipelines.drain().map(|(_, p)| p).collect();
        futures::future::join_all(all.iter().map(|p| p.shutdown())).await;
        self.jobs.shutdown().await;
    }
}

/// The pipeline view of a stored session.
pub fn info_from_record(r: &SessionRecord) -> SessionInfo {
    let mut pipelines: Vec<PipelineKind> = r.pipelines.clone();
    pipelines.sort();
    SessionInfo {
        id: r.id.clone(),
        drone_id: r.drone_id.clone(),
        intrinsics: r.intrinsics.clone(),
        depth_scale: r.depth_scale,
        frame_rate: r.frame_rate,
        pipelines,
        store_frames: r.store_frames,
        wait_for_perception: r.wait_for_perception,
        gps_sigma_m: r.gps_sigma_m,
        detector_2d: r
            .detector_2d
            .as_deref()
            .and_then(crate::pipeline::detector2d::from_name),
    }
}
