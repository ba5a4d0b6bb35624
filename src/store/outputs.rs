//! Stage outputs: written inside the frame commit, read back for the REST API and the stages.

use super::frames::seq_range;
use super::rows::{DetectionRow, EdgeRow, KeyframeMetaRow, KeyframeRow, TrackRow, TrackStateRow};
use super::{
    on_pool, to_i64, EdgeRecord, FrameQuery, KeyframeMeta, KeyframeRecord, Store, StoredDetection,
    StoredTrackState, TrackKind, TrackUpsert,
};

/// Inserts `$f.outputs` of the frame `$seq` (already converted to i64) inside the open
/// transaction `$tx`; expanded once per backend by `commit_frames`.
macro_rules! insert_outputs {
    ($tx:ident, $f:expr, $seq:expr) => {{
        let f: &$crate::store::FrameRecord = $f;
        let seq: i64 = $seq;
        let out = &f.outputs;
        for d in &out.detections {
            sqlx::query(
                "INSERT INTO detections (session_id, seq, kind, source, bbox_x, bbox_y, bbox_w, \
                 bbox_h, position, confidence, attrs) \
                 VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11)",
            )
            .bind(&f.session_id)
            .bind(seq)
            .bind(d.kind.as_str())
            .bind(&d.source)
            .bind(d.bbox.map(|b| b.x))
            .bind(d.bbox.map(|b| b.y))
            .bind(d.bbox.map(|b| b.w))
            .bind(d.bbox.map(|b| b.h))
            .bind(
                d.position
                    .as_ref()
                    .map($crate::store::to_json)
                    .transpose()?,
            )
            .bind(d.confidence)
            .bind($crate::store::to_json(&d.attrs)?)
            .execute(&mut *$tx)
            .await?;
        }
        for t in &out.tracks {
            // first_seq keeps the value of the first insert: a track's birth does not move.
            sqlx::query(
                "INSERT INTO tracks (session_id, kind, track_id, status, first_seq, last_seq, \
                 length) VALUES ($1, $2, $3, $4, $5, $6, $7) \
                 ON CONFLICT (session_id, kind, track_id) DO UPDATE SET status = excluded.status, \
                 last_seq = excluded.last_seq, length = excluded.length",
            )
            .bind(&f.session_id)
            .bind(t.kind.as_str())
            .bind($crate::store::to_i64(t.track_id, "track_id")?)
            .bind(t.status.as_str())
            .bind($crate::store::to_i64(t.first_seq, "first_seq")?)
            .bind($crate::store::to_i64(t.last_seq, "last_seq")?)
            .bind($crate::store::to_i64(t.length, "length")?)
            .execute(&mut *$tx)
            .await?;
        }
        for s in &out.track_states {
            // A back-filled state belongs to an earlier, already stored frame and replaces
            // what was stored for it then (e.g. a prediction that re-detection confirmed).
            let state_seq = match s.backfill_seq {
                Some(earlier) => $crate::store::to_i64(earlier, "backfill_seq")?,
                None => seq,
            };
            sqlx::query(
                "INSERT INTO track_states (session_id, seq, kind, track_id, bbox_x, bbox_y, \
                 bbox_w, bbox_h, velocity, head, head_map, state, predicted, keypoints, \
                 posture, head_pose) \
                 VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15, \
                 $16) \
                 ON CONFLICT (session_id, kind, track_id, seq) DO UPDATE SET \
                 bbox_x = excluded.bbox_x, bbox_y = excluded.bbox_y, bbox_w = excluded.bbox_w, \
                 bbox_h = excluded.bbox_h, velocity = excluded.velocity, head = excluded.head, \
                 head_map = excluded.head_map, state = excluded.state, \
                 predicted = excluded.predicted, keypoints = excluded.keypoints, \
                 posture = excluded.posture, head_pose = excluded.head_pose",
            )
            .bind(&f.session_id)
            .bind(state_seq)
            .bind(s.kind.as_str())
            .bind($crate::store::to_i64(s.track_id, "track_id")?)
            .bind(s.bbox.map(|b| b.x))
            .bind(s.bbox.map(|b| b.y))
            .bind(s.bbox.map(|b| b.w))
            .bind(s.bbox.map(|b| b.h))
            .bind($crate::store::to_json(&s.velocity)?)
            .bind(s.head.as_ref().map($crate::store::to_json).transpose()?)
            .bind(
                s.head_map
                    .as_ref()
                    .map($crate::store::to_json)
                    .transpose()?,
            )
            .bind(s.state.as_str())
            .bind(s.predicted)
            .bind(
                s.keypoints
                    .as_ref()
                    .map($crate::store::to_json)
                    .transpose()?,
            )
            .bind(s.posture.map(|p| p.as_str()))
            .bind(
                s.head_pose
                    .as_ref()
                    .map($crate::store::to_json)
                    .transpose()?,
            )
            .execute(&mut *$tx)
            .await?;
        }
        if let Some(k) = &out.keyframe {
            sqlx::query(
                "INSERT INTO keyframes (session_id, kf_id, seq, pose, color_jpeg, depth_png, \
                 features) VALUES ($1, $2, $3, $4, $5, $6, $7)",
            )
            .bind(&f.session_id)
            .bind($crate::store::to_i64(k.kf_id, "kf_id")?)
            .bind(seq)
            .bind($crate::store::to_json(&k.pose)?)
            .bind(&k.color_jpeg)
            .bind(&k.depth_png)
            .bind(&k.features)
            .execute(&mut *$tx)
            .await?;
        }
        for e in &out.edges {
            sqlx::query(
                "INSERT INTO pose_graph_edges (session_id, seq, from_kf, to_kf, kind, relative, \
                 information) VALUES ($1, $2, $3, $4, $5, $6, $7)",
            )
            .bind(&f.session_id)
            .bind(seq)
            .bind($crate::store::to_i64(e.from_kf, "from_kf")?)
            .bind($crate::store::to_i64(e.to_kf, "to_kf")?)
            .bind(e.kind.as_str())
            .bind($crate::store::to_json(&e.relative)?)
            .bind($crate::store::to_json(&e.information)?)
            .execute(&mut *$tx)
            .await?;
        }
        $crate::store::slam::insert_slam_outputs!($tx, f, seq);
    }};
}
pub(crate) use insert_outputs;

impl Store {
    /// Detections of the frames in the query's seq range, at most `q.limit`, in seq order.
    pub async fn list_detections(
        &self,
        session_id: &str,
        q: &FrameQuery,
    ) -> crate::Result<Vec<StoredDetection>> {
        let (from, to) = seq_range(q)?;
        let rows: Vec<DetectionRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT seq, kind, source, bbox_x, bbox_y, bbox_w, bbox_h, position, confidence, \
                 attrs FROM detections WHERE session_id = $1 AND seq >= $2 AND seq <= $3 \
                 ORDER BY seq, id LIMIT $4",
            )
            .bind(session_id)
            .bind(from)
            .bind(to)
            .bind(i64::from(q.limit))
            .fetch_all(pool)
            .await?
        });
        rows.into_iter().map(DetectionRow::into_record).collect()
    }

    /// Every track summary of the session, by kind then id.
    pub async fn list_tracks(&self, session_id: &str) -> crate::Result<Vec<TrackUpsert>> {
        let rows: Vec<TrackRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT track_id, kind, status, first_seq, last_seq, length FROM tracks \
                 WHERE session_id = $1 ORDER BY kind, track_id",
            )
            .bind(session_id)
            .fetch_all(pool)
            .await?
        });
        rows.into_iter().map(TrackRow::into_record).collect()
    }

    /// The states of one track in seq order.
    pub async fn list_track_states(
        &self,
        session_id: &str,
        kind: TrackKind,
        track_id: u64,
    ) -> crate::Result<Vec<StoredTrackState>> {
        let track_id = to_i64(track_id, "track_id")?;
        let rows: Vec<TrackStateRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT seq, track_id, kind, bbox_x, bbox_y, bbox_w, bbox_h, velocity, head, \
                 head_map, state, predicted, keypoints, posture, head_pose FROM track_states \
                 WHERE session_id = $1 AND kind = $2 AND track_id = $3 ORDER BY seq",
            )
            .bind(session_id)
            .bind(kind.as_str())
            .bind(track_id)
            .fetch_all(pool)
            .await?
        });
        rows.into_iter().map(TrackStateRow::into_record).collect()
    }

    /// The session's keyframes without images, by id.
    pub async fn list_keyframes(&self, session_id: &str) -> crate::Result<Vec<KeyframeMeta>> {
        let rows: Vec<KeyframeMetaRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT kf_id, seq, map_version, pose FROM keyframes WHERE session_id = $1 \
                 ORDER BY kf_id",
            )
            .bind(session_id)
            .fetch_all(pool)
            .await?
        });
        rows.into_iter().map(KeyframeMetaRow::into_meta).collect()
    }

    /// One keyframe with its images, None when unknown.
    pub async fn get_keyframe(
        &self,
        session_id: &str,
        kf_id: u64,
    ) -> crate::Result<Option<KeyframeRecord>> {
        let kf_id = to_i64(kf_id, "kf_id")?;
        let row: Option<KeyframeRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT kf_id, pose, color_jpeg, depth_png, features FROM keyframes \
                 WHERE session_id = $1 AND kf_id = $2",
            )
            .bind(session_id)
            .bind(kf_id)
            .fetch_optional(pool)
            .await?
        });
        row.map(KeyframeRow::into_record).transpose()
    }

    /// The session's pose-graph edges in insertion order.
    pub async fn list_edges(&self, session_id: &str) -> crate::Result<Vec<EdgeRecord>> {
        let rows: Vec<EdgeRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT from_kf, to_kf, kind, relative, information FROM pose_graph_edges \
                 WHERE session_id = $1 ORDER BY id",
            )
            .bind(session_id)
            .fetch_all(pool)
            .await?
        });
        rows.into_iter().map(EdgeRow::into_record).collect()
    }
}
