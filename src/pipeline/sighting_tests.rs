//! A session with SLAM: the 3D stage is done with a frame before SLAM has its pose, so its
//! people wait for that frame's pose (joined by seq) and are then placed on Earth with it,
//! not at the drone's fix.

use super::*;
use crate::pipeline::events::{EventBody, SightingEvent};
use crate::pipeline::stages::mtdt3d::Mtdt3dStage;
use crate::pipeline::stages::slam_convert::proto_pose;
use crate::store::NewSession;
use gs_core::GeoFix;
use gs_geo::EnuFrame;
use gs_sim::{GeoSpec, SimConfig, Simulator};
use nalgebra::{Isometry3, Vector3};
use std::collections::HashMap;
use std::time::Duration;

/// Frames of the flight streamed.
const FRAMES: usize = 90;
/// How long the stand-in SLAM takes a frame (the 3D stage takes a few ms).
const SLAM_DELAY: Duration = Duration::from_millis(25);
/// The drone's map is aligned to its GPS track by this frame (the track must span a metre
/// and bend 0.3 m across with an RTK receiver; measured: frame 43). Before, people are placed
/// at the drone.
const ALIGNED_BY: u64 = 45;
/// A placed person this close (horizontally, metres) to a true one is right.
const RIGHT_M: f64 = 0.5;

/// SLAM that knows the true camera poses and is slow; with `skip_odd` it skips odd frames as
/// a live SLAM that fell behind does (they never get a pose of their own).
struct SlowTrueSlam {
    poses: HashMap<u64, Isometry3<f64>>,
    skip_odd: bool,
}

impl Stage for SlowTrueSlam {
    fn name(&self) -> &'static str {
        "slow_slam"
    }
    fn live_parts(&self) -> live::LiveParts {
        live::LiveParts::POSE
    }
    fn process(
        &mut self,
        f: &gs_core::RgbdFrame,
        ctx: &mut StageContext,
    ) -> Result<(), StageError> {
        std::thread::sleep(SLAM_DELAY);
        if self.skip_odd && f.seq % 2 == 1 {
            ctx.live_seq = None;
            return Ok(());
        }
        ctx.live.pose = self.poses.get(&f.seq).map(proto_pose);
        Ok(())
    }
}

/// The sightings of the first `FRAMES` of field_search with true SLAM poses, each frame's
/// true heads, and the local frame at the scene's origin.
type Flown = (
    Vec<SightingEvent>,
    HashMap<u64, Vec<Vector3<f64>>>,
    EnuFrame,
);

async fn fly(skip_odd: bool) -> Flown {
    let origin = GeoFix::new(46.6, 7.9, 600.0).expect("fix");
    // A curved flight (the GPS alignment needs a track that is not a straight line).
    let mut cfg = SimConfig::field_search();
    cfg.geo = Some(GeoSpec {
        sigma_m: 0.03,
        ..GeoSpec::at(origin)
    });
    let sim = Simulator::new(cfg.clone()).expect("sim");
    let dir = tempfile::tempdir().expect("tmp");
    let store = Store::connect(&format!("sqlite://{}/s.db", dir.path().display()))
        .await
        .expect("store");
    let rec = store
        .create_session(&NewSession {
            id: uuid::Uuid::new_v4().to_string(),
            drone_id: "geo".into(),
            intrinsics: cfg.intrinsics.clone(),
            depth_scale: cfg.depth_scale,
            frame_rate: cfg.fps as f32,
            pipelines: vec![PipelineKind::Slam, PipelineKind::Mtdt3d],
            store_frames: false,
            detector_2d: None,
            // Every stage sees every frame; SLAM still finishes each after the 3D stage.
            wait_for_perception: true,
            gps_sigma_m: Some(0.03),
            mavlink_system_id: None,
            camera_pitch_deg: None,
            started_at: chrono::Utc::now(),
        })
        .await
        .expect("session");
    let info = crate::service::info_from_record(&rec);
    let mut frames = Vec::new();
    let mut truth: HashMap<u64, Vec<Vector3<f64>>> = HashMap::new();
    let mut poses = HashMap::new();
    // The first frames of the lap (fewer frames would make a faster lap).
    for i in 0..FRAMES {
        let f = sim.render(i).expect("render");
        let seq = i as u64 + 1;
        poses.insert(seq, f.pose);
        truth.insert(
            seq,
            f.people
                .iter()
                .map(|p| Vector3::from(p.head_world))
                .collect(),
        );
        let mut pf = crate::ingest::synth::encode_rgbd(&f.frame);
        pf.session_id = info.id.clone();
        pf.seq = seq;
        // The drone sends no pose: the local map is SLAM's.
        pf.pose_hint = None;
        frames.push(pf);
    }
    let bus = EventBus::default();
    let mut rx = bus.subscribe();
    // Read as they come (the bus keeps a bounded backlog per subscriber).
    let seen = Arc::new(std::sync::Mutex::new(Vec::new()));
    let sink = Arc::clone(&seen);
    let collector = tokio::spawn(async move {
        while let Ok(e) = rx.recv().await {
            if let EventBody::Sighting(s) = e.body {
                sink.lock().expect("sink").push(s);
            }
        }
    });
    let stages: Vec<Box<dyn Stage>> = vec![
        Box::new(SlowTrueSlam { poses, skip_odd }),
        Box::new(Mtdt3dStage::new(&info).expect("3d stage")),
    ];
    let p = Pipeline::start_with(
        info.clone(),
        store.clone(),
        IngestConfig::default(),
        &PipelineConfig::default(),
        bus.clone(),
        Some(stages),
    )
    .await
    .expect("start");
    for f in frames {
        let a = p.submit(f).await.await.expect("ack");
        assert_eq!(a.status, AckStatus::AckStored as i32, "{}", a.reason);
    }
    p.shutdown().await;
    // Events are published right after their commit; give the collector a moment.
    tokio::time::sleep(Duration::from_millis(300)).await;
    collector.abort();
    let got = seen.lock().expect("sink").clone();
    (got, truth, EnuFrame::new(origin))
}

/// How many of `sightings` are placed within `RIGHT_M` of a true head of their frame; each
/// must have been placed with a pose.
fn placed_right(
    sightings: &[&SightingEvent],
    truth: &HashMap<u64, Vec<Vector3<f64>>>,
    enu: &EnuFrame,
) -> usize {
    let mut right = 0;
    for s in sightings {
        assert!(s.at.sigma_m < 1.0, "placed without a pose: {s:?}");
        let at = enu.to_enu(&GeoFix::new(s.at.lat, s.at.lon, s.at.alt).expect("fix"));
        let d = truth[&s.seq]
            .iter()
            .map(|t| (t.x - at.x).hypot(t.y - at.y))
            .fold(f64::INFINITY, f64::min);
        right += usize::from(d < RIGHT_M);
    }
    right
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn people_wait_for_slams_pose_of_their_frame_and_land_where_they_are() {
    let (got, truth, enu) = fly(false).await;
    // Once the map is aligned to the GPS track (a few fixes), every sighting is placed
    // with SLAM's pose of its frame: precise and where a person is.
    let aligned: Vec<&SightingEvent> = got.iter().filter(|s| s.seq > ALIGNED_BY).collect();
    assert!(
        aligned.len() >= 15,
        "{} sightings after frame {ALIGNED_BY} of {}",
        aligned.len(),
        got.len()
    );
    let right = placed_right(&aligned, &truth, &enu);
    assert!(
        right * 10 >= aligned.len() * 9,
        "{right} of {} sightings within {RIGHT_M} m of a person",
        aligned.len()
    );
}

/// A live SLAM that falls behind skips frames: their people are placed with the pose between
/// the tracked frames around them, not left out.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn people_of_frames_slam_skipped_are_placed_between_its_poses() {
    let (got, truth, enu) = fly(true).await;
    let skipped: Vec<&SightingEvent> = got
        .iter()
        .filter(|s| s.seq > ALIGNED_BY && s.seq % 2 == 1)
        .collect();
    assert!(
        skipped.len() >= 8,
        "{} sightings of skipped frames after frame {ALIGNED_BY} of {}",
        skipped.len(),
        got.len()
    );
    let right = placed_right(&skipped, &truth, &enu);
    assert!(
        right * 10 >= skipped.len() * 9,
        "{right} of {} within {RIGHT_M} m of a person",
        skipped.len()
    );
}
