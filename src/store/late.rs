//! Late stage outputs: what the stages deliver after a session's last frame (the SLAM
//! backend's last edges and map version, tracks ended at close), stored against a frame that
//! is already stored.

use super::outputs::insert_outputs;
use super::BeginWrite;
use super::{on_pool, to_i64, FrameRecord, StageOutputs, Store};
use chrono::{DateTime, Utc};

/// Why `outputs` cannot be stored late: the fields that only make sense with their own frame.
fn frame_only_fields(o: &StageOutputs) -> Option<&'static str> {
    if !o.detections.is_empty() {
        Some("detections")
    } else if o.keyframe.is_some() {
        Some("a keyframe")
    } else if o.pose.is_some() || o.tracking_state.is_some() || o.slam.reference.is_some() {
        Some("a frame pose")
    } else {
        None
    }
}

impl Store {
    /// ONE transaction: stores late outputs (edges, map update, track upserts and states)
    /// attached to the already stored frame `seq` of the session; the frame's own row and
    /// outputs are not touched. A map version gets `at` as its time. Refuses outputs that
    /// belong to a frame of their own (detections, keyframe, pose) and a frame that is not
    /// stored; nothing is written then.
    pub async fn commit_late_outputs(
        &self,
        session_id: &str,
        seq: u64,
        at: DateTime<Utc>,
        outputs: &StageOutputs,
    ) -> crate::Result<()> {
        if let Some(what) = frame_only_fields(outputs) {
            return Err(crate::Error::InvalidArgument(format!(
                "late outputs cannot carry {what}"
            )));
        }
        if *outputs == StageOutputs::default() {
            return Ok(());
        }
        let seq_i = to_i64(seq, "seq")?;
        // `insert_outputs` reads the outputs, the session and the time from a frame record.
        let rec = FrameRecord::outputs_only(session_id, seq, at, outputs.clone());
        on_pool!(self, |pool| {
            let mut tx = pool.begin_write().await?;
            let exists: bool = sqlx::query_scalar(
                "SELECT EXISTS (SELECT 1 FROM frames WHERE session_id = $1 AND seq = $2)",
            )
            .bind(session_id)
            .bind(seq_i)
            .fetch_one(&mut *tx)
            .await?;
            if !exists {
                return Err(crate::Error::NotFound(format!(
                    "frame {seq} of session {session_id} is not stored"
                )));
            }
            insert_outputs!(tx, &rec, seq_i);
            tx.commit().await?;
        });
        Ok(())
    }
}
