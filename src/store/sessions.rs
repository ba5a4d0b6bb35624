//! Sessions: create, read, list, close, status and counters.

use super::rows::{session_columns, SessionRow};
use super::BeginWrite;
use super::{
    on_pool, to_i64, to_json, CountDelta, NewSession, SessionRecord, SessionStatus, Store,
};
use chrono::{DateTime, Utc};

impl Store {
    /// Stores a new open session (and its drone, first seen now) and returns it.
    pub async fn create_session(&self, s: &NewSession) -> crate::Result<SessionRecord> {
        s.intrinsics.validate()?;
        let intrinsics = to_json(&s.intrinsics)?;
        let pipelines = to_json(&s.pipelines)?;
        on_pool!(self, |pool| {
            let mut tx = pool.begin_write().await?;
            sqlx::query(
                "INSERT INTO drones (id, first_seen_at, last_seen_at) VALUES ($1, $2, $2) \
                 ON CONFLICT (id) DO UPDATE SET last_seen_at = excluded.last_seen_at",
            )
            .bind(&s.drone_id)
            .bind(s.started_at)
            .execute(&mut *tx)
            .await?;
            let inserted = sqlx::query(
                "INSERT INTO sessions (id, drone_id, status, started_at, intrinsics, depth_scale, \
                 frame_rate, pipelines, store_frames, detector_2d, wait_for_perception, gps_sigma_m, \
                 mavlink_system_id, camera_pitch_deg) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14) ON CONFLICT (id) DO NOTHING",
            )
            .bind(&s.id)
            .bind(&s.drone_id)
            .bind(SessionStatus::Open.as_str())
            .bind(s.started_at)
            .bind(&intrinsics)
            .bind(f64::from(s.depth_scale))
            .bind(f64::from(s.frame_rate))
            .bind(&pipelines)
            .bind(s.store_frames)
            .bind(&s.detector_2d)
            .bind(s.wait_for_perception)
            .bind(s.gps_sigma_m)
            .bind(s.mavlink_system_id.map(i64::from))
            .bind(s.camera_pitch_deg)
            .execute(&mut *tx)
            .await?
            .rows_affected();
            if inserted == 0 {
                return Err(crate::Error::AlreadyExists(format!("session {}", s.id)));
            }
            tx.commit().await?;
        });
        self.get_session(&s.id)
            .await?
            .ok_or_else(|| crate::Error::Internal(format!("session {} vanished", s.id)))
    }

    /// One session, or None when the id is unknown.
    pub async fn get_session(&self, id: &str) -> crate::Result<Option<SessionRecord>> {
        let row: Option<SessionRow> = on_pool!(self, |pool| {
            sqlx::query_as(concat!(
                "SELECT ",
                session_columns!(),
                " FROM sessions WHERE id = $1"
            ))
            .bind(id)
            .fetch_optional(pool)
            .await?
        });
        let Some(mut rec) = row.map(SessionRow::into_record).transpose()? else {
            return Ok(None);
        };
        rec.set_progress(self.stage_progress(id).await?);
        Ok(Some(rec))
    }

    /// Sessions newest first (by start time, then id), `limit` of them after skipping `offset`.
    pub async fn list_sessions(
        &self,
        limit: u32,
        offset: u32,
    ) -> crate::Result<Vec<SessionRecord>> {
        let rows: Vec<SessionRow> = on_pool!(self, |pool| {
            sqlx::query_as(concat!(
                "SELECT ",
                session_columns!(),
                " FROM sessions ORDER BY started_at DESC, id DESC LIMIT $1 OFFSET $2"
            ))
            .bind(i64::from(limit))
            .bind(i64::from(offset))
            .fetch_all(pool)
            .await?
        });
        let mut progress = self.stage_progress_page(limit, offset).await?;
        rows.into_iter()
            .map(|r| {
                let mut rec = r.into_record()?;
                rec.set_progress(progress.remove(&rec.id).unwrap_or_default());
                Ok(rec)
            })
            .collect()
    }

    /// How many sessions exist (for paging).
    pub async fn count_sessions(&self) -> crate::Result<u64> {
        let n: i64 = on_pool!(self, |pool| {
            sqlx::query_scalar("SELECT COUNT(*) FROM sessions")
                .fetch_one(pool)
                .await?
        });
        super::to_u64(n, "session count")
    }

    /// Marks a session closed at `ended_at`. NotFound for an unknown id.
    pub async fn close_session(&self, id: &str, ended_at: DateTime<Utc>) -> crate::Result<()> {
        let n = on_pool!(self, |pool| {
            sqlx::query("UPDATE sessions SET status = $1, ended_at = $2 WHERE id = $3")
                .bind(SessionStatus::Closed.as_str())
                .bind(ended_at)
                .bind(id)
                .execute(pool)
                .await?
                .rows_affected()
        });
        found(n, id)
    }

    /// Sets a session's status (e.g. back to open on resume, interrupted on a lost stream).
    pub async fn set_session_status(&self, id: &str, status: SessionStatus) -> crate::Result<()> {
        let n = on_pool!(self, |pool| {
            sqlx::query("UPDATE sessions SET status = $1 WHERE id = $2")
                .bind(status.as_str())
                .bind(id)
                .execute(pool)
                .await?
                .rows_affected()
        });
        found(n, id)
    }

    /// Adds to the session's counters (received, duplicate, dropped, rejected); stored is
    /// counted by `commit_frames`.
    pub async fn add_counts(&self, id: &str, delta: &CountDelta) -> crate::Result<()> {
        let n = on_pool!(self, |pool| {
            sqlx::query(
                "UPDATE sessions SET frames_received = frames_received + $1, \
                 frames_duplicate = frames_duplicate + $2, frames_dropped = frames_dropped + $3, \
                 frames_rejected = frames_rejected + $4 WHERE id = $5",
            )
            .bind(to_i64(delta.received, "received")?)
            .bind(to_i64(delta.duplicate, "duplicate")?)
            .bind(to_i64(delta.dropped, "dropped")?)
            .bind(to_i64(delta.rejected, "rejected")?)
            .bind(id)
            .execute(pool)
            .await?
            .rows_affected()
        });
        found(n, id)
    }
}

/// NotFound when an update touched no session row.
fn found(rows: u64, id: &str) -> crate::Result<()> {
    if rows == 0 {
        Err(crate::Error::NotFound(format!("session {id}")))
    } else {
        Ok(())
    }
}
