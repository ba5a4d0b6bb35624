//! Server-Sent Events: a session's subscriber gets its events and no other session's.

use crate::store_support::{new_session, serve};
use futures::StreamExt;
use groundstation::pipeline::events::{EventBody, FrameEvent};
use groundstation::pipeline::track_events::{TrackChange, TrackEvent};
use groundstation::store::{Store, TrackKind, TrackState};
use std::time::Duration;

/// Generous bound on waiting for the server side of the subscription (not a timing target).
const WAIT: Duration = Duration::from_secs(20);

/// A "frame" event of frame `seq`.
fn frame_event(seq: u64) -> EventBody {
    EventBody::Frame(FrameEvent {
        seq,
        tracks: 0,
        people: 0,
        keyframe: false,
        tracks_seq: 0,
        people_seq: 0,
        pose_seq: 0,
    })
}

async fn events_are_filtered_by_session(store: Store) {
    store
        .create_session(&new_session("mine", "d", 0))
        .await
        .expect("create");
    store
        .create_session(&new_session("other", "d", 1))
        .await
        .expect("create");
    let (base, state) = serve(store).await;

    let r = reqwest::get(format!("{base}/api/v1/sessions/nope/events"))
        .await
        .expect("request");
    assert_eq!(r.status(), reqwest::StatusCode::NOT_FOUND);

    let r = reqwest::get(format!("{base}/api/v1/sessions/mine/events"))
        .await
        .expect("request");
    assert_eq!(r.status(), reqwest::StatusCode::OK);
    assert!(r.headers()["content-type"]
        .to_str()
        .expect("ct")
        .starts_with("text/event-stream"));
    tokio::time::timeout(WAIT, async {
        while state.events.subscribers() == 0 {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    })
    .await
    .expect("subscribed");

    state.events.emit("other", frame_event(99));
    state.events.emit(
        "mine",
        EventBody::Track(TrackEvent {
            change: TrackChange::Created,
            kind: TrackKind::TwoD,
            track_id: 3,
            seq: 1,
            bbox: Some(gs_core::BBox::new(1.0, 2.0, 3.0, 4.0)),
            velocity: vec![0.0, 0.0],
            head: None,
            state: TrackState::Visible,
            posture: Some(gs_mtdt::posture::Posture::Sitting),
        }),
    );
    state.events.emit("mine", frame_event(2));

    let mut body = String::new();
    let mut stream = r.bytes_stream();
    tokio::time::timeout(WAIT, async {
        while body.matches("\n\n").count() < 2 || !body.contains("\"seq\":2") {
            let chunk = stream.next().await.expect("stream open").expect("chunk");
            body.push_str(&String::from_utf8_lossy(&chunk));
        }
    })
    .await
    .expect("events arrive");
    assert!(body.contains("event: track"), "{body}");
    assert!(body.contains("\"track_id\":3"), "{body}");
    // The one box shape of every response.
    assert!(
        body.contains("\"bbox\":{\"x\":1.0,\"y\":2.0,\"w\":3.0,\"h\":4.0}"),
        "{body}"
    );
    assert!(body.contains("\"posture\":\"sitting\""), "{body}");
    assert!(body.contains("event: frame"), "{body}");
    assert!(
        !body.contains("\"seq\":99"),
        "another session's event leaked: {body}"
    );
    assert!(
        body.find("event: track") < body.find("event: frame"),
        "in order: {body}"
    );
}
on_both!(events_are_filtered_by_session);

use crate::e2e_support;

/// Two people the drone boxes itself, walking towards each other (seq from 1).
fn drone_boxes(seq: u64) -> Vec<groundstation::proto::BoxDetection> {
    let s = seq as f32;
    vec![
        groundstation::proto::BoxDetection {
            left: 10.0 + 4.0 * s,
            top: 40.0,
            width: 30.0,
            height: 80.0,
            confidence: 0.9,
        },
        groundstation::proto::BoxDetection {
            left: 270.0 - 4.0 * s,
            top: 120.0,
            width: 30.0,
            height: 80.0,
            confidence: 0.8,
        },
    ]
}

/// A grey floor with the two people of [`drone_boxes`] in their own colours (as real people
/// keep theirs, which the tracker's appearance cue relies on).
fn scene(seq: u64, w: u32, h: u32) -> image::RgbImage {
    const COLOURS: [[u8; 3]; 2] = [[200, 40, 40], [40, 60, 200]];
    let boxes = drone_boxes(seq);
    image::RgbImage::from_fn(w, h, |x, y| {
        let (x, y) = (x as f32, y as f32);
        boxes
            .iter()
            .zip(COLOURS)
            .find(|(b, _)| {
                x >= b.left && x < b.left + b.width && y >= b.top && y < b.top + b.height
            })
            .map_or(image::Rgb([90, 90, 90]), |(_, c)| image::Rgb(c))
    })
}

/// Reads SSE messages (event name, data JSON) until the session's closed event.
async fn until_closed(r: reqwest::Response) -> Vec<(String, serde_json::Value)> {
    let mut body = String::new();
    let mut stream = r.bytes_stream();
    while !(body.contains("event: session") && body.ends_with("\n\n")) {
        let chunk = stream.next().await.expect("stream open").expect("chunk");
        body.push_str(&String::from_utf8_lossy(&chunk));
    }
    body.split("\n\n")
        .filter_map(|b| {
            let name = b.lines().find_map(|l| l.strip_prefix("event: "))?;
            let data = b.lines().find_map(|l| l.strip_prefix("data: "))?;
            Some((name.to_string(), serde_json::from_str(data).ok()?))
        })
        .collect()
}

/// The running service (real binary, real gRPC, real SSE): a drone streams frames with its own
/// boxes, the 2D stage tracks them, and the operator's SSE subscription gets "track" events
/// (created once each track is confirmed, then updated) and a "frame" event per stored frame.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_tracks_reach_sse_subscribers_while_frames_stream() {
    use groundstation::pipeline::PipelineKind;
    use groundstation::proto;
    const N: u64 = 30;
    const W: u32 = 320;
    const H: u32 = 240;
    for db in e2e_support::databases("live_track_events").await {
        let server = e2e_support::Server::start(&db.url, &[]);
        let mut c = server.client().await;
        let mut open = e2e_support::open_req(W, H);
        open.pipelines = vec![PipelineKind::Mtdt2d.to_proto() as i32];
        // Every frame tracked (the count of "updated" events below relies on it).
        open.wait_for_perception = Some(true);
        let id = c
            .open_session(open)
            .await
            .expect("open")
            .into_inner()
            .session_id;
        let r = reqwest::get(format!("{}/api/v1/sessions/{id}/events", server.http))
            .await
            .expect("subscribe");
        assert_eq!(r.status(), reqwest::StatusCode::OK);
        let listener = tokio::spawn(until_closed(r));
        let frames: Vec<proto::Frame> = (1..=N)
            .map(|s| {
                let mut f = groundstation::ingest::synth::rgbd_frame(&id, s, W, H);
                f.detections = drone_boxes(s);
                if let Some(c) = f.color.as_mut() {
                    c.data = groundstation::ingest::synth::encode_jpeg(&scene(s, W, H));
                }
                f
            })
            .collect();
        let acks = e2e_support::stream(&mut c, frames).await.expect("stream");
        assert!(acks
            .iter()
            .all(|a| a.status == proto::AckStatus::AckStored as i32));
        c.close_session(proto::CloseSessionRequest {
            session_id: id.clone(),
        })
        .await
        .expect("close");
        let events = tokio::time::timeout(WAIT, listener)
            .await
            .expect("closed event arrives")
            .expect("listener");

        let frames: Vec<u64> = events
            .iter()
            .filter(|(k, _)| k == "frame")
            .map(|(_, e)| e["payload"]["seq"].as_u64().expect("seq"))
            .collect();
        assert_eq!(frames, (1..=N).collect::<Vec<_>>(), "{}", db.backend);
        let tracks: Vec<&serde_json::Value> = events
            .iter()
            .filter(|(k, _)| k == "track")
            .map(|(_, e)| &e["payload"])
            .collect();
        let created: Vec<&&serde_json::Value> =
            tracks.iter().filter(|p| p["change"] == "created").collect();
        assert_eq!(created.len(), 2, "two people, two tracks");
        // Confirmed once seen in more than 8 frames (the thesis's rule).
        assert!(created.iter().all(|p| p["seq"] == 9 && p["kind"] == "2d"));
        let truth = drone_boxes(9);
        for p in &created {
            let left = p["bbox"]["x"].as_f64().expect("left");
            assert!(
                truth.iter().any(|b| (f64::from(b.left) - left).abs() < 8.0),
                "created box {p} matches a drone box"
            );
        }
        let ids: Vec<u64> = created
            .iter()
            .map(|p| p["track_id"].as_u64().expect("id"))
            .collect();
        assert_ne!(ids[0], ids[1]);
        for id_ in &ids {
            let updates = tracks
                .iter()
                .filter(|p| p["track_id"] == *id_ && p["change"] == "updated")
                .count();
            assert_eq!(updates as u64, N - 9, "updated on every later frame");
        }
        // The ids the operator saw live are the stored tracks.
        let listed = server
            .get_json(&format!("/api/v1/sessions/{id}/tracks"))
            .await;
        let mut stored: Vec<u64> = listed["tracks"]
            .as_array()
            .expect("tracks")
            .iter()
            .map(|t| t["track_id"].as_u64().expect("track_id"))
            .collect();
        stored.sort_unstable();
        let mut live = ids.clone();
        live.sort_unstable();
        assert_eq!(stored, live);
    }
}
