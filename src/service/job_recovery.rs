//! Jobs whose process died: a job runs on a task of the process that accepted it and beats a
//! heartbeat (its `updated_at`) while it runs; a queued or running job without a heartbeat
//! for [`JOB_STALE_AFTER`] belongs to a process that crashed or restarted, and is marked
//! failed with [`INTERRUPTED_REASON`] (at start-up, then every [`JOB_SWEEP_EVERY`]).
//!
//! Failing rather than re-running: a job is cheap to ask for again, while re-running it here
//! could run it twice when another instance on the same PostgreSQL still holds it, and would
//! repeat a job that crashed the service in the first place.

use crate::store::Store;
use std::time::Duration;
use tokio::sync::watch;

/// How often a running job refreshes its heartbeat.
pub const JOB_HEARTBEAT: Duration = Duration::from_secs(5);
/// A job whose heartbeat is older than this is taken for interrupted (six missed beats, so a
/// busy database or a long GC pause on a sibling instance does not fail a live job).
pub const JOB_STALE_AFTER: Duration = Duration::from_secs(30);
/// How often a running service looks for interrupted jobs (other instances' included).
pub const JOB_SWEEP_EVERY: Duration = Duration::from_secs(10);
/// The error of a job failed by the sweep.
pub const INTERRUPTED_REASON: &str = "interrupted: the service restarted before the job finished";

/// Fails every job without a heartbeat for [`JOB_STALE_AFTER`]; returns how many it failed.
pub async fn sweep(store: &Store) -> crate::Result<usize> {
    let now = chrono::Utc::now();
    let stale = chrono::Duration::from_std(JOB_STALE_AFTER)
        .map_err(|e| crate::Error::Internal(format!("job staleness: {e}")))?;
    let failed = store
        .fail_stale_jobs(now - stale, INTERRUPTED_REASON, now)
        .await?;
    for id in &failed {
        tracing::warn!(job = %id, "{INTERRUPTED_REASON}: marked failed");
    }
    Ok(failed.len())
}

/// Sweeps every [`JOB_SWEEP_EVERY`] until `stop` turns true; errors are logged and retried.
pub fn spawn_sweeper(store: Store, mut stop: watch::Receiver<bool>) -> tokio::task::JoinHandle<()> {
    tokio::spawn(async move {
        let stopped = async move {
            let _ = stop.wait_for(|s| *s).await;
        };
        tokio::pin!(stopped);
        let mut every = tokio::time::interval(JOB_SWEEP_EVERY);
        // The first tick is immediate; start-up already swept.
        every.tick().await;
        loop {
            tokio::select! {
                _ = every.tick() => {
                    if let Err(e) = sweep(&store).await {
                        tracing::warn!("sweeping interrupted jobs: {e}");
                    }
                }
                _ = &mut stopped => return,
            }
        }
    })
}
