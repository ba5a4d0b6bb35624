//! The bounded runner of batch jobs: at most `concurrency` run at once (the others stay
//! `queued`), one job per session at a time, none that rewrites a map while that session's
//! live SLAM backend is writing it, and at shutdown what is unfinished after the grace period
//! is marked failed with the reason.

use crate::store::{JobStatus, Store};
use std::collections::HashMap;
use std::future::Future;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;
use tokio::sync::Semaphore;

/// Says whether a session's live SLAM backend runs in this process now.
pub type LiveSlam = Arc<dyn Fn(&str) -> bool + Send + Sync>;

/// Why a job that was not finished at shutdown failed.
pub const SHUTDOWN_REASON: &str = "the service shut down before the job finished";

#[derive(Default)]
struct Busy {
    /// Session -> its queued or running job (id, task).
    by_session: HashMap<String, (String, tokio::task::JoinHandle<()>)>,
}

/// The runner; cheap to share.
pub struct JobRunner {
    store: Store,
    permits: Arc<Semaphore>,
    busy: Arc<Mutex<Busy>>,
    closing: AtomicBool,
    live_slam: LiveSlam,
    grace: Duration,
}

impl std::fmt::Debug for JobRunner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("JobRunner")
            .field("pending", &self.pending())
            .finish_non_exhaustive()
    }
}

impl JobRunner {
    /// A runner over `store` running at most `concurrency` jobs at once.
    pub fn new(store: Store, concurrency: usize, grace: Duration, live_slam: LiveSlam) -> Self {
        Self {
            store,
            permits: Arc::new(Semaphore::new(concurrency.max(1))),
            busy: Arc::default(),
            closing: AtomicBool::new(false),
            live_slam,
            grace,
        }
    }

    fn lock(&self) -> MutexGuard<'_, Busy> {
        self.busy.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Refuses a job of `session` when another is queued or running for it, or when it
    /// rewrites the map (`rewrites_map`) while the session's live backend runs.
    pub fn check(&self, session: &str, rewrites_map: bool) -> crate::Result<()> {
        if self.closing.load(Ordering::SeqCst) {
            return Err(crate::Error::Unavailable(
                "the service is shutting down; no new jobs".into(),
            ));
        }
        if let Some((job, _)) = self.lock().by_session.get(session) {
            return Err(crate::Error::FailedPrecondition(format!(
                "job {job} of session {session} is queued or running; one job per session at \
                 a time"
            )));
        }
        if rewrites_map && (self.live_slam)(session) {
            return Err(crate::Error::FailedPrecondition(format!(
                "session {session} is streaming: its live SLAM backend writes the map; close \
                 the session first (rebuild_map works on a snapshot and may run now)"
            )));
        }
        Ok(())
    }

    /// Queues job `job` of `session`: `work` runs once a slot is free (the job is `queued`
    /// until then, and `work` sets it running). Refused as by [`JobRunner::check`].
    pub fn submit<F>(
        &self,
        session: &str,
        job: &str,
        rewrites_map: bool,
        work: F,
    ) -> crate::Result<()>
    where
        F: Future<Output = ()> + Send + 'static,
    {
        self.check(session, rewrites_map)?;
        let mut g = self.lock();
        // Checked again under the lock, so two requests cannot both pass.
        if g.by_session.contains_key(session) {
            return Err(crate::Error::FailedPrecondition(format!(
                "a job of session {session} is queued or running; one job per session at a time"
            )));
        }
        let (permits, busy, s) = (
            Arc::clone(&self.permits),
            Arc::clone(&self.busy),
            session.to_owned(),
        );
        let task = tokio::spawn(async move {
            // A closed semaphore only happens at shutdown, where the job is failed anyway.
            if let Ok(_permit) = permits.acquire_owned().await {
                work.await;
            }
            busy.lock()
                .unwrap_or_else(|p| p.into_inner())
                .by_session
                .remove(&s);
        });
        g.by_session
            .insert(session.to_owned(), (job.to_owned(), task));
        Ok(())
    }

    /// Jobs queued or running now.
    pub fn pending(&self) -> usize {
        self.lock().by_session.len()
    }

    /// Takes no new jobs, waits up to the grace period for the pending ones, then stops the
    /// rest and marks them failed with [`SHUTDOWN_REASON`].
    pub async fn shutdown(&self) {
        self.closing.store(true, Ordering::SeqCst);
        let deadline = tokio::time::Instant::now() + self.grace;
        while self.pending() > 0 && tokio::time::Instant::now() < deadline {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        // Taken before the semaphore closes: a queued job whose wait fails on the closed
        // semaphore removes itself from the map, and would never be marked failed.
        let left: Vec<(String, tokio::task::JoinHandle<()>)> =
            self.lock().by_session.drain().map(|(_, v)| v).collect();
        self.permits.close();
        for (job, task) in left {
            task.abort();
            tracing::warn!(%job, "{SHUTDOWN_REASON}");
            let r = self
                .store
                .set_job_status(
                    &job,
                    JobStatus::Failed,
                    Some(Err(SHUTDOWN_REASON.to_owned())),
                    chrono::Utc::now(),
                )
                .await;
            if let Err(e) = r {
                tracing::error!(%job, "marking the job failed: {e}");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::{JobKind, JobRecord, NewSession};
    use std::sync::atomic::AtomicUsize;

    async fn store(dir: &tempfile::TempDir) -> Store {
        Store::connect(&format!("sqlite://{}/j.db", dir.path().display()))
            .await
            .expect("store")
    }

    async fn session_with_job(store: &Store) -> (String, String) {
        let id = uuid::Uuid::new_v4().to_string();
        store
            .create_session(&NewSession {
                id: id.clone(),
                drone_id: "d".into(),
                intrinsics: gs_core::Intrinsics::kinect(),
                depth_scale: 5000.0,
                frame_rate: 30.0,
                pipelines: vec![],
                store_frames: false,
                detector_2d: None,
                wait_for_perception: false,
                gps_sigma_m: None,
                mavlink_system_id: None,
                camera_pitch_deg: None,
                started_at: chrono::Utc::now(),
            })
            .await
            .expect("session");
        let now = chrono::Utc::now();
        let job = JobRecord {
            id: uuid::Uuid::new_v4().to_string(),
            session_id: id.clone(),
            kind: JobKind::RebuildMap,
            status: JobStatus::Queued,
            result: None,
            error: None,
            created_at: now,
            updated_at: now,
        };
        store.create_job(&job).await.expect("job");
        (id, job.id)
    }

    fn runner(store: &Store, n: usize, live: bool) -> JobRunner {
        JobRunner::new(
            store.clone(),
            n,
            Duration::from_millis(200),
            Arc::new(move |_: &str| live),
        )
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn at_most_the_limit_run_and_one_job_per_session() {
        let dir = tempfile::tempdir().expect("tmp");
        let store = store(&dir).await;
        let r = runner(&store, 1, false);
        let running = Arc::new(AtomicUsize::new(0));
        let most = Arc::new(AtomicUsize::new(0));
        let mut sessions = Vec::new();
        for _ in 0..3 {
            let (s, job) = session_with_job(&store).await;
            let (running, most) = (Arc::clone(&running), Arc::clone(&most));
            r.submit(&s, &job, false, async move {
                let now = running.fetch_add(1, Ordering::SeqCst) + 1;
                most.fetch_max(now, Ordering::SeqCst);
                tokio::time::sleep(Duration::from_millis(60)).await;
                running.fetch_sub(1, Ordering::SeqCst);
            })
            .expect("queued");
            sessions.push((s, job));
        }
        // A second job of a session with one queued or running is refused.
        let e = r
            .submit(&sessions[2].0, "another", false, async {})
            .unwrap_err();
        assert!(matches!(e, crate::Error::FailedPrecondition(_)), "{e}");
        let t0 = std::time::Instant::now();
        while r.pending() > 0 {
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "jobs never finished"
            );
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        assert_eq!(
            most.load(Ordering::SeqCst),
            1,
            "more than one job ran at once"
        );
        // Once done, the session takes a job again.
        r.submit(&sessions[0].0, "next", false, async {})
            .expect("accepted after the first finished");
    }

    #[tokio::test]
    async fn no_map_rewrite_while_the_live_backend_runs() {
        let dir = tempfile::tempdir().expect("tmp");
        let store = store(&dir).await;
        let r = runner(&store, 1, true);
        let e = r.check("s", true).unwrap_err();
        assert!(e.to_string().contains("live SLAM backend"), "{e}");
        r.check("s", false).expect("a snapshot job may run");
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn shutdown_fails_unfinished_jobs_with_the_reason_and_refuses_new_ones() {
        let dir = tempfile::tempdir().expect("tmp");
        let store = store(&dir).await;
        let r = runner(&store, 1, false);
        let (s1, running) = session_with_job(&store).await;
        let (s2, queued) = session_with_job(&store).await;
        for (s, j) in [(&s1, &running), (&s2, &queued)] {
            r.submit(s, j, false, std::future::pending())
                .expect("queued");
        }
        r.shutdown().await;
        for j in [&running, &queued] {
            let rec = store.get_job(j).await.expect("get").expect("job");
            assert_eq!(rec.status, JobStatus::Failed);
            assert_eq!(rec.error.as_deref(), Some(SHUTDOWN_REASON));
        }
        let e = r.submit(&s1, "late", false, async {}).unwrap_err();
        assert!(matches!(e, crate::Error::Unavailable(_)), "{e}");
    }
}
