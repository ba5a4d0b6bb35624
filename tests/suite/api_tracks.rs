//! The track endpoints over a real store on both backends: frames run through the real 2D
//! stage (tracking the drone's boxes), are committed with their outputs, and read back over
//! HTTP as JSON and as the MOTChallenge CSV.

use crate::store_support::{frame, new_session, serve};
use groundstation::pipeline::stages::mtdt2d::{external_detections, Mtdt2dStage};
use groundstation::pipeline::{PipelineKind, SessionInfo, Stage, StageContext};
use groundstation::proto::BoxDetection;
use groundstation::store::{Store, TrackStateRecord, TrackUpsert};
use groundstation::store::{TrackKind, TrackState, TrackStatus};
use gs_core::{ColorImage, RgbdFrame};
use reqwest::StatusCode;
use serde_json::Value;
use std::sync::Arc;

const SESSION: &str = "s-tracks";
const FRAMES: u64 = 40;
/// The second person walks out of view after this frame.
const LEAVES_AFTER: u64 = 25;

/// Person A walks right all the time; person B walks left until `LEAVES_AFTER`.
fn boxes(seq: u64) -> Vec<BoxDetection> {
    let s = seq as f32;
    let a = BoxDetection {
        left: 20.0 + 4.0 * s,
        top: 60.0,
        width: 40.0,
        height: 100.0,
        confidence: 0.9,
    };
    let b = BoxDetection {
        left: 500.0 - 4.0 * s,
        top: 200.0,
        width: 40.0,
        height: 100.0,
        confidence: 0.9,
    };
    if seq <= LEAVES_AFTER {
        vec![a, b]
    } else {
        vec![a]
    }
}

/// Runs the 2D stage over the scripted frames and commits every frame with its outputs.
async fn record_session(store: &Store) {
    store
        .create_session(&new_session(SESSION, "drone-2d", 0))
        .await
        .expect("create");
    let info = Arc::new(SessionInfo {
        id: SESSION.into(),
        drone_id: "drone-2d".into(),
        intrinsics: gs_core::Intrinsics::kinect(),
        depth_scale: 5000.0,
        frame_rate: 10.0,
        pipelines: vec![PipelineKind::Mtdt2d],
        store_frames: false,
        detector_2d: None,
        wait_for_perception: false,
        gps_sigma_m: None,
    });
    let mut stage = Mtdt2dStage::new(&info).expect("stage");
    let (w, h) = (640, 480);
    for seq in 1..=FRAMES {
        let f = RgbdFrame {
            seq,
            timestamp_ns: seq as i64,
            color: ColorImage::new(w, h, vec![80; (w * h * 3) as usize]).expect("image"),
            depth: None,
            pose_hint: None,
            gps: None,
            attitude: None,
            height_agl: None,
        };
        let mut ctx = StageContext::new(info.clone());
        ctx.external = external_detections(&boxes(seq));
        stage.process(&f, &mut ctx).expect("process");
        let mut rec = frame(SESSION, seq);
        rec.outputs = ctx.outputs;
        if seq == FRAMES {
            // A 3D track too, to check the 3D state fields are served.
            rec.outputs.tracks.push(TrackUpsert {
                track_id: 7,
                kind: TrackKind::ThreeD,
                status: TrackStatus::Confirmed,
                first_seq: seq,
                last_seq: seq,
                length: 1,
            });
            rec.outputs.track_states.push(TrackStateRecord {
                track_id: 7,
                kind: TrackKind::ThreeD,
                bbox: None,
                velocity: vec![0.1, 0.0, 0.0],
                head: Some([0.5, -0.2, 3.0]),
                head_map: Some([1.5, 0.2, 2.0]),
                state: TrackState::Visible,
                predicted: false,
                keypoints: None,
                posture: None,
                head_pose: None,
                backfill_seq: None,
            });
        }
        store.commit_frames(&[rec]).await.expect("commit");
    }
}

async fn get_json(url: &str) -> (StatusCode, Value) {
    let r = reqwest::get(url).await.expect("request");
    let status = r.status();
    (status, r.json().await.expect("json body"))
}

async fn tracks_endpoints(store: Store) {
    record_session(&store).await;
    let (base, _) = serve(store).await;
    let api = format!("{base}/api/v1/sessions/{SESSION}");

    let (st, list) = get_json(&format!("{api}/tracks?kind=2d")).await;
    assert_eq!(st, StatusCode::OK, "{list}");
    let tracks = list["tracks"].as_array().expect("tracks");
    assert_eq!(tracks.len(), 2, "{list}");
    let a = tracks.iter().find(|t| t["last_seq"] == FRAMES).expect("A");
    let b = tracks.iter().find(|t| t["last_seq"] != FRAMES).expect("B");
    assert_eq!(a["status"], "confirmed");
    assert_eq!(b["last_seq"], LEAVES_AFTER, "B was last seen when it left");
    assert!(matches!(b["status"].as_str(), Some("lost" | "deleted")));
    let first = a["first_seq"].as_u64().expect("first_seq");
    // Confirmed after a few frames, its states from its first frame on are back-filled.
    assert_eq!(first, 1, "the track starts at its first frame");
    assert_eq!(a["length"].as_u64(), Some(FRAMES - first + 1));

    let (_, all) = get_json(&format!("{api}/tracks")).await;
    assert_eq!(all["tracks"].as_array().expect("all").len(), 3);
    // Paged: the second track alone, with its place in the list.
    let (_, page) = get_json(&format!("{api}/tracks?limit=1&offset=1")).await;
    assert_eq!(page["tracks"].as_array().expect("page").len(), 1);
    assert_eq!(page["tracks"][0], all["tracks"][1]);
    assert_eq!(
        page["page"],
        serde_json::json!({"total": 3, "limit": 1, "offset": 1})
    );

    // B's detail carries the states it was predicted through after leaving.
    let b_id = b["track_id"].as_u64().expect("id");
    let (st, detail) = get_json(&format!("{api}/tracks/{b_id}?kind=2d")).await;
    assert_eq!(st, StatusCode::OK, "{detail}");
    let states = detail["states"].as_array().expect("states");
    assert!(states.iter().any(|s| s["predicted"] == true), "{detail}");
    let (_, two) = get_json(&format!("{api}/tracks/{b_id}?kind=2d&limit=2&offset=1")).await;
    assert_eq!(two["states"].as_array().expect("states").len(), 2);
    assert_eq!(two["states"][0], states[1]);
    assert_eq!(two["page"]["total"].as_u64(), Some(states.len() as u64));
    let seen = states.iter().filter(|s| s["predicted"] == false).count() as u64;
    assert_eq!(
        seen,
        LEAVES_AFTER - b["first_seq"].as_u64().expect("first") + 1
    );
    assert_eq!(states[0]["bbox"]["w"].as_f64().map(f64::round), Some(40.0));

    let (st, three) = get_json(&format!("{api}/tracks/7")).await;
    assert_eq!(st, StatusCode::OK, "{three}");
    assert_eq!(three["track"]["kind"], "3d");
    let s = &three["states"][0];
    assert_eq!(s["seq"], FRAMES);
    assert_eq!(s["head"], serde_json::json!([0.5, -0.2, 3.0]));
    assert_eq!(s["head_map"], serde_json::json!([1.5, 0.2, 2.0]));
    assert_eq!(s["velocity"].as_array().map(Vec::len), Some(3));

    // MOTChallenge CSV: frame = seq, boxes where the people were, no predicted tail.
    let r = reqwest::get(format!("{api}/tracks.csv"))
        .await
        .expect("csv");
    assert_eq!(r.status(), StatusCode::OK);
    let ct = r.headers()["content-type"].to_str().expect("ct").to_owned();
    assert!(ct.starts_with("text/csv"), "{ct}");
    let csv = r.text().await.expect("body");
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    assert!(rows.iter().all(|r| r.len() == 10 && r[7..] == [-1.0; 3]));
    let a_id = a["track_id"].as_f64().expect("id");
    let a_rows: Vec<_> = rows.iter().filter(|r| r[1] == a_id).collect();
    assert_eq!(a_rows.len() as u64, FRAMES - first + 1);
    for r in &a_rows {
        let truth = 20.0 + 4.0 * r[0];
        assert!(
            (r[2] - truth).abs() < 4.0,
            "A at frame {}: {} vs {truth}",
            r[0],
            r[2]
        );
    }
    let b_last = rows
        .iter()
        .filter(|r| r[1] == b_id as f64)
        .map(|r| r[0])
        .fold(0.0, f64::max);
    assert_eq!(
        b_last, LEAVES_AFTER as f64,
        "predicted tail is not reported"
    );
    assert!(
        rows.windows(2).all(|w| w[0][0] <= w[1][0]),
        "ordered by frame"
    );

    // Errors.
    let (st, e) = get_json(&format!("{base}/api/v1/sessions/nope/tracks")).await;
    assert_eq!(
        (st, e["error"]["code"].as_str()),
        (StatusCode::NOT_FOUND, Some("not_found"))
    );
    let (st, _) = get_json(&format!("{base}/api/v1/sessions/nope/tracks.csv")).await;
    assert_eq!(st, StatusCode::NOT_FOUND);
    let (st, e) = get_json(&format!("{api}/tracks/abc")).await;
    assert_eq!(st, StatusCode::BAD_REQUEST, "{e}");
    assert!(e["error"]["message"]
        .as_str()
        .expect("msg")
        .contains("track_id"));
    let (st, _) = get_json(&format!("{api}/tracks/999")).await;
    assert_eq!(st, StatusCode::NOT_FOUND);
    let (st, _) = get_json(&format!("{api}/tracks/7?kind=2d")).await;
    assert_eq!(st, StatusCode::NOT_FOUND, "track 7 is 3D only");
    let (st, _) = get_json(&format!("{api}/tracks?kind=4d")).await;
    assert_eq!(st, StatusCode::BAD_REQUEST);
}

on_both!(tracks_endpoints);
