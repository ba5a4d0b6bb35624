//! The session-close hook: stages' late outputs are stored with the last stored frame, their
//! events published after that commit, and the SLAM backend's last keyframes reach the store.

use super::*;
use crate::ingest::synth;
use crate::store::{EdgeKind, EdgeRecord, KeyframePose, NewSession, StageOutputs};
use gs_sim::{SimConfig, Simulator};
use std::time::Duration;

const W: u32 = 32;
const H: u32 = 24;
/// Frames each test streams.
const FRAMES: u64 = 5;
/// The track id of the late event a stage emits at close.
const LATE_TRACK: u64 = 999;
/// Frames of the simulator's loop flight the SLAM test streams (an arc of about 30 degrees).
const SIM_FRAMES: usize = 40;
/// Image scale of the simulator (320x240: a debug build tracks it in seconds).
const SIM_SCALE: f64 = 0.5;
/// Keyframes the SLAM test streams before it closes the session.
const MIN_KEYFRAMES: usize = 3;
/// A debug build's backend needs far more than the release default to drain.
const DEBUG_FINISH_WAIT_MS: u64 = 120_000;

async fn session(
    store: &Store,
    k: gs_core::Intrinsics,
    pipelines: Vec<PipelineKind>,
) -> SessionInfo {
    let rec = store
        .create_session(&NewSession {
            id: uuid::Uuid::new_v4().to_string(),
            drone_id: "t".into(),
            intrinsics: k,
            depth_scale: 5000.0,
            frame_rate: 30.0,
            pipelines,
            store_frames: false,
            detector_2d: None,
            wait_for_perception: false,
            gps_sigma_m: None,
            mavlink_system_id: None,
            camera_pitch_deg: None,
            started_at: chrono::Utc::now(),
        })
        .await
        .expect("session");
    crate::service::info_from_record(&rec)
}

async fn sqlite(dir: &tempfile::TempDir) -> Store {
    Store::connect(&format!("sqlite://{}/c.db", dir.path().display()))
        .await
        .expect("store")
}

/// Stores a pose per frame; at close, one edge, one moved keyframe pose and one event, like a
/// backend whose last result arrives after the last frame.
struct LateBackend;

impl Stage for LateBackend {
    fn name(&self) -> &'static str {
        "late"
    }
    fn process(
        &mut self,
        f: &gs_core::RgbdFrame,
        ctx: &mut StageContext,
    ) -> Result<(), StageError> {
        ctx.outputs.pose = Some([f.seq as f64, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        Ok(())
    }
    fn finish_session(
        &mut self,
        ctx: &mut StageContext,
        _wait: Duration,
    ) -> Result<(), StageError> {
        ctx.outputs.edges.push(EdgeRecord {
            from_kf: 1,
            to_kf: FRAMES,
            kind: EdgeKind::Loop,
            relative: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            information: vec![1.0; 36],
        });
        ctx.outputs.slam.map_update.push(KeyframePose {
            kf_id: FRAMES,
            pose: [1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0],
        });
        ctx.events
            .push(crate::pipeline::track_events::test_track_event(
                FRAMES, LATE_TRACK,
            ));
        Ok(())
    }
}

/// A stage whose finish hook fails.
struct FailsAtClose;

impl Stage for FailsAtClose {
    fn name(&self) -> &'static str {
        "fails"
    }
    fn process(&mut self, _: &gs_core::RgbdFrame, _: &mut StageContext) -> Result<(), StageError> {
        Ok(())
    }
    fn finish_session(&mut self, _: &mut StageContext, _: Duration) -> Result<(), StageError> {
        Err(StageError {
            stage: "fails",
            message: "broken at close".into(),
        })
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn late_outputs_are_stored_with_the_last_frame_and_published_after_commit() {
    let dir = tempfile::tempdir().expect("tmp");
    let store = sqlite(&dir).await;
    let k = gs_core::Intrinsics {
        width: W,
        height: H,
        ..gs_core::Intrinsics::kinect()
    };
    let mut info = session(&store, k, vec![]).await;
    // Every frame gets its pose (checked below): the acks wait for the stages.
    info.wait_for_perception = true;
    let bus = EventBus::default();
    let mut rx = bus.subscribe();
    let p = Pipeline::start_with(
        info.clone(),
        store.clone(),
        IngestConfig::default(),
        &PipelineConfig::default(),
        bus.clone(),
        Some(vec![Box::new(FailsAtClose), Box::new(LateBackend)]),
    )
    .await
    .expect("start");
    let mut acks = vec![];
    for seq in 1..=FRAMES {
        acks.push(p.submit(synth::rgbd_frame(&info.id, seq, W, H)).await);
    }
    for a in acks {
        assert_eq!(a.await.expect("ack").status, AckStatus::AckStored as i32);
    }
    assert!(store.list_edges(&info.id).await.expect("edges").is_empty());
    assert_eq!(store.latest_map_version(&info.id).await.expect("v"), 0);
    p.shutdown().await;
    // Events before close are the frames'; the late one comes last, once it is stored.
    let mut late = None;
    while let Ok(e) = rx.try_recv() {
        if matches!(&e.body, events::EventBody::Track(t) if t.track_id == LATE_TRACK) {
            late = Some(e);
        }
    }
    assert!(late.is_some(), "the late event was published");
    let edges = store.list_edges(&info.id).await.expect("edges");
    assert_eq!(edges.len(), 1, "{edges:?}");
    assert_eq!((edges[0].from_kf, edges[0].to_kf), (1, FRAMES));
    assert!(store.latest_map_version(&info.id).await.expect("v") > 0);
    // The frames and their outputs are as acked (the failing hook changed nothing).
    let rec = store
        .get_session(&info.id)
        .await
        .expect("get")
        .expect("some");
    assert_eq!(rec.frames_stored, FRAMES);
    let q = crate::store::FrameQuery {
        from_seq: None,
        to_seq: None,
        limit: 100,
    };
    let metas = store.list_frames(&info.id, &q).await.expect("list");
    assert_eq!(metas.len() as u64, FRAMES);
    assert!(metas
        .iter()
        .all(|m| m.pose.expect("pose")[0] == m.seq as f64));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn late_outputs_refuse_frame_fields_and_unstored_frames() {
    let dir = tempfile::tempdir().expect("tmp");
    let store = sqlite(&dir).await;
    let info = session(&store, gs_core::Intrinsics::kinect(), vec![]).await;
    let at = chrono::Utc::now();
    let with_pose = StageOutputs {
        pose: Some([0.0; 7]),
        ..Default::default()
    };
    let e = store.commit_late_outputs(&info.id, 1, at, &with_pose).await;
    assert!(matches!(e, Err(crate::Error::InvalidArgument(_))), "{e:?}");
    let map = StageOutputs {
        slam: crate::store::SlamOutputs {
            reference: None,
            map_update: vec![KeyframePose {
                kf_id: 1,
                pose: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            }],
            ..Default::default()
        },
        ..Default::default()
    };
    let e = store.commit_late_outputs(&info.id, 1, at, &map).await;
    assert!(matches!(e, Err(crate::Error::NotFound(_))), "{e:?}");
    assert_eq!(store.latest_map_version(&info.id).await.expect("v"), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn closing_a_slam_session_stores_the_backends_last_edges_and_map_version() {
    let sim = Simulator::new(SimConfig::loop_flight().scaled(SIM_SCALE)).expect("sim");
    let dir = tempfile::tempdir().expect("tmp");
    let store = sqlite(&dir).await;
    let mut info = session(
        &store,
        sim.config().intrinsics.clone(),
        vec![PipelineKind::Slam],
    )
    .await;
    info.wait_for_perception = true;
    let cfg = PipelineConfig {
        // Every frame is kept: the test is about the backend, not the drop policy.
        queue_len: SIM_FRAMES,
        finish_wait_ms: DEBUG_FINISH_WAIT_MS,
        ..PipelineConfig::default()
    };
    // The backend beside the frontend, as for a live drone (a replayed session's lockstep
    // would map the last keyframe within its own frame and leave the close hook nothing).
    let live = SessionInfo {
        wait_for_perception: false,
        ..info.clone()
    };
    let stage = crate::pipeline::stages::slam::SlamStage::new(&live).expect("stage");
    let p = Pipeline::start_with(
        info.clone(),
        store.clone(),
        IngestConfig::default(),
        &cfg,
        EventBus::default(),
        Some(vec![Box::new(stage)]),
    )
    .await
    .expect("start");
    // One frame at a time, ending on a keyframe: the backend result of the last frame's
    // keyframe can then only reach the store through the close hook.
    let mut keyframes_acked = 0;
    for i in 0..SIM_FRAMES {
        let mut f = sim.render(i).expect("render").frame;
        let seq = i as u64 + 1;
        f.seq = seq;
        let mut frame = synth::encode_rgbd(&f);
        frame.session_id = info.id.clone();
        let a = p.submit(frame).await.await.expect("ack");
        assert_eq!(a.status, AckStatus::AckStored as i32, "{}", a.reason);
        // SLAM runs after the ack: wait for its results of this frame.
        let t0 = std::time::Instant::now();
        while store
            .stage_progress(&info.id)
            .await
            .expect("progress")
            .processed
            .get("slam")
            .copied()
            .unwrap_or(0)
            < seq
        {
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "SLAM never took frame {seq}"
            );
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
        let kfs = store.list_keyframes(&info.id).await.expect("keyframes");
        keyframes_acked = kfs.len();
        let is_keyframe = kfs.last().is_some_and(|k| k.seq == seq);
        if is_keyframe && keyframes_acked >= MIN_KEYFRAMES {
            break;
        }
    }
    assert!(
        keyframes_acked >= MIN_KEYFRAMES,
        "{keyframes_acked} keyframes"
    );
    let version_at_last_frame = store.latest_map_version(&info.id).await.expect("v");
    let edges_at_last_frame = store.list_edges(&info.id).await.expect("edges").len();
    p.shutdown().await;
    let keyframes = store.list_keyframes(&info.id).await.expect("keyframes");
    assert_eq!(keyframes.len(), keyframes_acked);
    let edges = store.list_edges(&info.id).await.expect("edges");
    // Every keyframe after the first, the last one included, is tied in by odometry.
    for to in keyframes.iter().skip(1).map(|k| k.kf_id) {
        assert!(
            edges
                .iter()
                .any(|e| e.to_kf == to && e.from_kf < to && e.kind == EdgeKind::Odometry),
            "no odometry edge into keyframe {to}: {edges:?}"
        );
    }
    // The last keyframe's result can only come after its frame was processed: whatever the
    // backend had not delivered by then is there now, with a newer map version.
    let version = store.latest_map_version(&info.id).await.expect("v");
    println!(
        "edges {edges_at_last_frame} -> {}, map version {version_at_last_frame} -> {version}",
        edges.len()
    );
    assert!(
        edges.len() > edges_at_last_frame,
        "the last keyframe's edges were not stored"
    );
    assert!(
        version > version_at_last_frame,
        "no map version after the last frame"
    );
    let last = keyframes.last().expect("a keyframe");
    let max_seq = store.max_stored_seq(&info.id).await.expect("max");
    assert_eq!(Some(last.seq), max_seq, "the session ended on a keyframe");
    // The newest map holds keyframes at their late optimised poses.
    let latest = store.latest_keyframes(&info.id).await.expect("latest");
    assert!(
        latest.iter().any(|k| k.map_version > version_at_last_frame),
        "no keyframe points at the late map version"
    );
}
