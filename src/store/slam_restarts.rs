//! SLAM restarts: the seams where a resumed session's SLAM began a fresh map (a service
//! restart loses the live map; frames after the seam are in a new, unaligned world frame).

use super::{on_pool, to_i64, to_u64, Store};
use chrono::{DateTime, Utc};
use serde::Serialize;
use utoipa::ToSchema;

/// One restart of a session's SLAM.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct SlamRestart {
    /// The last frame stored before it: later frames are tracked in the fresh map.
    pub after_seq: u64,
    /// Keyframes stored before it, which the fresh map does not contain.
    pub keyframes_before: u64,
    /// When the fresh map was started.
    pub at: DateTime<Utc>,
}

impl Store {
    /// Records a restart (a second record for the same seam is ignored).
    pub async fn record_slam_restart(
        &self,
        session_id: &str,
        r: &SlamRestart,
    ) -> crate::Result<()> {
        let seq = to_i64(r.after_seq, "after_seq")?;
        let kfs = to_i64(r.keyframes_before, "keyframes_before")?;
        on_pool!(self, |pool| {
            sqlx::query(
                "INSERT INTO slam_restarts (session_id, after_seq, keyframes_before, created_at) \
                 VALUES ($1, $2, $3, $4) ON CONFLICT (session_id, after_seq) DO NOTHING",
            )
            .bind(session_id)
            .bind(seq)
            .bind(kfs)
            .bind(r.at)
            .execute(pool)
            .await?;
        });
        Ok(())
    }

    /// The session's SLAM restarts, oldest first.
    pub async fn slam_restarts(&self, session_id: &str) -> crate::Result<Vec<SlamRestart>> {
        let rows: Vec<(i64, i64, DateTime<Utc>)> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT after_seq, keyframes_before, created_at FROM slam_restarts \
                 WHERE session_id = $1 ORDER BY after_seq",
            )
            .bind(session_id)
            .fetch_all(pool)
            .await?
        });
        rows.into_iter()
            .map(|(seq, kfs, at)| {
                Ok(SlamRestart {
                    after_seq: to_u64(seq, "after_seq")?,
                    keyframes_before: to_u64(kfs, "keyframes_before")?,
                    at,
                })
            })
            .collect()
    }
}
