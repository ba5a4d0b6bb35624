//! Stage results on the committed stream: each stage's outputs stored with the frame they
//! belong to after that frame was committed, and per stage the frames processed, skipped and
//! the reason it was turned off.

use super::outputs::insert_outputs;
use super::BeginWrite;
use super::{on_pool, to_i64, to_u64, FrameRecord, StageOutputs, Store};
use chrono::{DateTime, Utc};
use serde::Serialize;
use std::collections::BTreeMap;
use utoipa::ToSchema;

/// One stage's outputs for one stored frame, held in the record form `insert_outputs` reads
/// (built once: the outputs may carry a keyframe's images).
#[derive(Debug, Clone)]
pub struct StageCommit {
    /// The stage's name ("mtdt2d", "mtdt3d", "slam").
    pub stage: String,
    /// The frame (already stored) with the outputs; `received_at` is when the stage finished
    /// it (a new map version's time); the other frame fields are not written.
    frame: FrameRecord,
}

impl StageCommit {
    /// `outputs` of `stage` for frame `seq` of the session, finished at `at`.
    pub fn new(
        session_id: &str,
        seq: u64,
        stage: &str,
        at: DateTime<Utc>,
        outputs: StageOutputs,
    ) -> Self {
        Self {
            stage: stage.to_owned(),
            frame: FrameRecord::outputs_only(session_id, seq, at, outputs),
        }
    }

    /// The frame the outputs belong to.
    pub fn seq(&self) -> u64 {
        self.frame.seq
    }

    /// What the stage produced.
    pub fn outputs(&self) -> &StageOutputs {
        &self.frame.outputs
    }
}

/// Why a stage of a session was turned off.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StageFailure {
    /// What went wrong (a panic's message or the error that stopped it).
    pub reason: String,
    /// When.
    pub failed_at: DateTime<Utc>,
}

/// What each stage of a session did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StageProgress {
    /// Frames each stage processed.
    pub processed: BTreeMap<String, u64>,
    /// Frames each stage skipped (it was busy with an earlier one).
    pub skipped: BTreeMap<String, u64>,
    /// Stages turned off after a failure.
    pub failed: BTreeMap<String, StageFailure>,
}

/// A `session_stages` row.
#[derive(sqlx::FromRow)]
struct StageRow {
    session_id: String,
    stage: String,
    frames_processed: i64,
    frames_skipped: i64,
    failed_reason: Option<String>,
    failed_at: Option<DateTime<Utc>>,
}

/// Upserts the `session_stages` row of `$session`/`$stage` adding `$processed` and
/// `$skipped`, on the executor `$ex`.
macro_rules! bump_stage {
    ($ex:expr, $session:expr, $stage:expr, $processed:expr, $skipped:expr) => {
        sqlx::query(
            "INSERT INTO session_stages (session_id, stage, frames_processed, frames_skipped) \
             VALUES ($1, $2, $3, $4) ON CONFLICT (session_id, stage) DO UPDATE SET \
             frames_processed = session_stages.frames_processed + excluded.frames_processed, \
             frames_skipped = session_stages.frames_skipped + excluded.frames_skipped",
        )
        .bind($session)
        .bind($stage)
        .bind($processed)
        .bind($skipped)
        .execute($ex)
        .await?
    };
}

impl Store {
    /// ONE transaction: stores each stage's outputs with its (already stored) frame, sets the
    /// frame's pose and tracking state when the stage gave them, marks the frame processed by
    /// that stage and counts it. Nothing is written when any part fails (the caller retries
    /// the commits one by one, so one bad result does not lose the others).
    pub async fn commit_stage_outputs(&self, commits: &[StageCommit]) -> crate::Result<()> {
        if commits.is_empty() {
            return Ok(());
        }
        on_pool!(self, |pool| {
            let mut tx = pool.begin_write().await?;
            for c in commits {
                let f = &c.frame;
                let seq = to_i64(f.seq, "seq")?;
                let pose = f.outputs.pose.as_ref().map(super::to_json).transpose()?;
                let n = sqlx::query(
                    "UPDATE frames SET stages = CASE WHEN stages = '' THEN $1 \
                     ELSE stages || ',' || $1 END, pose = COALESCE($2, pose), \
                     tracking_state = COALESCE($3, tracking_state) \
                     WHERE session_id = $4 AND seq = $5",
                )
                .bind(&c.stage)
                .bind(pose)
                .bind(f.outputs.tracking_state.map(|t| t.as_str()))
                .bind(&f.session_id)
                .bind(seq)
                .execute(&mut *tx)
                .await?
                .rows_affected();
                if n == 0 {
                    return Err(crate::Error::NotFound(format!(
                        "frame {} of session {} is not stored",
                        f.seq, f.session_id
                    )));
                }
                insert_outputs!(tx, f, seq);
                bump_stage!(&mut *tx, &f.session_id, &c.stage, 1i64, 0i64);
            }
            tx.commit().await?;
        });
        Ok(())
    }

    /// Adds frames a stage skipped to the session's counts.
    pub async fn add_stage_skips(
        &self,
        session_id: &str,
        stage: &str,
        n: u64,
    ) -> crate::Result<()> {
        let n = to_i64(n, "skipped")?;
        on_pool!(self, |pool| {
            bump_stage!(pool, session_id, stage, 0i64, n);
        });
        Ok(())
    }

    /// Records that a stage of the session was turned off, and why (the last reason wins).
    pub async fn record_stage_failure(
        &self,
        session_id: &str,
        stage: &str,
        reason: &str,
        at: DateTime<Utc>,
    ) -> crate::Result<()> {
        on_pool!(self, |pool| {
            sqlx::query(
                "INSERT INTO session_stages (session_id, stage, failed_reason, failed_at) \
                 VALUES ($1, $2, $3, $4) ON CONFLICT (session_id, stage) DO UPDATE SET \
                 failed_reason = excluded.failed_reason, failed_at = excluded.failed_at",
            )
            .bind(session_id)
            .bind(stage)
            .bind(reason)
            .bind(at)
            .execute(pool)
            .await?;
        });
        Ok(())
    }

    /// Per-stage progress of one session.
    pub async fn stage_progress(&self, session_id: &str) -> crate::Result<StageProgress> {
        let rows: Vec<StageRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT session_id, stage, frames_processed, frames_skipped, failed_reason, \
                 failed_at FROM session_stages WHERE session_id = $1",
            )
            .bind(session_id)
            .fetch_all(pool)
            .await?
        });
        Ok(group(rows)?.remove(session_id).unwrap_or_default())
    }

    /// Per-stage progress of the sessions on one page of the session list (same order and
    /// paging as `list_sessions`), by session id.
    pub(crate) async fn stage_progress_page(
        &self,
        limit: u32,
        offset: u32,
    ) -> crate::Result<BTreeMap<String, StageProgress>> {
        let rows: Vec<StageRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT session_id, stage, frames_processed, frames_skipped, failed_reason, \
                 failed_at FROM session_stages WHERE session_id IN (SELECT id FROM sessions \
                 ORDER BY started_at DESC, id DESC LIMIT $1 OFFSET $2)",
            )
            .bind(i64::from(limit))
            .bind(i64::from(offset))
            .fetch_all(pool)
            .await?
        });
        group(rows)
    }
}

fn group(rows: Vec<StageRow>) -> crate::Result<BTreeMap<String, StageProgress>> {
    let mut out: BTreeMap<String, StageProgress> = BTreeMap::new();
    for r in rows {
        let p = out.entry(r.session_id).or_default();
        let processed = to_u64(r.frames_processed, "frames_processed")?;
        let skipped = to_u64(r.frames_skipped, "frames_skipped")?;
        if let (Some(reason), Some(failed_at)) = (r.failed_reason, r.failed_at) {
            p.failed
                .insert(r.stage.clone(), StageFailure { reason, failed_at });
        }
        p.processed.insert(r.stage.clone(), processed);
        p.skipped.insert(r.stage, skipped);
    }
    Ok(out)
}
