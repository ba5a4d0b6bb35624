//! SLAM jobs: `POST /api/v1/sessions/{id}/jobs` re-optimises a session's pose graph over its
//! stored edges (a new map version) or rebuilds its map products; `GET /api/v1/jobs/{id}`
//! reports them. Jobs go through the service's bounded runner (`service::jobs`: a few at a
//! time, the others `queued`; one per session; no reoptimize while the session's live SLAM
//! backend runs); the CPU work runs on a blocking thread; a running job beats a heartbeat, so a
//! restarted service marks a dead process's job failed (`service::job_recovery`).

use super::slam::{cache_products, make_products, require_session};
use super::slam_map::reoptimise;
use super::{ApiState, ErrorBody};
use crate::pipeline::map_events::{publish_map, SOURCE_JOB};
use crate::service::job_recovery::JOB_HEARTBEAT;
use crate::store::{JobKind, JobRecord, JobStatus};
use axum::body::Bytes;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::Json;
use serde::Deserialize;
use serde_json::{json, Value};
use utoipa::ToSchema;

/// The body of a job request.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct JobRequest {
    /// "reoptimize" or "rebuild_map".
    pub kind: JobKind,
}

/// Starts a job over the session; answers at once with the queued job.
#[utoipa::path(
    post,
    path = "/api/v1/sessions/{id}/jobs",
    tag = "slam",
    params(("id" = String, Path, description = "Session id")),
    request_body = JobRequest,
    responses(
        (status = 202, description = "The job, queued; poll GET /api/v1/jobs/{id}", body = JobRecord),
        (status = 400, description = "Malformed body or unknown kind", body = ErrorBody),
        (status = 404, description = "Unknown session", body = ErrorBody),
        (status = 409, description = "A job of this session is queued or running, or a reoptimize while the session streams (its live SLAM backend writes the map)", body = ErrorBody),
        (status = 503, description = "The service is shutting down", body = ErrorBody),
    )
)]
pub async fn create_job(
    State(state): State<ApiState>,
    Path(id): Path<String>,
    body: Bytes,
) -> crate::Result<(StatusCode, Json<JobRecord>)> {
    let req: JobRequest = serde_json::from_slice(&body)
        .map_err(|e| crate::Error::InvalidArgument(format!("body: {e}")))?;
    require_session(&state, &id).await?;
    // A re-optimisation writes a new map version over the stored graph: not while the live
    // backend writes its own; a rebuild reads a snapshot of the latest version.
    let rewrites_map = req.kind == JobKind::Reoptimize;
    state.jobs.check(&id, rewrites_map)?;
    let now = chrono::Utc::now();
    let job = JobRecord {
        id: uuid::Uuid::new_v4().to_string(),
        session_id: id,
        kind: req.kind,
        status: JobStatus::Queued,
        result: None,
        error: None,
        created_at: now,
        updated_at: now,
    };
    state.store.create_job(&job).await?;
    let work = run(
        state.clone(),
        job.id.clone(),
        job.session_id.clone(),
        req.kind,
    );
    if let Err(e) = state
        .jobs
        .submit(&job.session_id, &job.id, rewrites_map, work)
    {
        // Another request got in between the check and here: the stored job never runs.
        let r = Err(e.to_string());
        state
            .store
            .set_job_status(&job.id, JobStatus::Failed, Some(r), chrono::Utc::now())
            .await?;
        return Err(e);
    }
    Ok((StatusCode::ACCEPTED, Json(job)))
}

/// One job's status and result.
#[utoipa::path(
    get,
    path = "/api/v1/jobs/{id}",
    tag = "slam",
    params(("id" = String, Path, description = "Job id")),
    responses(
        (status = 200, description = "The job", body = JobRecord),
        (status = 404, description = "Unknown job", body = ErrorBody),
    )
)]
pub async fn get_job(
    State(state): State<ApiState>,
    Path(id): Path<String>,
) -> crate::Result<Json<JobRecord>> {
    state
        .store
        .get_job(&id)
        .await?
        .map(Json)
        .ok_or_else(|| crate::Error::NotFound(format!("job {id}")))
}

async fn run(state: ApiState, job: String, session: String, kind: JobKind) {
    let now = chrono::Utc::now;
    if let Err(e) = state
        .store
        .set_job_status(&job, JobStatus::Running, None, now())
        .await
    {
        tracing::error!(%job, "job status: {e}");
        return;
    }
    let work = async {
        match kind {
            JobKind::Reoptimize => run_reoptimize(&state, &session).await,
            JobKind::RebuildMap => run_rebuild(&state, &session).await,
        }
    };
    tokio::pin!(work);
    let mut beat = tokio::time::interval(JOB_HEARTBEAT);
    // The first tick is immediate; the status change above was the first beat.
    beat.tick().await;
    let out = loop {
        tokio::select! {
            out = &mut work => break out,
            _ = beat.tick() => {
                if let Err(e) = state.store.touch_job(&job, now()).await {
                    tracing::warn!(%job, "job heartbeat: {e}");
                }
            }
        }
    };
    let (status, outcome) = match out {
        Ok(v) => (JobStatus::Done, Ok(v)),
        Err(e) => {
            tracing::warn!(%job, %session, "job {} failed: {e}", kind.as_str());
            (JobStatus::Failed, Err(e.to_string()))
        }
    };
    if let Err(e) = state
        .store
        .set_job_status(&job, status, Some(outcome), now())
        .await
    {
        tracing::error!(%job, "job status: {e}");
    }
}

async fn run_reoptimize(state: &ApiState, session: &str) -> crate::Result<Value> {
    let kfs = state.store.latest_keyframes(session).await?;
    let edges = state.store.list_edges(session).await?;
    let (n_kf, n_edges) = (kfs.len(), edges.len());
    let r = tokio::task::spawn_blocking(move || reoptimise(&kfs, &edges))
        .await
        .map_err(|e| crate::Error::Internal(format!("optimiser task: {e}")))??;
    let version = state
        .store
        .insert_map_version(session, &r.moved, chrono::Utc::now())
        .await?;
    publish_map(&state.events, &state.store, session, SOURCE_JOB).await;
    Ok(json!({
        "map_version": version,
        "keyframes": n_kf,
        "edges": n_edges,
        "moved": r.moved.len(),
        "initial_cost": r.report.initial_cost,
        "final_cost": r.report.final_cost,
        "iterations": r.report.iterations,
    }))
}

async fn run_rebuild(state: &ApiState, session: &str) -> crate::Result<Value> {
    let rec = require_session(state, session).await?;
    let (version, p) = make_products(state, &rec).await?;
    cache_products(state, session, version, &p).await?;
    Ok(json!({
        "map_version": version,
        "points": p.points,
        "occupancy": {
            "width": p.grid.0,
            "height": p.grid.1,
            "error": p.occupancy.as_ref().err(),
        },
    }))
}
