//! End to end over the real binary: streamed frames are stored and REST shows the counts;
//! bad input gets its ack or status with a reason while other sessions go on.

use crate::e2e_support::*;
use groundstation::proto::{self, AckStatus};
use tonic::Code;

const W: u32 = 64;
const H: u32 = 48;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn streamed_frames_are_stored_and_rest_shows_the_counts() {
    for db in databases("e2e_counts").await {
        let srv = Server::start(&db.url, &[]);
        let mut c = srv.client().await;
        let id = open(&mut c, W, H).await;
        let acks = stream(&mut c, frames(&id, 1, 20, W, H))
            .await
            .expect("stream");
        assert_eq!(
            acks.iter().map(|a| a.seq).collect::<Vec<_>>(),
            (1..=20).collect::<Vec<_>>()
        );
        assert!(
            statuses(&acks).iter().all(|s| *s == AckStatus::AckStored),
            "{}",
            db.backend
        );
        // Acked = committed: REST lists every frame right away.
        assert_eq!(srv.frame_seqs(&id).await, (1..=20).collect::<Vec<_>>());
        let closed = c
            .close_session(proto::CloseSessionRequest {
                session_id: id.clone(),
            })
            .await
            .expect("close")
            .into_inner();
        assert_eq!((closed.frames_received, closed.frames_stored), (20, 20));
        let s = srv.session(&id).await;
        assert_eq!(s["status"], "closed");
        assert_eq!(s["drone_id"], "test-drone");
        assert_eq!(s["frames_received"], 20);
        assert_eq!(s["frames_stored"], 20);
        assert_eq!(s["frames_rejected"], 0);
        assert_eq!(s["intrinsics"]["width"], W);
        assert!(s["detector_2d"].is_null(), "default detector: {s}");
        // The 2D detector is chosen per session and kept with it.
        let chosen = c
            .open_session(proto::OpenSessionRequest {
                detector_2d: proto::PersonDetector::UpperBody as i32,
                ..open_req(W, H)
            })
            .await
            .expect("open upper body")
            .into_inner()
            .session_id;
        assert_eq!(srv.session(&chosen).await["detector_2d"], "upper_body");
        let list = srv.get_json("/api/v1/sessions").await;
        let ids: Vec<&str> = list["sessions"]
            .as_array()
            .expect("sessions")
            .iter()
            .filter_map(|s| s["id"].as_str())
            .collect();
        assert!(
            ids.contains(&id.as_str()) && ids.contains(&chosen.as_str()),
            "{ids:?}"
        );
        // A closed session refuses streams and resumes.
        let e = stream(&mut c, frames(&id, 21, 21, W, H))
            .await
            .expect_err("closed");
        assert_eq!(e.code(), Code::FailedPrecondition, "{e}");
        let e = c
            .open_session(proto::OpenSessionRequest {
                resume_session_id: Some(id.clone()),
                ..open_req(W, H)
            })
            .await
            .expect_err("closed");
        assert_eq!(e.code(), Code::FailedPrecondition);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn real_tum_keyframes_replay_and_rest_agrees() {
    let dir = groundstation::cli::replay::shared_data().join("tum-fr3-cabinet-keyframes");
    if !dir.exists() {
        eprintln!("note: {} absent, skipping", dir.display());
        return;
    }
    for db in databases("e2e_tum").await {
        let srv = Server::start(&db.url, &[]);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_groundstation"))
            .args([
                "replay",
                dir.to_str().expect("utf8"),
                "--server",
                &srv.grpc,
                "--fast",
                "--store-frames",
            ])
            .output()
            .expect("replay");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let id = text
            .lines()
            .find_map(|l| l.strip_prefix("session "))
            .expect("replay prints the session id")
            .trim()
            .to_string();
        assert!(
            text.contains("stored 58 duplicate 0 dropped 0 rejected 0"),
            "{text}"
        );
        let s = srv.session(&id).await;
        assert_eq!(
            (s["frames_received"].as_u64(), s["frames_stored"].as_u64()),
            (Some(58), Some(58))
        );
        assert_eq!(s["intrinsics"]["fx"], 535.4);
        assert_eq!(s["depth_scale"], 5000.0);
        let f = srv
            .get_json(&format!("/api/v1/sessions/{id}/frames?limit=100"))
            .await;
        let frames = f["frames"].as_array().expect("frames");
        assert_eq!(frames.len(), 58);
        // Line 2 of truth_cam_poses.txt is frame 2's capture time.
        assert_eq!(frames[1]["timestamp_ns"], 1_341_841_279_510_700_000i64);
        assert!(frames
            .iter()
            .all(|f| f["has_depth"] == true && f["has_color_blob"] == true));
    }
}

fn bad_frames(id: &str) -> Vec<(proto::Frame, &'static str)> {
    let good = |s| groundstation::ingest::synth::rgbd_frame(id, s, W, H);
    let mut v = vec![];
    let mut f = good(2);
    f.color.as_mut().expect("c").data = b"garbage".to_vec();
    v.push((f, "undecodable colour JPEG"));
    let mut f = good(3);
    f.depth = Some(
        groundstation::ingest::synth::rgbd_frame(id, 3, W * 2, H)
            .depth
            .expect("d"),
    );
    v.push((f, "depth size 128x48 does not match"));
    let mut f = good(4);
    f.depth.as_mut().expect("d").encoding = proto::Encoding::Jpeg as i32;
    v.push((f, "wrong encoding for depth"));
    let mut f = good(5);
    f.color.as_mut().expect("c").data.clear();
    v.push((f, "empty data"));
    let mut f = good(6);
    f.seq = 0;
    v.push((f, "seq 0"));
    let mut f = good(7);
    f.depth.as_mut().expect("d").data.truncate(30);
    v.push((f, "undecodable depth PNG"));
    let mut f = good(8);
    f.seq = (1 << 63) + 5;
    v.push((f, "over the largest seq"));
    let b = proto::BoxDetection {
        left: 1.0,
        top: 1.0,
        width: 5.0,
        height: 9.0,
        confidence: 0.5,
    };
    let mut f = good(9);
    f.detections = vec![b; 1001];
    v.push((f, "1001 drone boxes, over the limit of 1000"));
    let mut f = good(10);
    f.detections = vec![proto::BoxDetection {
        width: f32::NAN,
        ..b
    }];
    v.push((f, "drone box 0 is not finite"));
    v
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_input_gets_reasons_and_sessions_go_on() {
    for db in databases("e2e_bad").await {
        let srv = Server::start(
            &db.url,
            &[
                ("GS_MAX_PIXELS", "100000"),
                ("GS_MAX_FRAME_BYTES", "2000000"),
            ],
        );
        let mut c = srv.client().await;
        // Stream-level statuses.
        let mut nan = open_req(W, H);
        nan.intrinsics.as_mut().expect("k").fx = f64::NAN;
        let e = c.open_session(nan).await.expect_err("NaN");
        assert_eq!(e.code(), Code::InvalidArgument);
        assert!(e.message().contains("fx"), "{}", e.message());
        let mut zero = open_req(W, H);
        zero.intrinsics.as_mut().expect("k").width = 0;
        assert_eq!(
            c.open_session(zero).await.expect_err("0").code(),
            Code::InvalidArgument
        );
        let bad_detector = proto::OpenSessionRequest {
            detector_2d: 99,
            ..open_req(W, H)
        };
        let e = c.open_session(bad_detector).await.expect_err("detector");
        assert_eq!(e.code(), Code::InvalidArgument);
        assert!(e.message().contains("detector_2d"), "{}", e.message());
        let mut neg = open_req(W, H);
        neg.depth_scale = -1.0;
        assert_eq!(
            c.open_session(neg).await.expect_err("neg").code(),
            Code::InvalidArgument
        );
        let mut far = open_req(W, H);
        far.intrinsics.as_mut().expect("k").cx = 1e300;
        let e = c.open_session(far).await.expect_err("cx");
        assert_eq!(e.code(), Code::InvalidArgument);
        assert!(
            e.message().contains("cx 1e300 is outside"),
            "{}",
            e.message()
        );
        let mut long = open_req(W, H);
        long.intrinsics.as_mut().expect("k").fx = 1e9;
        let e = c.open_session(long).await.expect_err("fx");
        assert!(
            e.message().contains("fx 1000000000.0 is over"),
            "{}",
            e.message()
        );
        let mut warped = open_req(W, H);
        warped.intrinsics.as_mut().expect("k").distortion = vec![0.0, 1e6];
        let e = c.open_session(warped).await.expect_err("distortion");
        assert!(e.message().contains("distortion"), "{}", e.message());
        let odd_id = proto::OpenSessionRequest {
            drone_id: "drone/../7".into(),
            ..open_req(W, H)
        };
        let e = c.open_session(odd_id).await.expect_err("drone id");
        assert_eq!(e.code(), Code::InvalidArgument);
        assert!(
            e.message().contains("drone_id may only hold"),
            "{}",
            e.message()
        );
        let unknown = proto::OpenSessionRequest {
            resume_session_id: Some("nope".into()),
            ..open_req(W, H)
        };
        assert_eq!(
            c.open_session(unknown).await.expect_err("unknown").code(),
            Code::NotFound
        );
        let e = stream(&mut c, frames("no-such-session", 1, 1, W, H))
            .await
            .expect_err("unknown");
        assert_eq!(e.code(), Code::NotFound);

        // Two sessions at once: one gets bad frames among good ones, the other only good ones.
        let bad_id = open(&mut c, W, H).await;
        let other = open(&mut c, W, H).await;
        let mut batch = frames(&bad_id, 1, 1, W, H);
        let cases = bad_frames(&bad_id);
        batch.extend(cases.iter().map(|(f, _)| f.clone()));
        let mut big = groundstation::ingest::synth::rgbd_frame(&bad_id, 11, 640, 480);
        big.depth = None;
        batch.push(big);
        batch.extend(frames(&bad_id, 12, 13, W, H));
        let mut c2 = srv.client().await;
        let (bad_acks, good_acks) = tokio::join!(
            stream(&mut c, batch),
            stream(&mut c2, frames(&other, 1, 10, W, H))
        );
        let bad_acks = bad_acks.expect("stream goes on");
        assert_eq!(bad_acks.len(), cases.len() + 4, "every frame gets one ack");
        let st = statuses(&bad_acks);
        assert_eq!(st[0], AckStatus::AckStored);
        for (i, (_, reason)) in cases.iter().enumerate() {
            let a = &bad_acks[i + 1];
            assert_eq!(st[i + 1], AckStatus::AckRejected, "case {reason}");
            assert!(
                a.reason.contains(reason),
                "want {reason:?}, got {:?}",
                a.reason
            );
        }
        let over = &bad_acks[cases.len() + 1];
        assert_eq!(st[cases.len() + 1], AckStatus::AckRejected);
        assert!(over.reason.contains("over the limit"), "{}", over.reason);
        assert_eq!(
            &st[cases.len() + 2..],
            &[AckStatus::AckStored, AckStatus::AckStored]
        );
        assert!(statuses(&good_acks.expect("other"))
            .iter()
            .all(|s| *s == AckStatus::AckStored));

        let r = c
            .close_session(proto::CloseSessionRequest {
                session_id: bad_id.clone(),
            })
            .await
            .expect("close")
            .into_inner();
        // The good frames, the bad cases and the oversize one.
        let rejected = cases.len() as u64 + 1;
        assert_eq!(
            (r.frames_received, r.frames_stored, r.frames_rejected),
            (rejected + 3, 3, rejected)
        );
        let s = srv.session(&bad_id).await;
        assert_eq!(
            (s["frames_rejected"].as_u64(), s["frames_stored"].as_u64()),
            (Some(rejected), Some(3))
        );
        assert_eq!(srv.frame_seqs(&bad_id).await, vec![1, 12, 13]);
        assert_eq!(srv.frame_seqs(&other).await, (1..=10).collect::<Vec<_>>());
    }
}
