//! A colour-only drone on the SAR map over the real binary: flying 20 m up over the aerial
//! validation field (nothing was tuned on it), it sends JPEG frames without depth, its GNSS
//! fixes (1.5 m), its gimbal's attitude, its height above ground and its onboard detector's
//! boxes; the 2D stage tracks the boxes and places each person where the ray through their
//! feet meets the ground. Every person it saw long enough is a find within metres of where
//! they are (not at the drone), and a frame with an attitude out of range is stored without
//! it, the ack saying why.

use crate::e2e_support::*;
use groundstation::ingest::synth::{colour_only_frame, proto_intrinsics};
use groundstation::proto::{self, AckStatus};
use gs_core::BBox;
use gs_core::GeoFix;
use gs_geo::EnuFrame;
use gs_sim::{aerial_geo, OnboardDetector, SimConfig, Simulator};
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// Frames streamed (4 s of the orbit).
const FRAMES: usize = 120;
/// A person the onboard detector reported on this many frames must be on the map.
const MIN_DETECTED: usize = 30;
/// How far a find may be from the person (the target for 20-30 m is 3 m RMS).
const MAX_ERROR_M: f64 = 4.0;

fn origin() -> GeoFix {
    GeoFix::new(46.62, 8.03, 1500.0).expect("fix")
}

#[tokio::test]
async fn a_colour_only_drone_places_people_on_the_ground_from_20_m() {
    let cfg = SimConfig::aerial_b().with_geo(aerial_geo(origin()));
    let sim = Simulator::new(cfg.clone()).expect("sim");
    let det = OnboardDetector::default();
    let mut frames = Vec::new();
    // Per person: frames the onboard detector saw them, and where they are (on the ground).
    let mut seen: BTreeMap<u64, (usize, Vector3<f64>)> = BTreeMap::new();
    for i in 0..FRAMES {
        let mut f = sim.render(i).expect("render");
        let frame = colour_only_frame(&mut f, &det, i);
        let boxes: Vec<BBox> = frame
            .detections
            .iter()
            .map(|d| {
                let v = |x: f32| f64::from(x);
                BBox::new(v(d.left), v(d.top), v(d.width), v(d.height))
            })
            .collect();
        for p in &f.people {
            let Some(b) = p.bbox else { continue };
            if boxes.iter().any(|d| d.iou(&b) > 0.3) {
                let e = seen
                    .entry(p.id)
                    .or_insert((0, Vector3::from(p.ground_world)));
                e.0 += 1;
                e.1 = Vector3::from(p.ground_world);
            }
        }
        assert!(frame.depth.is_none() && frame.camera_attitude.is_some());
        assert!(frame.height_above_ground_m.is_some());
        frames.push(frame);
    }
    // A gimbal that reports garbage once: the frame is kept, its attitude is not.
    let bad_seq = 5;
    if let Some(a) = frames[bad_seq - 1].camera_attitude.as_mut() {
        a.pitch_deg = -95.0;
    }
    let srv = Server::start("sqlite::memory:", &[("GS_QUEUE_LEN", "256")]);
    let mut c = srv.client().await;
    let id = c
        .open_session(proto::OpenSessionRequest {
            drone_id: "aerial-drone".into(),
            intrinsics: Some(proto_intrinsics(&cfg.intrinsics)),
            depth_scale: cfg.depth_scale,
            frame_rate: cfg.fps as f32,
            pipelines: vec![proto::Pipeline::Mtdt2d as i32],
            wait_for_perception: Some(true),
            gps_sigma_m: Some(1.5),
            ..Default::default()
        })
        .await
        .expect("open")
        .into_inner()
        .session_id;
    let acks = stream(&mut c, for_session(&frames, &id))
        .await
        .expect("stream");
    assert!(
        statuses(&acks).iter().all(|s| *s == AckStatus::AckStored),
        "{acks:?}"
    );
    let bad = acks.iter().find(|a| a.seq == bad_seq as u64).expect("ack");
    assert!(
        bad.reason.contains("camera_attitude") && bad.reason.contains("-95"),
        "{}",
        bad.reason
    );
    wait_processed(&srv, &id, "mtdt2d", FRAMES as u64).await;
    // The search map takes sightings off the event bus: give it a moment.
    let mut finds = Vec::new();
    for _ in 0..100 {
        let list = srv.get_json("/api/v1/finds").await;
        finds = list["finds"].as_array().cloned().unwrap_or_default();
        if finds.len() >= seen.values().filter(|s| s.0 >= MIN_DETECTED).count() {
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }
    let enu = EnuFrame::new(origin());
    let at: Vec<(Vector3<f64>, f64)> = finds
        .iter()
        .map(|f| {
            let g = GeoFix::new(
                f["lat"].as_f64().expect("lat"),
                f["lon"].as_f64().expect("lon"),
                f["alt"].as_f64().expect("alt"),
            )
            .expect("fix");
            (enu.to_enu(&g), f["sigma_m"].as_f64().expect("sigma"))
        })
        .collect();
    let checked = seen.values().filter(|s| s.0 >= MIN_DETECTED).count();
    assert!(
        checked >= 3,
        "only {checked} people seen long enough: {seen:?}"
    );
    let drone = sim.pose(FRAMES - 1).translation.vector;
    for (pid, (n, truth)) in seen.iter().filter(|(_, s)| s.0 >= MIN_DETECTED) {
        let (d, sigma) = at
            .iter()
            .map(|(p, s)| ((p - truth).xy().norm(), *s))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap_or((f64::INFINITY, 0.0));
        assert!(
            d <= MAX_ERROR_M,
            "person {pid} (detected on {n} frames) at {truth}: nearest find {d:.1} m away; \
             finds {at:?}"
        );
        // Stated honestly: a consumer GNSS and a gimbal give metres, not centimetres.
        assert!(sigma > 1.0 && sigma < 4.0, "sigma {sigma}");
    }
    // People are placed where they are, not under the drone (20 m from most of them).
    let near_drone = at
        .iter()
        .filter(|(p, _)| (p - drone).xy().norm() < 2.0)
        .count();
    assert_eq!(near_drone, 0, "finds at the drone: {at:?}");
    assert!(
        finds.len() <= seen.len() + 2,
        "{} finds for {} people",
        finds.len(),
        seen.len()
    );
    assert!(finds
        .iter()
        .all(|f| f["drones"] == serde_json::json!(["aerial-drone"])));
}
