//! Jobs left queued or running by a process that died: the service started again on the same
//! database (real binary, SQLite and PostgreSQL) reports them failed with the reason, while a
//! job whose heartbeat is fresh (another live instance's) stays running.

use crate::e2e_support;

use chrono::{Duration, Utc};
use groundstation::pipeline::PipelineKind;
use groundstation::service::job_recovery::INTERRUPTED_REASON;
use groundstation::store::{JobKind, JobRecord, JobStatus, NewSession, Store};

/// How long ago the dead process last touched its jobs (far beyond the staleness window).
const DEAD_FOR_MIN: i64 = 10;

fn job(id: &str, session: &str, status: JobStatus, age: Duration) -> JobRecord {
    let at = Utc::now() - age;
    JobRecord {
        id: id.into(),
        session_id: session.into(),
        kind: JobKind::Reoptimize,
        status,
        result: None,
        error: None,
        created_at: at,
        updated_at: at,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn jobs_of_a_dead_process_are_failed_at_start_up() {
    for db in e2e_support::databases("job_recovery").await {
        let store = Store::connect(&db.url).await.expect("store");
        let session = "s-jobs";
        store
            .create_session(&NewSession {
                id: session.into(),
                drone_id: "d".into(),
                intrinsics: gs_core::Intrinsics::kinect(),
                depth_scale: 5000.0,
                frame_rate: 30.0,
                pipelines: vec![PipelineKind::Slam],
                store_frames: false,
                detector_2d: None,
                wait_for_perception: false,
                gps_sigma_m: None,
                mavlink_system_id: None,
                camera_pitch_deg: None,
                started_at: Utc::now(),
            })
            .await
            .expect("session");
        let dead = Duration::minutes(DEAD_FOR_MIN);
        for j in [
            job("j-running", session, JobStatus::Running, dead),
            job("j-queued", session, JobStatus::Queued, dead),
            job("j-done", session, JobStatus::Done, dead),
            job("j-alive", session, JobStatus::Running, Duration::zero()),
        ] {
            store.create_job(&j).await.expect("job");
        }
        store.close().await;

        let server = e2e_support::Server::start(&db.url, &[]);
        for id in ["j-running", "j-queued"] {
            let j = server.get_json(&format!("/api/v1/jobs/{id}")).await;
            assert_eq!(j["status"], "failed", "{}: {j}", db.backend);
            assert_eq!(j["error"], INTERRUPTED_REASON, "{}: {j}", db.backend);
        }
        let done = server.get_json("/api/v1/jobs/j-done").await;
        assert_eq!(done["status"], "done", "{}: {done}", db.backend);
        let alive = server.get_json("/api/v1/jobs/j-alive").await;
        assert_eq!(
            alive["status"], "running",
            "{}: a job with a fresh heartbeat is not taken for a dead one: {alive}",
            db.backend
        );
        server.terminate();
    }
}
