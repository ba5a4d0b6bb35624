//! Stage outputs on both backends: detections, tracks, track states, keyframes, edges round-trip.

use crate::store_support::{frame, new_session};
use groundstation::store::{
    DetectionRecord, EdgeKind, EdgeRecord, FrameQuery, KeyframeFeatures, KeyframeRecord,
    SlamOutputs, StageOutputs, Store, TrackKind, TrackState, TrackStateRecord, TrackStatus,
    TrackUpsert, TrackingState,
};
use gs_mtdt::head_pose::HeadPose;
use gs_mtdt::posture::Posture;
use gs_mtdt::skeleton::Keypoint;

fn outputs(seq: u64) -> StageOutputs {
    StageOutputs {
        detections: vec![
            DetectionRecord {
                kind: TrackKind::TwoD,
                source: "mog2".into(),
                bbox: Some(gs_core::BBox::new(10.5, 20.25, 30.0, 60.0)),
                position: None,
                confidence: 0.75,
                attrs: serde_json::json!({"area": 1800, "cues": ["motion"]}),
            },
            DetectionRecord {
                kind: TrackKind::ThreeD,
                source: "people3d".into(),
                bbox: None,
                position: Some([0.5, -1.25, 3.0]),
                confidence: -0.5,
                attrs: serde_json::json!({}),
            },
        ],
        tracks: vec![TrackUpsert {
            track_id: 7,
            kind: TrackKind::TwoD,
            status: if seq < 3 {
                TrackStatus::Tentative
            } else {
                TrackStatus::Confirmed
            },
            first_seq: seq,
            last_seq: seq,
            length: seq,
        }],
        track_states: vec![TrackStateRecord {
            track_id: 7,
            kind: TrackKind::TwoD,
            bbox: Some(gs_core::BBox::new(1.0, 2.0, 3.0, 4.0 + seq as f64)),
            velocity: vec![0.5, -0.25],
            head: Some([0.1, 0.2, 2.5]),
            head_map: if seq == 2 {
                Some([5.0, 6.0, 1.7])
            } else {
                None
            },
            state: TrackState::Visible,
            predicted: seq == 3,
            // A skeleton on frame 2 (one keypoint lifted to 3D), its posture carried to 3.
            keypoints: (seq == 2).then(|| {
                vec![
                    Keypoint {
                        name: "neck".into(),
                        x: 1.5,
                        y: 2.25,
                        xyz: Some([0.1, -0.4, 2.5]),
                        confidence: 0.75,
                    },
                    Keypoint {
                        name: "left_ankle".into(),
                        x: 2.0,
                        y: 7.5,
                        xyz: None,
                        confidence: 0.5,
                    },
                ]
            }),
            posture: (seq >= 2).then_some(Posture::Lying),
            head_pose: (seq == 2).then(|| HeadPose {
                position: [0.1, -0.5, 2.4],
                facing: [0.0, 0.0, -1.0],
                yaw_deg: Some(-3.5),
                pitch_deg: None,
            }),
            backfill_seq: None,
        }],
        keyframe: (seq != 2).then(|| KeyframeRecord {
            kf_id: seq * 10,
            pose: [
                seq as f64,
                0.0,
                0.0,
                0.0,
                0.0,
                std::f64::consts::FRAC_1_SQRT_2,
                std::f64::consts::FRAC_1_SQRT_2,
            ],
            color_jpeg: vec![0xff, 0xd8, seq as u8],
            depth_png: vec![0x89, b'P', b'N', b'G', seq as u8],
            features: vec![seq as u8; 16],
        }),
        edges: if seq == 3 {
            vec![EdgeRecord {
                from_kf: 10,
                to_kf: 30,
                kind: EdgeKind::Odometry,
                relative: [1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0],
                information: (0..36).map(f64::from).collect(),
            }]
        } else {
            Vec::new()
        },
        pose: Some([seq as f64, 1.0, 2.0, 0.0, 0.0, 0.0, 1.0]),
        tracking_state: Some(TrackingState::Ok),
        ..Default::default()
    }
}

async fn outputs_round_trip(store: Store) {
    store
        .create_session(&new_session("s", "d", 0))
        .await
        .expect("create");
    let frames: Vec<_> = (1..=3)
        .map(|seq| {
            let mut f = frame("s", seq);
            f.outputs = outputs(seq);
            f
        })
        .collect();
    store.commit_frames(&frames).await.expect("commit");
    // A duplicate's outputs are ignored: nothing below may appear twice.
    let mut dup = frame("s", 2);
    dup.outputs = outputs(2);
    store.commit_frames(&[dup]).await.expect("commit dup");

    let all = FrameQuery {
        from_seq: None,
        to_seq: None,
        limit: 100,
    };
    let dets = store.list_detections("s", &all).await.expect("detections");
    assert_eq!(dets.len(), 6);
    for (i, d) in dets.iter().enumerate() {
        assert_eq!(d.seq, 1 + i as u64 / 2);
        assert_eq!(d.detection, outputs(d.seq).detections[i % 2]);
    }
    let some = FrameQuery {
        from_seq: Some(2),
        to_seq: Some(2),
        limit: 100,
    };
    assert_eq!(
        store
            .list_detections("s", &some)
            .await
            .expect("range")
            .len(),
        2
    );

    let tracks = store.list_tracks("s").await.expect("tracks");
    assert_eq!(
        tracks,
        vec![TrackUpsert {
            track_id: 7,
            kind: TrackKind::TwoD,
            status: TrackStatus::Confirmed,
            first_seq: 1,
            last_seq: 3,
            length: 3
        }],
        "upserted: first_seq kept, the rest from the latest frame"
    );

    let states = store
        .list_track_states("s", TrackKind::TwoD, 7)
        .await
        .expect("states");
    assert_eq!(states.iter().map(|s| s.seq).collect::<Vec<_>>(), [1, 2, 3]);
    for s in &states {
        assert_eq!(s.state, outputs(s.seq).track_states[0]);
    }
    assert!(store
        .list_track_states("s", TrackKind::ThreeD, 7)
        .await
        .expect("states")
        .is_empty());
    // Each track's latest skeleton: frame 2's, with its keypoints as stored.
    let latest = store.latest_skeletons("s").await.expect("skeletons");
    assert_eq!(latest.len(), 1);
    assert_eq!(latest[0].seq, 2);
    assert_eq!(latest[0].state, outputs(2).track_states[0]);

    let kfs = store.list_keyframes("s").await.expect("keyframes");
    assert_eq!(
        kfs.iter()
            .map(|k| (k.kf_id, k.seq, k.map_version))
            .collect::<Vec<_>>(),
        [(10, 1, 0), (30, 3, 0)]
    );
    assert_eq!(kfs[1].pose, outputs(3).keyframe.expect("kf").pose);
    let kf = store
        .get_keyframe("s", 30)
        .await
        .expect("kf")
        .expect("present");
    assert_eq!(kf, outputs(3).keyframe.expect("kf"));
    assert!(store.get_keyframe("s", 20).await.expect("kf").is_none());

    assert_eq!(
        store.list_edges("s").await.expect("edges"),
        outputs(3).edges
    );
    let meta = store.list_frames("s", &all).await.expect("frames");
    assert_eq!(meta[2].pose, outputs(3).pose);
}
on_both!(outputs_round_trip);

/// A 2D state of track 9 in `state` (`backfill_seq` set: it belongs to that earlier frame).
fn state_9(
    state: TrackState,
    predicted: bool,
    x: f64,
    backfill_seq: Option<u64>,
) -> TrackStateRecord {
    TrackStateRecord {
        track_id: 9,
        kind: TrackKind::TwoD,
        bbox: Some(gs_core::BBox::new(x, 5.0, 20.0, 50.0)),
        velocity: vec![1.0, 0.0],
        head: None,
        head_map: None,
        state,
        predicted,
        keypoints: None,
        posture: None,
        head_pose: None,
        backfill_seq,
    }
}

/// States a stage learns late are stored with the earlier frame's seq, and a late state
/// replaces what that frame stored for the same track (a prediction re-detection confirmed).
async fn backfilled_states_land_on_their_frames(store: Store) {
    store
        .create_session(&new_session("b", "d", 0))
        .await
        .expect("create");
    let mut f1 = frame("b", 1);
    f1.outputs.detections = outputs(1).detections;
    let mut f2 = frame("b", 2);
    f2.outputs.track_states = vec![state_9(TrackState::Predicted, true, 2.0, None)];
    store.commit_frames(&[f1, f2]).await.expect("commit 1-2");
    let mut f3 = frame("b", 3);
    f3.outputs.track_states = vec![
        state_9(TrackState::Tentative, false, 1.0, Some(1)),
        state_9(TrackState::Bridged, true, 2.5, Some(2)),
        state_9(TrackState::Visible, false, 3.0, None),
    ];
    store.commit_frames(&[f3]).await.expect("commit 3");

    let states = store
        .list_track_states("b", TrackKind::TwoD, 9)
        .await
        .expect("states");
    let got: Vec<(u64, &str, f64)> = states
        .iter()
        .map(|s| {
            let b = s.state.bbox.expect("box");
            (s.seq, s.state.state.as_str(), b.x)
        })
        .collect();
    assert_eq!(
        got,
        [
            (1, "tentative", 1.0),
            (2, "bridged", 2.5),
            (3, "visible", 3.0)
        ]
    );
    assert!(states[1].state.predicted && !states[0].state.predicted);
    assert!(states.iter().all(|s| s.state.backfill_seq.is_none()));
}
on_both!(backfilled_states_land_on_their_frames);

/// Features the SLAM backend extracts after a keyframe's row was stored fill that row, from a
/// later frame or as late outputs; other keyframes keep theirs.
async fn keyframe_features_fill_stored_rows(store: Store) {
    store
        .create_session(&new_session("k", "d", 0))
        .await
        .expect("create");
    let mut f1 = frame("k", 1);
    f1.outputs.keyframe = outputs(1).keyframe.map(|k| KeyframeRecord {
        features: Vec::new(),
        ..k
    });
    let mut f3 = frame("k", 3);
    f3.outputs.keyframe = outputs(3).keyframe;
    store.commit_frames(&[f1, f3]).await.expect("commit 1, 3");
    let features = |kf_id: u64, b: u8| KeyframeFeatures {
        kf_id,
        features: vec![b; 8],
    };
    let mut f4 = frame("k", 4);
    f4.outputs.slam.keyframe_features = vec![features(10, 0xaa)];
    store.commit_frames(&[f4]).await.expect("commit 4");
    let got = |kf| {
        let store = store.clone();
        async move {
            store
                .get_keyframe("k", kf)
                .await
                .expect("kf")
                .expect("present")
                .features
        }
    };
    assert_eq!(got(10).await, vec![0xaa; 8]);
    assert_eq!(got(30).await, outputs(3).keyframe.expect("kf").features);
    let late = StageOutputs {
        slam: SlamOutputs {
            keyframe_features: vec![features(30, 0xbb)],
            ..Default::default()
        },
        ..Default::default()
    };
    store
        .commit_late_outputs("k", 4, chrono::Utc::now(), &late)
        .await
        .expect("late");
    assert_eq!(got(30).await, vec![0xbb; 8]);
    assert_eq!(got(10).await, vec![0xaa; 8]);
}
on_both!(keyframe_features_fill_stored_rows);

/// Late outputs of one session committed while another session's frames are being committed:
/// none is refused (SQLite's writer lock is taken when each transaction begins, so a
/// transaction that reads before it writes waits its turn instead of failing as "database is
/// locked" when another writer committed since its read).
async fn late_outputs_beside_another_sessions_frames_are_all_stored(store: Store) {
    const ROUNDS: u64 = 60;
    for id in ["busy", "late"] {
        store
            .create_session(&new_session(id, "d", 0))
            .await
            .expect("create");
    }
    store
        .commit_frames(&[frame("late", 1)])
        .await
        .expect("frame");
    let frames = {
        let store = store.clone();
        tokio::spawn(async move {
            for seq in 1..=ROUNDS {
                store.commit_frames(&[frame("busy", seq)]).await?;
            }
            Ok::<(), groundstation::Error>(())
        })
    };
    let late = {
        let store = store.clone();
        tokio::spawn(async move {
            for i in 1..=ROUNDS {
                let late = StageOutputs {
                    tracks: vec![TrackUpsert {
                        track_id: i,
                        kind: TrackKind::ThreeD,
                        status: TrackStatus::Deleted,
                        first_seq: 1,
                        last_seq: 1,
                        length: 1,
                    }],
                    ..Default::default()
                };
                store
                    .commit_late_outputs("late", 1, chrono::Utc::now(), &late)
                    .await?;
            }
            Ok::<(), groundstation::Error>(())
        })
    };
    frames.await.expect("join").expect("frames");
    late.await.expect("join").expect("late outputs");
    let tracks = store.list_tracks("late").await.expect("tracks");
    assert_eq!(tracks.len() as u64, ROUNDS);
}
on_both!(late_outputs_beside_another_sessions_frames_are_all_stored);
