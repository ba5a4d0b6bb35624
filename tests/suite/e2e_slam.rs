//! End to end over the real binary: an arc of the simulator's loop flight streamed with
//! PIPELINE_SLAM; the acks carry poses, the TUM trajectory fetched over REST is within a few
//! centimetres of the simulator's exact poses (ATE after alignment, gs-eval), and the map,
//! keyframe images and a re-optimisation job are served; /metrics shows the backend's backlog,
//! and SSE subscribers get a "map" event for each stored map version (live and by the job).

use crate::e2e_support::*;
use groundstation::ingest::synth::encode_rgbd;
use groundstation::proto::{self, AckStatus};
use gs_eval::readers::tum::parse_tum;
use gs_eval::readers::StampedPose;
use gs_eval::{evaluate_trajectory, TrajectoryConfig};
use gs_sim::{SimConfig, Simulator};
use reqwest::StatusCode;
use serde_json::Value;
use std::path::Path;
use std::time::{Duration, Instant};

/// Frames streamed (about 1.5 s of flight, an arc of some 35 degrees).
const FRAMES: usize = 48;
/// Half resolution: a debug build tracks it well within the test's time.
const SCALE: f64 = 0.5;
/// ATE bound, metres (the frontend's own error on this arc is about 1 cm).
const MAX_ATE_M: f64 = 0.05;
/// Session queue that holds every streamed frame.
const QUEUE_LEN: &str = "64";
/// How long a closing session may wait for the backend's last keyframes (a debug build).
const FINISH_WAIT_MS: &str = "60000";
/// How long a job may take.
const JOB_WAIT: Duration = Duration::from_secs(120);

/// The frames as the drone sends them and the simulator's exact poses.
fn render() -> (Vec<proto::Frame>, Vec<StampedPose>, SimConfig) {
    let sim = Simulator::new(SimConfig::loop_flight().scaled(SCALE)).expect("sim");
    let (mut frames, mut truth) = (Vec::new(), Vec::new());
    for i in 0..FRAMES {
        let f = sim.render(i).expect("render");
        let mut frame = f.frame;
        frame.seq = i as u64 + 1;
        truth.push(StampedPose {
            timestamp: frame.timestamp_ns as f64 / 1e9,
            pose: f.pose,
        });
        frames.push(encode_rgbd(&frame));
    }
    (frames, truth, sim.config().clone())
}

async fn get(srv: &Server, path: &str) -> reqwest::Response {
    let r = reqwest::get(format!("{}{path}", srv.http))
        .await
        .expect("GET");
    assert_eq!(r.status(), StatusCode::OK, "GET {path}");
    r
}

fn ply_vertices(body: &str) -> usize {
    let end = body.find("end_header").expect("PLY header");
    assert!(body.starts_with("ply\n"));
    body[..end]
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .and_then(|n| n.trim().parse().ok())
        .expect("vertex count")
}

/// The value of the sample of `metric` whose labels are `labels` in Prometheus text.
fn sample(text: &str, metric: &str, labels: &str) -> Option<f64> {
    let key = format!("{metric}{{{labels}}} ");
    text.lines()
        .find_map(|l| l.strip_prefix(key.as_str()))
        .and_then(|v| v.trim().parse().ok())
}

/// /metrics shows the session's SLAM backend backlog and no keyframe lost.
async fn check_backlog_metrics(srv: &Server, id: &str) {
    let text = get(srv, "/metrics").await.text().await.expect("metrics");
    let backlog = sample(
        &text,
        "groundstation_slam_backend_backlog",
        &format!("session=\"{id}\""),
    )
    .unwrap_or_else(|| panic!("no backlog gauge for {id}:\n{text}"));
    // Bounded by the keyframes made so far (the backend may still be mapping the last ones).
    assert!(
        (0.0..=FRAMES as f64).contains(&backlog),
        "backlog {backlog}"
    );
    for reason in ["backend_stopped", "close_timeout"] {
        let lost = sample(
            &text,
            "groundstation_slam_backend_keyframes_lost_total",
            &format!("reason=\"{reason}\""),
        );
        assert_eq!(lost, Some(0.0), "{reason}:\n{text}");
    }
}

async fn ate(srv: &Server, id: &str, truth: &[StampedPose]) -> f64 {
    let text = get(srv, &format!("/api/v1/sessions/{id}/trajectory?format=tum"))
        .await
        .text()
        .await
        .expect("text");
    let est = parse_tum(&text, Path::new("trajectory.tum")).expect("TUM");
    assert_eq!(est.len(), FRAMES, "every frame tracked");
    let m = evaluate_trajectory(truth, &est, &TrajectoryConfig::default()).expect("evaluate");
    assert_eq!(m.matched_poses, FRAMES);
    m.ate_rmse
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn streamed_flight_gives_a_trajectory_near_the_truth_and_a_map() {
    let (frames, truth, cam) = render();
    let k = &cam.intrinsics;
    for db in databases("e2e_slam").await {
        // A debug build tracks slower than 30 Hz: queue the whole burst instead of dropping
        // (dropping is tested elsewhere; this test is about the map).
        let srv = Server::start(
            &db.url,
            &[
                ("GS_QUEUE_LEN", QUEUE_LEN),
                ("GS_FINISH_WAIT_MS", FINISH_WAIT_MS),
            ],
        );
        let mut c = srv.client().await;
        let id = open_sim(&mut c, &cam, proto::Pipeline::Slam).await;
        let live = tokio::spawn(sse_until(subscribe(&srv, &id).await, |m| {
            m.iter().any(|(k, _)| k == "session")
        }));
        let batch = for_session(&frames, &id);
        let acks = stream(&mut c, batch).await.expect("stream");
        assert_eq!(acks.len(), FRAMES, "{}", db.backend);
        assert!(statuses(&acks).iter().all(|s| *s == AckStatus::AckStored));
        // SLAM runs after storage: an ack's pose is the newest one, of the frame it names.
        for a in &acks {
            assert!(
                a.pose_seq < a.seq,
                "frame {} acked with the pose of {}",
                a.seq,
                a.pose_seq
            );
            if a.pose_seq > 0 {
                assert!(a.pose.is_some(), "pose of frame {} missing", a.pose_seq);
            }
        }
        assert!(
            acks.iter().any(|a| a.pose_seq > 0),
            "no live pose in any ack"
        );
        check_backlog_metrics(&srv, &id).await;

        // Closing drains the backend; the operator hears of each map version it stored.
        c.close_session(proto::CloseSessionRequest {
            session_id: id.clone(),
        })
        .await
        .expect("close");
        // Every frame was tracked (a replay session: SLAM skipped none), as stored.
        let page = srv
            .get_json(&format!("/api/v1/sessions/{id}/frames?limit={FRAMES}"))
            .await;
        let stored = page["frames"].as_array().expect("frames");
        assert_eq!(stored.len(), FRAMES);
        for f in stored {
            let want = if f["seq"] == 1 { "initializing" } else { "ok" };
            assert_eq!(f["tracking_state"], want, "{f}");
            assert!(f["pose"].is_array(), "{f}");
            assert_eq!(f["stages"], serde_json::json!(["slam"]), "{f}");
        }
        let made = srv
            .get_json(&format!("/api/v1/sessions/{id}/keyframes"))
            .await["keyframes"]
            .as_array()
            .expect("keyframes")
            .len();
        assert!(made >= 2, "{made} keyframes");
        let events = tokio::time::timeout(JOB_WAIT, live)
            .await
            .expect("closed event arrives")
            .expect("listener");
        let maps: Vec<&Value> = events
            .iter()
            .filter(|(k, _)| k == "map")
            .map(|(_, e)| &e["payload"])
            .collect();
        let versions: Vec<u64> = maps
            .iter()
            .map(|m| m["map_version"].as_u64().expect("version"))
            .collect();
        assert!(versions.windows(2).all(|w| w[0] < w[1]), "{versions:?}");
        for m in &maps {
            assert_eq!(m["session_id"], id.as_str());
            assert_eq!(m["source"], "backend");
            let kfs = m["keyframes"].as_u64().expect("keyframes") as usize;
            assert!((1..=made).contains(&kfs), "{m}");
            assert!(m["loops"].as_u64().is_some(), "{m}");
        }
        // The newest version announced is the one served (no event when the backend stored no
        // version: when to optimise is the backend's call, not the service's).
        let traj = srv
            .get_json(&format!("/api/v1/sessions/{id}/trajectory"))
            .await;
        let served = traj["map_version"].as_u64().expect("map_version");
        assert_eq!(
            versions.last().copied().unwrap_or(0),
            served,
            "{}",
            db.backend
        );
        eprintln!(
            "{}: {} map events, last version {served}",
            db.backend,
            maps.len()
        );

        let err = ate(&srv, &id, &truth).await;
        eprintln!("{}: ATE {err:.4} m over {FRAMES} frames", db.backend);
        assert!(err < MAX_ATE_M, "ATE {err:.3} m");

        let kfs = srv
            .get_json(&format!("/api/v1/sessions/{id}/keyframes"))
            .await;
        let kfs = kfs["keyframes"].as_array().expect("keyframes").clone();
        assert_eq!(kfs.len(), made);
        // Every keyframe the backend mapped is timed once per phase (this server ran one session).
        let text = get(&srv, "/metrics").await.text().await.expect("metrics");
        for phase in [
            "features",
            "odometry",
            "loop_search",
            "loop_verify",
            "places",
            "optimise",
        ] {
            let n = sample(
                &text,
                "groundstation_slam_backend_seconds_count",
                &format!("phase=\"{phase}\""),
            );
            assert_eq!(n, Some(made as f64), "{phase}");
        }
        // The backend extracted every keyframe's features off the frame path and the service
        // wrote them into the rows stored with the frames.
        let store = groundstation::store::Store::connect(&db.url)
            .await
            .expect("store");
        for kf in kfs.iter().filter_map(|k| k["kf_id"].as_u64()) {
            let row = store.get_keyframe(&id, kf).await.expect("kf").expect("row");
            assert!(!row.features.is_empty(), "keyframe {kf} without features");
        }
        let last = kfs.last().and_then(|k| k["kf_id"].as_u64()).expect("kf id");
        let jpg = get(
            &srv,
            &format!("/api/v1/sessions/{id}/keyframes/{last}/color.jpg"),
        )
        .await;
        let img = image::load_from_memory(&jpg.bytes().await.expect("bytes")).expect("jpeg");
        assert_eq!((img.width(), img.height()), (k.width, k.height));
        let png = get(
            &srv,
            &format!("/api/v1/sessions/{id}/keyframes/{last}/depth.png"),
        )
        .await;
        let img = image::load_from_memory(&png.bytes().await.expect("bytes")).expect("png");
        assert!(matches!(img, image::DynamicImage::ImageLuma16(_)));

        let ply = get(&srv, &format!("/api/v1/sessions/{id}/map.ply")).await;
        assert!(ply_vertices(&ply.text().await.expect("ply")) > 0);
        let occ = get(&srv, &format!("/api/v1/sessions/{id}/map/occupancy.png")).await;
        let grid = image::load_from_memory(&occ.bytes().await.expect("bytes")).expect("png");
        assert!(grid.width() > 0 && grid.height() > 0);

        // Re-optimising over the stored edges keeps the trajectory on the truth, and its new
        // map version is announced too.
        let job_events = tokio::spawn(sse_until(subscribe(&srv, &id).await, |m| {
            m.iter().any(|(k, _)| k == "map")
        }));
        let r = reqwest::Client::new()
            .post(format!("{}/api/v1/sessions/{id}/jobs", srv.http))
            .json(&serde_json::json!({"kind": "reoptimize"}))
            .send()
            .await
            .expect("post");
        assert_eq!(r.status(), StatusCode::ACCEPTED);
        let job: Value = r.json().await.expect("job");
        let t = Instant::now();
        let done = loop {
            let j = srv
                .get_json(&format!("/api/v1/jobs/{}", job["id"].as_str().expect("id")))
                .await;
            if j["status"] == "done" || j["status"] == "failed" {
                break j;
            }
            assert!(t.elapsed() < JOB_WAIT, "job still {}", j["status"]);
            tokio::time::sleep(Duration::from_millis(100)).await;
        };
        assert_eq!(done["status"], "done", "{done}");
        let events = tokio::time::timeout(JOB_WAIT, job_events)
            .await
            .expect("job's map event arrives")
            .expect("listener");
        let (_, ev) = events.iter().find(|(k, _)| k == "map").expect("map event");
        assert_eq!(ev["payload"]["source"], "job", "{ev}");
        assert_eq!(
            ev["payload"]["map_version"], done["result"]["map_version"],
            "{ev}"
        );
        let after = ate(&srv, &id, &truth).await;
        eprintln!("{}: ATE after re-optimisation {after:.4} m", db.backend);
        assert!(after < MAX_ATE_M, "ATE after re-optimisation {after:.3} m");
    }
}
