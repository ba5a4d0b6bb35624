//! Background jobs over a session (re-optimise, rebuild map): the jobs table.

use super::{from_json, on_pool, to_json, JobKind, JobStatus, Store};
use chrono::{DateTime, Utc};
use serde::Serialize;
use utoipa::ToSchema;

/// A background job over a session.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct JobRecord {
    /// Job id (uuid text).
    pub id: String,
    /// The session it works on.
    pub session_id: String,
    /// What it does.
    pub kind: JobKind,
    /// Life-cycle state.
    pub status: JobStatus,
    /// What a finished job made.
    #[schema(value_type = Option<Object>)]
    pub result: Option<serde_json::Value>,
    /// Why a failed job failed.
    pub error: Option<String>,
    /// When it was accepted.
    pub created_at: DateTime<Utc>,
    /// When its status last changed.
    pub updated_at: DateTime<Utc>,
}

#[derive(sqlx::FromRow)]
struct JobRow {
    id: String,
    session_id: Option<String>,
    kind: String,
    status: String,
    result: Option<String>,
    created_at: DateTime<Utc>,
    updated_at: DateTime<Utc>,
}

/// The stored result column: a failed job keeps `{"error": why}`.
const ERROR_KEY: &str = "error";

impl JobRow {
    fn into_record(self) -> crate::Result<JobRecord> {
        let status = JobStatus::parse(&self.status)?;
        let stored: Option<serde_json::Value> = self
            .result
            .as_deref()
            .map(|r| from_json(r, "job result"))
            .transpose()?;
        let (result, error) = match (status, stored) {
            (JobStatus::Failed, Some(v)) => (
                None,
                Some(
                    v.get(ERROR_KEY)
                        .and_then(|e| e.as_str())
                        .unwrap_or("")
                        .to_owned(),
                ),
            ),
            (_, v) => (v, None),
        };
        Ok(JobRecord {
            id: self.id,
            session_id: self.session_id.unwrap_or_default(),
            kind: JobKind::parse(&self.kind)?,
            status,
            result,
            error,
            created_at: self.created_at,
            updated_at: self.updated_at,
        })
    }
}

impl Store {
    /// Stores a new job (its status as given, normally queued).
    pub async fn create_job(&self, job: &JobRecord) -> crate::Result<()> {
        let payload = to_json(&serde_json::json!({ "kind": job.kind }))?;
        on_pool!(self, |pool| {
            sqlx::query(
                "INSERT INTO jobs (id, session_id, kind, status, payload, result, created_at, \
                 updated_at) VALUES ($1, $2, $3, $4, $5, NULL, $6, $7)",
            )
            .bind(&job.id)
            .bind(&job.session_id)
            .bind(job.kind.as_str())
            .bind(job.status.as_str())
            .bind(&payload)
            .bind(job.created_at)
            .bind(job.updated_at)
            .execute(pool)
            .await?;
        });
        Ok(())
    }

    /// One job, None when unknown.
    pub async fn get_job(&self, id: &str) -> crate::Result<Option<JobRecord>> {
        let row: Option<JobRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT id, session_id, kind, status, result, created_at, updated_at FROM jobs \
                 WHERE id = $1",
            )
            .bind(id)
            .fetch_optional(pool)
            .await?
        });
        row.map(JobRow::into_record).transpose()
    }

    /// Moves a job to `status`; `outcome` is the result (done) or the error (failed).
    pub async fn set_job_status(
        &self,
        id: &str,
        status: JobStatus,
        outcome: Option<Result<serde_json::Value, String>>,
        at: DateTime<Utc>,
    ) -> crate::Result<()> {
        let result = match outcome {
            Some(Ok(v)) => Some(to_json(&v)?),
            Some(Err(e)) => Some(to_json(&serde_json::json!({ ERROR_KEY: e }))?),
            None => None,
        };
        on_pool!(self, |pool| {
            sqlx::query("UPDATE jobs SET status = $1, result = $2, updated_at = $3 WHERE id = $4")
                .bind(status.as_str())
                .bind(&result)
                .bind(at)
                .bind(id)
                .execute(pool)
                .await?;
        });
        Ok(())
    }

    /// Refreshes a running job's heartbeat (its `updated_at`), so no sweep takes it for an
    /// interrupted one; a job that is no longer running is left alone.
    pub async fn touch_job(&self, id: &str, at: DateTime<Utc>) -> crate::Result<()> {
        on_pool!(self, |pool| {
            sqlx::query("UPDATE jobs SET updated_at = $1 WHERE id = $2 AND status = $3")
                .bind(at)
                .bind(id)
                .bind(JobStatus::Running.as_str())
                .execute(pool)
                .await?;
        });
        Ok(())
    }

    /// Marks every job still queued or running whose last change is older than `stale_before`
    /// as failed with `reason` (its process died: jobs run in the process that accepted them);
    /// returns the ids it failed. A job that changed meanwhile is left as it is.
    pub async fn fail_stale_jobs(
        &self,
        stale_before: DateTime<Utc>,
        reason: &str,
        at: DateTime<Utc>,
    ) -> crate::Result<Vec<String>> {
        let (queued, running) = (JobStatus::Queued.as_str(), JobStatus::Running.as_str());
        // Compared here, not in SQL: SQLite keeps times as text of varying precision.
        let open: Vec<(String, DateTime<Utc>)> = on_pool!(self, |pool| {
            sqlx::query_as("SELECT id, updated_at FROM jobs WHERE status IN ($1, $2)")
                .bind(queued)
                .bind(running)
                .fetch_all(pool)
                .await?
        });
        let result = to_json(&serde_json::json!({ ERROR_KEY: reason }))?;
        let mut failed = Vec::new();
        for (id, updated) in open.into_iter().filter(|(_, u)| *u < stale_before) {
            let n = on_pool!(self, |pool| {
                sqlx::query(
                    "UPDATE jobs SET status = $1, result = $2, updated_at = $3 WHERE id = $4 \
                     AND status IN ($5, $6) AND updated_at = $7",
                )
                .bind(JobStatus::Failed.as_str())
                .bind(&result)
                .bind(at)
                .bind(&id)
                .bind(queued)
                .bind(running)
                .bind(updated)
                .execute(pool)
                .await?
                .rows_affected()
            });
            if n > 0 {
                failed.push(id);
            }
        }
        Ok(failed)
    }
}
