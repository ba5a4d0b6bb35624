//! Pipeline behaviour with a real SQLite store: drop policy, one ack per frame, stage
//! outputs stored with the frame, live results in the ack, isolation between sessions.

use super::*;
use crate::ingest::synth;
use crate::store::{FrameQuery, NewSession};
use std::time::Duration;

const W: u32 = 32;
const H: u32 = 24;

/// A stage that takes its time and reports a pose, like a slow SLAM.
struct Slow(Duration);

impl Stage for Slow {
    fn name(&self) -> &'static str {
        "slow"
    }
    fn process(
        &mut self,
        f: &gs_core::RgbdFrame,
        ctx: &mut StageContext,
    ) -> Result<(), StageError> {
        std::thread::sleep(self.0);
        ctx.outputs.pose = Some([f.seq as f64, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        ctx.live.keyframe = true;
        Ok(())
    }
}

async fn session(store: &Store) -> SessionInfo {
    let k = gs_core::Intrinsics {
        width: W,
        height: H,
        ..gs_core::Intrinsics::kinect()
    };
    let rec = store
        .create_session(&NewSession {
            id: uuid::Uuid::new_v4().to_string(),
            drone_id: "t".into(),
            intrinsics: k,
            depth_scale: 5000.0,
            frame_rate: 30.0,
            pipelines: vec![],
            store_frames: false,
            detector_2d: None,
            started_at: chrono::Utc::now(),
        })
        .await
        .expect("session");
    crate::service::info_from_record(&rec)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn full_queue_drops_the_oldest_with_a_reason_and_other_sessions_go_on() {
    let dir = tempfile::tempdir().expect("tmp");
    let store = Store::connect(&format!("sqlite://{}/p.db", dir.path().display()))
        .await
        .expect("store");
    let cfg = PipelineConfig {
        queue_len: 2,
        batch_size: 4,
        batch_latency_ms: 0,
        ..PipelineConfig::default()
    };
    let slow_info = session(&store).await;
    let fast_info = session(&store).await;
    let slow = Pipeline::start_with(
        slow_info.clone(),
        store.clone(),
        IngestConfig::default(),
        &cfg,
        EventBus::default(),
        Some(vec![Box::new(Slow(Duration::from_millis(40)))]),
    )
    .await
    .expect("start");
    let fast = Pipeline::start_with(
        fast_info.clone(),
        store.clone(),
        IngestConfig::default(),
        &cfg,
        EventBus::default(),
        Some(vec![]),
    )
    .await
    .expect("start");
    let mut slow_rx = vec![];
    for seq in 1..=12 {
        slow_rx.push(
            slow.submit(synth::rgbd_frame(&slow_info.id, seq, W, H))
                .await,
        );
    }
    // The other session is not held up by the slow one's full queue.
    for seq in 1..=3 {
        let a = fast
            .submit(synth::rgbd_frame(&fast_info.id, seq, W, H))
            .await
            .await
            .expect("ack");
        assert_eq!(a.status, AckStatus::AckStored as i32);
    }
    let mut acks = vec![];
    for rx in slow_rx {
        acks.push(rx.await.expect("every frame gets an ack"));
    }
    let dropped: Vec<_> = acks
        .iter()
        .filter(|a| a.status == AckStatus::AckDropped as i32)
        .collect();
    let stored: Vec<_> = acks
        .iter()
        .filter(|a| a.status == AckStatus::AckStored as i32)
        .collect();
    assert!(
        !dropped.is_empty(),
        "12 frames into a queue of 2 behind a 40 ms stage must drop"
    );
    assert!(
        dropped.iter().all(|a| a.reason.contains("queue full")),
        "{dropped:?}"
    );
    assert_eq!(dropped.len() + stored.len(), 12);
    // The newest frame is never the one dropped: the policy evicts the oldest queued.
    assert_eq!(acks[11].status, AckStatus::AckStored as i32);
    assert!(
        stored.iter().all(|a| a.keyframe),
        "live results come back in the ack"
    );
    slow.shutdown().await;
    fast.shutdown().await;
    let rec = store
        .get_session(&slow_info.id)
        .await
        .expect("get")
        .expect("some");
    assert_eq!(rec.frames_received, 12);
    assert_eq!(rec.frames_dropped, dropped.len() as u64);
    assert_eq!(rec.frames_stored, stored.len() as u64);
    // Stage outputs are stored with the frame.
    let metas = store
        .list_frames(
            &slow_info.id,
            &FrameQuery {
                from_seq: None,
                to_seq: None,
                limit: 100,
            },
        )
        .await
        .expect("list");
    assert_eq!(metas.len(), stored.len());
    for m in metas {
        assert_eq!(m.pose.expect("pose")[0], m.seq as f64);
    }
}

/// A stage that emits one track event per frame, naming the frame.
struct Emits;

impl Stage for Emits {
    fn name(&self) -> &'static str {
        "emits"
    }
    fn process(
        &mut self,
        f: &gs_core::RgbdFrame,
        ctx: &mut StageContext,
    ) -> Result<(), StageError> {
        ctx.events.push(events::StageEvent {
            kind: events::KIND_TRACK,
            payload: serde_json::json!({"seq": f.seq, "track_id": 1}),
        });
        Ok(())
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stage_events_are_published_only_after_their_frame_is_stored() {
    let dir = tempfile::tempdir().expect("tmp");
    let store = Store::connect(&format!("sqlite://{}/p.db", dir.path().display()))
        .await
        .expect("store");
    let info = session(&store).await;
    let bus = EventBus::default();
    let mut rx = bus.subscribe();
    let p = Pipeline::start_with(
        info.clone(),
        store.clone(),
        IngestConfig::default(),
        &PipelineConfig::default(),
        bus.clone(),
        Some(vec![Box::new(Emits)]),
    )
    .await
    .expect("start");
    const N: u64 = 6;
    let mut acks = vec![];
    for seq in 1..=N {
        acks.push(p.submit(synth::rgbd_frame(&info.id, seq, W, H)).await);
    }
    // A resend of a stored frame is a duplicate: no second set of events.
    let first = acks.remove(0).await.expect("ack");
    assert_eq!(first.status, AckStatus::AckStored as i32);
    let dup = p.submit(synth::rgbd_frame(&info.id, 1, W, H)).await;
    let mut kinds = vec![];
    while kinds.len() < 2 * N as usize {
        let e = tokio::time::timeout(Duration::from_secs(20), rx.recv())
            .await
            .expect("events arrive")
            .expect("bus open");
        assert_eq!(e.session_id, info.id);
        let seq = e.payload["seq"].as_u64().expect("seq");
        // The frame is in the store by the time its event is seen.
        assert!(
            store.frame_exists(&info.id, seq).await.expect("exists"),
            "event of frame {seq} before its commit"
        );
        kinds.push((seq, e.kind));
    }
    let want: Vec<(u64, String)> = (1..=N)
        .flat_map(|s| [(s, "track".to_string()), (s, "frame".to_string())])
        .collect();
    assert_eq!(
        kinds, want,
        "stage events first, then the frame, in seq order"
    );
    assert_eq!(
        dup.await.expect("ack").status,
        AckStatus::AckDuplicate as i32
    );
    for a in acks {
        assert_eq!(a.await.expect("ack").status, AckStatus::AckStored as i32);
    }
    p.shutdown().await;
    assert!(rx.try_recv().is_err(), "nothing for the duplicate");
}
