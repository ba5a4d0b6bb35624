//! A SLAM session resumed after the service died (real binary, SIGKILL): SLAM starts a fresh
//! map, and the trajectory says where (its `restarts` seam) instead of hiding it.

use crate::e2e_support::*;
use groundstation::ingest::synth::encode_rgbd;
use groundstation::proto::{self, AckStatus};
use gs_sim::{SimConfig, Simulator};

/// Frames streamed before the kill, and after it.
const BEFORE: usize = 12;
const AFTER: usize = 12;
/// Half resolution keeps the debug-build stage fast.
const SCALE: f64 = 0.5;
/// Session queue that holds every streamed frame.
const QUEUE_LEN: &str = "64";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_resumed_slam_session_reports_its_fresh_map() {
    let sim = Simulator::new(SimConfig::loop_flight().scaled(SCALE)).expect("sim");
    let frames: Vec<proto::Frame> = (0..BEFORE + AFTER)
        .map(|i| {
            let mut f = sim.render(i).expect("render").frame;
            f.seq = i as u64 + 1;
            encode_rgbd(&f)
        })
        .collect();
    let env = [("GS_QUEUE_LEN", QUEUE_LEN)];
    for db in databases("e2e_slam_restart").await {
        let srv = Server::start(&db.url, &env);
        let mut c = srv.client().await;
        let id = open_sim(&mut c, sim.config(), proto::Pipeline::Slam).await;
        let batch = for_session(&frames[..BEFORE], &id);
        let acks = stream(&mut c, batch).await.expect("stream");
        assert!(statuses(&acks).iter().all(|s| *s == AckStatus::AckStored));
        // SLAM runs after the acks: the kill below comes once it has tracked every frame.
        wait_processed(&srv, &id, "slam", BEFORE as u64).await;
        let made = srv
            .get_json(&format!("/api/v1/sessions/{id}/keyframes"))
            .await["keyframes"]
            .as_array()
            .expect("keyframes")
            .len() as u64;
        assert!(made >= 1);
        let traj = srv
            .get_json(&format!("/api/v1/sessions/{id}/trajectory"))
            .await;
        assert_eq!(traj["restarts"], serde_json::json!([]), "{}", db.backend);
        srv.kill();

        // The drone reconnects to the new process and goes on with its session.
        let srv = Server::start(&db.url, &env);
        let mut c = srv.client().await;
        let batch = for_session(&frames[BEFORE..], &id);
        let acks = stream(&mut c, batch).await.expect("stream");
        assert!(statuses(&acks).iter().all(|s| *s == AckStatus::AckStored));
        wait_processed(&srv, &id, "slam", (BEFORE + AFTER) as u64).await;
        let traj = srv
            .get_json(&format!("/api/v1/sessions/{id}/trajectory"))
            .await;
        let restarts = traj["restarts"].as_array().expect("restarts");
        assert_eq!(restarts.len(), 1, "{}: {traj}", db.backend);
        assert_eq!(restarts[0]["after_seq"].as_u64(), Some(BEFORE as u64));
        assert_eq!(restarts[0]["keyframes_before"].as_u64(), Some(made));
        let poses = traj["poses"].as_array().expect("poses");
        assert_eq!(poses.len(), BEFORE + AFTER);
        assert_eq!(poses[BEFORE]["tracking_state"], "initializing");
    }
}
