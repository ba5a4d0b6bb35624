//! Pipeline behaviour with a real SQLite store: storage never waits for perception, stages run
//! side by side with their skip policies, stage results land with their frame, live results
//! in the ack name their frame, a panicking stage is contained.

use super::*;
use crate::ingest::synth;
use crate::store::{FrameMeta, FrameQuery, NewSession, TrackKind, TrackingState};
use std::sync::{Condvar, Mutex as StdMutex};
use std::time::{Duration, Instant};

const W: u32 = 32;
const H: u32 = 24;
/// Longest a test waits for something that should take milliseconds.
const PATIENCE: Duration = Duration::from_secs(20);

async fn sqlite(dir: &tempfile::TempDir) -> Store {
    Store::connect(&format!("sqlite://{}/p.db", dir.path().display()))
        .await
        .expect("store")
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

async fn start(store: &Store, info: &SessionInfo, stages: Vec<Box<dyn Stage>>) -> Arc<Pipeline> {
    let cfg = PipelineConfig {
        slam_queue_len: 3,
        ..PipelineConfig::default()
    };
    let bus = EventBus::default();
    Pipeline::start_with(
        info.clone(),
        store.clone(),
        IngestConfig::default(),
        &cfg,
        bus,
        Some(stages),
    )
    .await
    .expect("start")
}

/// As [`start`] with the default configuration, and a subscription to the session's events.
async fn start_watched(
    store: &Store,
    info: &SessionInfo,
    stages: Vec<Box<dyn Stage>>,
) -> (
    Arc<Pipeline>,
    tokio::sync::broadcast::Receiver<events::Event>,
) {
    let bus = EventBus::default();
    let rx = bus.subscribe();
    let p = Pipeline::start_with(
        info.clone(),
        store.clone(),
        IngestConfig::default(),
        &PipelineConfig::default(),
        bus,
        Some(stages),
    )
    .await
    .expect("start");
    (p, rx)
}

async fn frames(store: &Store, id: &str) -> Vec<FrameMeta> {
    let q = FrameQuery {
        from_seq: None,
        to_seq: None,
        limit: 1000,
    };
    store.list_frames(id, &q).await.expect("frames")
}

/// A gate the test opens; stages wait at it.
#[derive(Default)]
struct Gate {
    open: StdMutex<bool>,
    cv: Condvar,
    /// Stage calls that reached the gate.
    entered: std::sync::atomic::AtomicUsize,
}

impl Gate {
    fn wait(&self) {
        self.entered
            .fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        let mut g = self.open.lock().expect("gate");
        while !*g {
            g = self.cv.wait(g).expect("gate");
        }
    }
    fn open(&self) {
        *self.open.lock().expect("gate") = true;
        self.cv.notify_all();
    }
}

/// A stage that waits at a gate, then stores a pose naming its frame (a SLAM-like stage when
/// `pose` is set: every frame while it keeps up) and a detection.
struct Blocked {
    name: &'static str,
    gate: Arc<Gate>,
    pose: bool,
}

impl Stage for Blocked {
    fn name(&self) -> &'static str {
        self.name
    }
    fn live_parts(&self) -> live::LiveParts {
        if self.pose {
            live::LiveParts::POSE
        } else {
            live::LiveParts::NONE
        }
    }
    fn process(
        &mut self,
        f: &gs_core::RgbdFrame,
        ctx: &mut StageContext,
    ) -> Result<(), StageError> {
        self.gate.wait();
        if self.pose {
            ctx.outputs.pose = Some([f.seq as f64, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
            ctx.outputs.tracking_state = Some(TrackingState::Ok);
            ctx.live.pose = Some(proto::Pose {
                tx: f.seq as f64,
                qw: 1.0,
                ..Default::default()
            });
        }
        ctx.outputs.detections.push(crate::store::DetectionRecord {
            kind: TrackKind::TwoD,
            source: self.name.into(),
            bbox: Some(gs_core::BBox::new(1.0, 2.0, 3.0, 4.0)),
            position: None,
            confidence: f.seq as f64,
            attrs: serde_json::json!({}),
        });
        Ok(())
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_frame_is_stored_and_acked_while_every_stage_is_blocked() {
    let dir = tempfile::tempdir().expect("tmp");
    let store = sqlite(&dir).await;
    let info = session(&store).await;
    let gate = Arc::new(Gate::default());
    let p = start(
        &store,
        &info,
        vec![
            Box::new(Blocked {
                name: "a",
                gate: Arc::clone(&gate),
                pose: false,
            }),
            Box::new(Blocked {
                name: "slamlike",
                gate: Arc::clone(&gate),
                pose: true,
            }),
        ],
    )
    .await;
    const N: u64 = 10;
    for seq in 1..=N {
        let a = tokio::time::timeout(
            PATIENCE,
            p.submit(synth::rgbd_frame(&info.id, seq, W, H)).await,
        )
        .await
        .expect("acked although every stage is blocked")
        .expect("ack");
        assert_eq!(a.status, AckStatus::AckStored as i32, "{}", a.reason);
        // Nothing processed yet: the live parts name no frame.
        assert_eq!((a.pose_seq, a.tracks_seq, a.people_seq), (0, 0, 0));
        assert!(a.pose.is_none());
        if seq == 1 {
            // Both stages hold frame 1 before the next one comes (the counts below rely on it).
            let t0 = Instant::now();
            while gate.entered.load(std::sync::atomic::Ordering::SeqCst) < 2 {
                assert!(t0.elapsed() < PATIENCE, "the stages never took frame 1");
                tokio::time::sleep(Duration::from_millis(2)).await;
            }
        }
    }
    assert_eq!(frames(&store, &info.id).await.len(), N as usize);
    gate.open();
    p.shutdown().await;

    let rec = store
        .get_session(&info.id)
        .await
        .expect("get")
        .expect("some");
    assert_eq!(rec.frames_stored, N);
    let by_frame: Vec<(u64, Vec<String>)> = frames(&store, &info.id)
        .await
        .into_iter()
        .map(|m| (m.seq, m.stages))
        .collect();
    // Newest wins: frame 1 was taken, 2..=9 each replaced by the next, 10 waited.
    assert_eq!(rec.frames_processed.get("a"), Some(&2), "{by_frame:?}");
    assert_eq!(rec.frames_skipped.get("a"), Some(&(N - 2)));
    // Every frame while it keeps up, else thinned (input of 3): 1 taken; 2, 3, 4 queued; 5
    // skips 2 and 4; 6 queued; 7 skips 3 and 6; 8 queued; 9 skips 5 and 8; 10 queued.
    assert_eq!(rec.frames_processed.get("slamlike"), Some(&4));
    assert_eq!(rec.frames_skipped.get("slamlike"), Some(&6));
    assert!(rec.failed_stages.is_empty());

    // Each stage's results landed with the frame they belong to, and the frames list says
    // which stages processed each frame.
    for m in frames(&store, &info.id).await {
        let want_a = matches!(m.seq, 1 | 10);
        let want_slam = matches!(m.seq, 1 | 7 | 9 | 10);
        assert_eq!(m.stages.contains(&"a".to_string()), want_a, "{m:?}");
        assert_eq!(
            m.stages.contains(&"slamlike".to_string()),
            want_slam,
            "{m:?}"
        );
        assert_eq!(m.pose.map(|p| p[0]), want_slam.then_some(m.seq as f64));
        assert_eq!(m.tracking_state.is_some(), want_slam);
    }
    let q = FrameQuery {
        from_seq: None,
        to_seq: None,
        limit: 1000,
    };
    let dets = store.list_detections(&info.id, &q).await.expect("dets");
    assert_eq!(dets.len(), 6);
    assert!(dets.iter().all(|d| d.detection.confidence == d.seq as f64));
}

/// When each stage ran: (stage, start, end).
type Spans = Arc<StdMutex<Vec<(&'static str, Instant, Instant)>>>;

/// A stage that sleeps and records when it ran.
struct Sleeps {
    name: &'static str,
    spans: Spans,
}

/// How long each `Sleeps` stage takes per frame.
const SLEEP: Duration = Duration::from_millis(150);

impl Stage for Sleeps {
    fn name(&self) -> &'static str {
        self.name
    }
    fn process(&mut self, _: &gs_core::RgbdFrame, _: &mut StageContext) -> Result<(), StageError> {
        let t0 = Instant::now();
        std::thread::sleep(SLEEP);
        self.spans
            .lock()
            .expect("spans")
            .push((self.name, t0, Instant::now()));
        Ok(())
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_slow_stages_run_side_by_side() {
    let dir = tempfile::tempdir().expect("tmp");
    let store = sqlite(&dir).await;
    let info = session(&store).await;
    let spans = Arc::new(StdMutex::new(Vec::new()));
    let p = start(
        &store,
        &info,
        vec![
            Box::new(Sleeps {
                name: "one",
                spans: Arc::clone(&spans),
            }),
            Box::new(Sleeps {
                name: "two",
                spans: Arc::clone(&spans),
            }),
        ],
    )
    .await;
    let a = p
        .submit(synth::rgbd_frame(&info.id, 1, W, H))
        .await
        .await
        .expect("ack");
    assert_eq!(a.status, AckStatus::AckStored as i32);
    p.shutdown().await;
    let spans = spans.lock().expect("spans").clone();
    assert_eq!(spans.len(), 2, "{spans:?}");
    let (_, s1, e1) = spans[0];
    let (_, s2, e2) = spans[1];
    assert!(
        s1.max(s2) < e1.min(e2),
        "the two stages ran one after the other: {spans:?}"
    );
}

/// Panics on one frame; counts the others.
struct PanicsOn(u64);

impl Stage for PanicsOn {
    fn name(&self) -> &'static str {
        "fragile"
    }
    fn process(&mut self, f: &gs_core::RgbdFrame, _: &mut StageContext) -> Result<(), StageError> {
        if f.seq == self.0 {
            panic!("index out of bounds on frame {}", f.seq);
        }
        Ok(())
    }
}

/// Emits one track event per frame, naming the frame.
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
        ctx.events
            .push(crate::pipeline::track_events::test_track_event(f.seq, 1));
        Ok(())
    }
}

async fn next_event(rx: &mut tokio::sync::broadcast::Receiver<events::Event>) -> events::Event {
    tokio::time::timeout(PATIENCE, rx.recv())
        .await
        .expect("an event arrives")
        .expect("bus open")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_panicking_stage_is_turned_off_and_the_session_goes_on() {
    let dir = tempfile::tempdir().expect("tmp");
    let store = sqlite(&dir).await;
    let info = session(&store).await;
    let (p, mut rx) =
        start_watched(&store, &info, vec![Box::new(PanicsOn(3)), Box::new(Emits)]).await;
    const N: u64 = 8;
    let mut failed = Vec::new();
    for seq in 1..=N {
        let a = p
            .submit(synth::rgbd_frame(&info.id, seq, W, H))
            .await
            .await
            .expect("ack");
        assert_eq!(a.status, AckStatus::AckStored as i32, "{}", a.reason);
        // Wait for the other stage's event of this frame, so it skips none.
        loop {
            let e = next_event(&mut rx).await;
            if let events::EventBody::StageFailed(f) = &e.body {
                failed.push(f.clone());
            }
            if let events::EventBody::Track(t) = &e.body {
                assert_eq!(t.seq, seq);
                // The frame is in the store by the time its stage's event is seen.
                assert!(store.frame_exists(&info.id, seq).await.expect("exists"));
                break;
            }
        }
    }
    p.shutdown().await;
    while let Ok(e) = rx.try_recv() {
        if let events::EventBody::StageFailed(f) = e.body {
            failed.push(f);
        }
    }
    assert_eq!(failed.len(), 1, "{failed:?}");
    assert_eq!(failed[0].stage, "fragile");
    let reason = failed[0].reason.as_str();
    assert!(
        reason.contains("index out of bounds on frame 3"),
        "{reason}"
    );
    let rec = store
        .get_session(&info.id)
        .await
        .expect("get")
        .expect("some");
    assert_eq!(rec.frames_stored, N);
    assert_eq!(rec.frames_processed.get("emits"), Some(&N));
    assert_eq!(rec.frames_processed.get("fragile"), Some(&2));
    let f = rec.failed_stages.get("fragile").expect("reason stored");
    assert!(f.reason.contains("frame 3"), "{}", f.reason);
}

/// Reports a pose naming its frame.
struct Poses;

impl Stage for Poses {
    fn name(&self) -> &'static str {
        "poses"
    }
    fn live_parts(&self) -> live::LiveParts {
        live::LiveParts::POSE
    }
    fn process(
        &mut self,
        f: &gs_core::RgbdFrame,
        ctx: &mut StageContext,
    ) -> Result<(), StageError> {
        ctx.live.pose = Some(proto::Pose {
            tx: f.seq as f64,
            qw: 1.0,
            ..Default::default()
        });
        ctx.events
            .push(crate::pipeline::track_events::test_track_event(f.seq, 1));
        Ok(())
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_results_in_an_ack_name_the_frame_they_belong_to() {
    let dir = tempfile::tempdir().expect("tmp");
    let store = sqlite(&dir).await;
    let info = session(&store).await;
    let (p, mut rx) = start_watched(&store, &info, vec![Box::new(Poses)]).await;
    let first = p
        .submit(synth::rgbd_frame(&info.id, 1, W, H))
        .await
        .await
        .expect("ack");
    assert_eq!(first.status, AckStatus::AckStored as i32);
    while next_event(&mut rx).await.body.kind() != "track" {}
    let second = p
        .submit(synth::rgbd_frame(&info.id, 2, W, H))
        .await
        .await
        .expect("ack");
    assert_eq!(
        second.pose_seq, 1,
        "frame 1's pose is the newest when 2 is acked"
    );
    assert_eq!(second.pose.map(|q| q.tx), Some(1.0));
    p.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn resends_are_duplicates_and_sessions_do_not_wait_for_each_other() {
    let dir = tempfile::tempdir().expect("tmp");
    let store = sqlite(&dir).await;
    let gate = Arc::new(Gate::default());
    let blocked_info = session(&store).await;
    let other_info = session(&store).await;
    let blocked = start(
        &store,
        &blocked_info,
        vec![Box::new(Blocked {
            name: "a",
            gate: Arc::clone(&gate),
            pose: false,
        })],
    )
    .await;
    let other = start(&store, &other_info, vec![Box::new(Emits)]).await;
    for seq in 1..=3 {
        let a = blocked
            .submit(synth::rgbd_frame(&blocked_info.id, seq, W, H))
            .await
            .await
            .expect("ack");
        assert_eq!(a.status, AckStatus::AckStored as i32);
        let b = other
            .submit(synth::rgbd_frame(&other_info.id, seq, W, H))
            .await
            .await
            .expect("ack");
        assert_eq!(b.status, AckStatus::AckStored as i32);
    }
    let dup = blocked
        .submit(synth::rgbd_frame(&blocked_info.id, 2, W, H))
        .await
        .await
        .expect("ack");
    assert_eq!(dup.status, AckStatus::AckDuplicate as i32);
    gate.open();
    blocked.shutdown().await;
    other.shutdown().await;
    let rec = store
        .get_session(&blocked_info.id)
        .await
        .expect("get")
        .expect("some");
    assert_eq!((rec.frames_stored, rec.frames_duplicate), (3, 1));
}

/// A SLAM stand-in (named "slam", with the pose part) that panics on its first frame.
struct SlamPanics;

impl Stage for SlamPanics {
    fn name(&self) -> &'static str {
        PipelineKind::Slam.as_str()
    }
    fn live_parts(&self) -> live::LiveParts {
        live::LiveParts::POSE
    }
    fn process(&mut self, f: &gs_core::RgbdFrame, _: &mut StageContext) -> Result<(), StageError> {
        panic!("SLAM broke on frame {}", f.seq);
    }
}

/// Records what SLAM made of each frame it sees, as the 3D stage asks it.
struct AsksSlam(Arc<StdMutex<Vec<(u64, live::SlamResult)>>>);

impl Stage for AsksSlam {
    fn name(&self) -> &'static str {
        "asks"
    }
    fn process(
        &mut self,
        f: &gs_core::RgbdFrame,
        ctx: &mut StageContext,
    ) -> Result<(), StageError> {
        let r = ctx
            .slam
            .as_ref()
            .map_or(live::SlamResult::Never, |b| b.slam_result(f.seq));
        self.0
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push((f.seq, r));
        ctx.events
            .push(crate::pipeline::track_events::test_track_event(f.seq, 1));
        Ok(())
    }
}

/// A SLAM stage that is turned off ends the wait of whoever waits for its poses: frames after
/// it count as lost, not as pending (the 3D stage would hold each one 30 frames).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_slam_stage_turned_off_leaves_no_one_waiting_for_its_poses() {
    let dir = tempfile::tempdir().expect("tmp");
    let store = sqlite(&dir).await;
    let info = session(&store).await;
    let seen = Arc::new(StdMutex::new(Vec::new()));
    let (p, mut rx) = start_watched(
        &store,
        &info,
        vec![Box::new(SlamPanics), Box::new(AsksSlam(seen.clone()))],
    )
    .await;
    let mut turned_off = false;
    for seq in 1..=4 {
        let a = p
            .submit(synth::rgbd_frame(&info.id, seq, W, H))
            .await
            .await
            .expect("ack");
        assert_eq!(a.status, AckStatus::AckStored as i32, "{}", a.reason);
        // Frame 1 turns SLAM off: wait for that and for the asking stage's event of the frame.
        let mut asked = false;
        while !(asked && turned_off) {
            match next_event(&mut rx).await.body {
                events::EventBody::StageFailed(f) => {
                    assert_eq!(f.stage, "slam");
                    turned_off = true;
                }
                events::EventBody::Track(t) if t.seq == seq => asked = true,
                _ => {}
            }
        }
        assert!(turned_off, "SLAM was turned off by frame {seq}");
    }
    p.shutdown().await;
    let seen = seen.lock().unwrap_or_else(|p| p.into_inner()).clone();
    let after: Vec<_> = seen.iter().filter(|(s, _)| *s >= 2).collect();
    assert!(!after.is_empty(), "{seen:?}");
    assert!(
        after.iter().all(|(_, r)| *r == live::SlamResult::Lost),
        "{seen:?}"
    );
}
