//! Frames: the batched, idempotent commit and the metadata queries.

use super::outputs::insert_outputs;
use super::rows::FrameRow;
use super::BeginWrite;
use super::{
    on_pool, to_i64, to_u64, Blob, CommitOutcome, FrameMeta, FrameQuery, FrameRecord, Store,
};
use std::collections::BTreeMap;

impl Store {
    /// ONE transaction: inserts every frame not already stored (unique (session_id, seq)) with
    /// all its stage outputs and blobs, and bumps frames_stored; returns, per input frame,
    /// Inserted or Duplicate. A duplicate (also one repeated inside the batch) is never stored
    /// twice and its outputs are ignored. Nothing is written when any insert fails.
    pub async fn commit_frames(&self, frames: &[FrameRecord]) -> crate::Result<Vec<CommitOutcome>> {
        if frames.is_empty() {
            return Ok(Vec::new());
        }
        let mut outcomes = Vec::with_capacity(frames.len());
        let mut stored: BTreeMap<&str, i64> = BTreeMap::new();
        on_pool!(self, |pool| {
            let mut tx = pool.begin_write().await?;
            for f in frames {
                let seq = to_i64(f.seq, "seq")?;
                let inserted = sqlx::query(
                    "INSERT INTO frames (session_id, seq, timestamp_ns, received_at, width, \
                     height, has_depth, pose, tracking_state, gps_lat, gps_lon, gps_alt) \
                     VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12) \
                     ON CONFLICT (session_id, seq) DO NOTHING",
                )
                .bind(&f.session_id)
                .bind(seq)
                .bind(f.timestamp_ns)
                .bind(f.received_at)
                .bind(i64::from(f.width))
                .bind(i64::from(f.height))
                .bind(f.has_depth)
                .bind(f.outputs.pose.as_ref().map(super::to_json).transpose()?)
                .bind(f.outputs.tracking_state.map(|t| t.as_str()))
                .bind(f.gps.map(|g| g.lat))
                .bind(f.gps.map(|g| g.lon))
                .bind(f.gps.map(|g| g.alt))
                .execute(&mut *tx)
                .await?
                .rows_affected();
                if inserted == 0 {
                    outcomes.push(CommitOutcome::Duplicate);
                    continue;
                }
                for (kind, blob) in [("color", &f.color), ("depth", &f.depth)] {
                    if let Some(blob) = blob {
                        sqlx::query(
                            "INSERT INTO frame_blobs (session_id, seq, kind, mime, data) \
                             VALUES ($1, $2, $3, $4, $5)",
                        )
                        .bind(&f.session_id)
                        .bind(seq)
                        .bind(kind)
                        .bind(&blob.mime)
                        .bind(&blob.data)
                        .execute(&mut *tx)
                        .await?;
                    }
                }
                insert_outputs!(tx, f, seq);
                *stored.entry(f.session_id.as_str()).or_default() += 1;
                outcomes.push(CommitOutcome::Inserted);
            }
            for (session_id, n) in &stored {
                sqlx::query("UPDATE sessions SET frames_stored = frames_stored + $1 WHERE id = $2")
                    .bind(*n)
                    .bind(*session_id)
                    .execute(&mut *tx)
                    .await?;
            }
            tx.commit().await?;
        });
        Ok(outcomes)
    }

    /// Whether the frame `seq` of the session is stored.
    pub async fn frame_exists(&self, session_id: &str, seq: u64) -> crate::Result<bool> {
        let seq = to_i64(seq, "seq")?;
        Ok(on_pool!(self, |pool| {
            sqlx::query_scalar(
                "SELECT EXISTS (SELECT 1 FROM frames WHERE session_id = $1 AND seq = $2)",
            )
            .bind(session_id)
            .bind(seq)
            .fetch_one(pool)
            .await?
        }))
    }

    /// The highest stored seq of the session, None when it has no frames.
    pub async fn max_stored_seq(&self, session_id: &str) -> crate::Result<Option<u64>> {
        let max: Option<i64> = on_pool!(self, |pool| {
            sqlx::query_scalar("SELECT MAX(seq) FROM frames WHERE session_id = $1")
                .bind(session_id)
                .fetch_one(pool)
                .await?
        });
        max.map(|m| to_u64(m, "seq")).transpose()
    }

    /// Frame metadata in seq order within the inclusive range, at most `q.limit` rows.
    pub async fn list_frames(
        &self,
        session_id: &str,
        q: &FrameQuery,
    ) -> crate::Result<Vec<FrameMeta>> {
        let (from, to) = seq_range(q)?;
        let rows: Vec<FrameRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT f.seq, f.timestamp_ns, f.received_at, f.width, f.height, f.has_depth, \
                 EXISTS (SELECT 1 FROM frame_blobs b WHERE b.session_id = f.session_id \
                   AND b.seq = f.seq AND b.kind = 'color') AS has_color_blob, \
                 EXISTS (SELECT 1 FROM frame_blobs b WHERE b.session_id = f.session_id \
                   AND b.seq = f.seq AND b.kind = 'depth') AS has_depth_blob, \
                 f.pose, f.tracking_state, f.stages, f.gps_lat, f.gps_lon, f.gps_alt \
                 FROM frames f WHERE f.session_id = $1 AND f.seq >= $2 AND f.seq <= $3 \
                 ORDER BY f.seq LIMIT $4",
            )
            .bind(session_id)
            .bind(from)
            .bind(to)
            .bind(i64::from(q.limit))
            .fetch_all(pool)
            .await?
        });
        rows.into_iter().map(FrameRow::into_meta).collect()
    }

    /// The frames of a session that carried a GNSS fix, in seq order: (seq, received_at, fix).
    pub async fn gps_path(
        &self,
        session_id: &str,
    ) -> crate::Result<Vec<(u64, chrono::DateTime<chrono::Utc>, gs_core::GeoFix)>> {
        let rows: Vec<(i64, chrono::DateTime<chrono::Utc>, f64, f64, f64)> =
            on_pool!(self, |pool| {
                sqlx::query_as(
                    "SELECT seq, received_at, gps_lat, gps_lon, gps_alt FROM frames \
                 WHERE session_id = $1 AND gps_lat IS NOT NULL ORDER BY seq",
                )
                .bind(session_id)
                .fetch_all(pool)
                .await?
            });
        rows.into_iter()
            .map(|(seq, at, lat, lon, alt)| {
                let fix = gs_core::GeoFix::new(lat, lon, alt)
                    .map_err(|e| crate::Error::Internal(format!("stored fix of seq {seq}: {e}")))?;
                Ok((to_u64(seq, "seq")?, at, fix))
            })
            .collect()
    }

    /// A stored frame image: `kind` is "color" or "depth".
    pub async fn get_frame_blob(
        &self,
        session_id: &str,
        seq: u64,
        kind: &str,
    ) -> crate::Result<Option<Blob>> {
        let seq = to_i64(seq, "seq")?;
        let row: Option<(String, Vec<u8>)> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT mime, data FROM frame_blobs WHERE session_id = $1 AND seq = $2 AND kind = $3",
            )
            .bind(session_id)
            .bind(seq)
            .bind(kind)
            .fetch_optional(pool)
            .await?
        });
        Ok(row.map(|(mime, data)| Blob { mime, data }))
    }
}

/// The inclusive i64 seq bounds of a query (open ends become the full range).
pub(crate) fn seq_range(q: &FrameQuery) -> crate::Result<(i64, i64)> {
    let from = q
        .from_seq
        .map(|s| to_i64(s, "from_seq"))
        .transpose()?
        .unwrap_or(0);
    let to = q
        .to_seq
        .map(|s| to_i64(s, "to_seq"))
        .transpose()?
        .unwrap_or(i64::MAX);
    Ok((from, to))
}
