//! Track queries for the operator API: every state of one kind in a session (tracks.csv), and
//! each person's latest skeleton.

use super::rows::TrackStateRow;
use super::{on_pool, Store, StoredTrackState, TrackKind};

impl Store {
    /// Every stored state of the session's tracks of `kind`, by seq then track id.
    pub async fn list_session_track_states(
        &self,
        session_id: &str,
        kind: TrackKind,
    ) -> crate::Result<Vec<StoredTrackState>> {
        let rows: Vec<TrackStateRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT seq, track_id, kind, bbox_x, bbox_y, bbox_w, bbox_h, velocity, head, \
                 head_map, state, predicted, keypoints, posture, head_pose FROM track_states \
                 WHERE session_id = $1 AND kind = $2 ORDER BY seq, track_id",
            )
            .bind(session_id)
            .bind(kind.as_str())
            .fetch_all(pool)
            .await?
        });
        rows.into_iter().map(TrackStateRow::into_record).collect()
    }

    /// Each track's latest state with a skeleton, by track id (tracks never estimated are
    /// absent).
    pub async fn latest_skeletons(&self, session_id: &str) -> crate::Result<Vec<StoredTrackState>> {
        let rows: Vec<TrackStateRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT seq, track_id, kind, bbox_x, bbox_y, bbox_w, bbox_h, velocity, head, \
                 head_map, state, predicted, keypoints, posture, head_pose FROM track_states t \
                 WHERE session_id = $1 AND keypoints IS NOT NULL AND seq = \
                 (SELECT MAX(seq) FROM track_states u WHERE u.session_id = t.session_id \
                 AND u.kind = t.kind AND u.track_id = t.track_id AND u.keypoints IS NOT NULL) \
                 ORDER BY kind, track_id",
            )
            .bind(session_id)
            .fetch_all(pool)
            .await?
        });
        rows.into_iter().map(TrackStateRow::into_record).collect()
    }
}
