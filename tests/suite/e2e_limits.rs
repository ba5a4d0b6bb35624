//! The service's own limits against the real binary: a cap on open sessions, idle sessions
//! closed with their threads, and frames of 50,000 drone boxes refused without the memory
//! growing (the session goes on).

use crate::e2e_support::*;
use groundstation::proto::{self, AckStatus};
use std::time::{Duration, Instant};
use tonic::Code;

const W: u32 = 32;
const H: u32 = 24;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn open_sessions_are_capped_and_a_closed_one_makes_room() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = format!("sqlite://{}/cap.db", dir.path().display());
    let srv = Server::start(&db, &[("GS_MAX_OPEN_SESSIONS", "3")]);
    let mut c = srv.client().await;
    let mut ids = Vec::new();
    for _ in 0..3 {
        let id = open(&mut c, W, H).await;
        let acks = stream(&mut c, frames(&id, 1, 1, W, H))
            .await
            .expect("stream");
        assert_eq!(statuses(&acks), [AckStatus::AckStored]);
        ids.push(id);
    }
    let e = c.open_session(open_req(W, H)).await.expect_err("a fourth");
    assert_eq!(e.code(), Code::ResourceExhausted, "{}", e.message());
    assert!(e.message().contains("max_open_sessions"), "{}", e.message());
    // The open ones go on.
    let acks = stream(&mut c, frames(&ids[0], 2, 2, W, H))
        .await
        .expect("stream");
    assert_eq!(statuses(&acks), [AckStatus::AckStored]);
    c.close_session(proto::CloseSessionRequest {
        session_id: ids[1].clone(),
    })
    .await
    .expect("close");
    let id = open(&mut c, W, H).await;
    let acks = stream(&mut c, frames(&id, 1, 1, W, H))
        .await
        .expect("stream");
    assert_eq!(statuses(&acks), [AckStatus::AckStored]);
    srv.terminate();
}

/// How long a closed session's threads may take to end.
const THREADS_END_WAIT: Duration = Duration::from_secs(30);
/// Threads of the runtime's and the database's pools that may outlive a session.
const POOL_SLACK: u64 = 4;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idle_session_is_closed_and_its_threads_end() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = format!("sqlite://{}/idle.db", dir.path().display());
    let srv = Server::start(&db, &[("GS_SESSION_IDLE_TIMEOUT_S", "2")]);
    let before = srv.proc_status("Threads");
    let mut c = srv.client().await;
    let id = open(&mut c, W, H).await;
    let acks = stream(&mut c, frames(&id, 1, 3, W, H))
        .await
        .expect("stream");
    assert_eq!(acks.len(), 3);
    let busy = srv.proc_status("Threads");
    assert!(
        busy > before,
        "a live session runs threads ({before} -> {busy})"
    );
    let session_threads = || {
        srv.thread_names()
            .into_iter()
            .filter(|n| n.starts_with("gs-"))
            .collect::<Vec<_>>()
    };
    assert!(
        !session_threads().is_empty(),
        "a live session's threads are named gs-: {:?}",
        srv.thread_names()
    );
    let t0 = Instant::now();
    loop {
        let s = srv.session(&id).await;
        if s["status"] == "closed" {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(20), "still {s}");
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    // Its threads end with it: every thread a session starts is named `gs-...` (stages,
    // hand-over, SLAM backend). The 2D stage and the SLAM backend run niced: on a machine
    // busy with other tests they finish their current frame or keyframe later. The total may
    // stay a few above the start: the runtime's blocking pool and the database pool's
    // connection threads grow under load and idle out on their own clocks.
    let t0 = Instant::now();
    while !session_threads().is_empty() && t0.elapsed() < THREADS_END_WAIT {
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let left = session_threads();
    let after = srv.proc_status("Threads");
    assert!(left.is_empty(), "session threads left: {left:?}");
    assert!(
        after <= before + POOL_SLACK,
        "threads {before} -> {busy} -> {after}"
    );
    // What it stored stays, and the closed session refuses frames with the reason.
    assert_eq!(srv.frame_seqs(&id).await, vec![1, 2, 3]);
    let e = stream(&mut c, frames(&id, 4, 4, W, H))
        .await
        .expect_err("closed");
    assert_eq!(e.code(), Code::FailedPrecondition);
    srv.terminate();
}

/// Growth of the server's resident memory allowed over three 50,000-box frames (kB). Each
/// message is ~1.4 MB; the old dense assignment grew to gigabytes.
const RSS_GROWTH_MAX_KB: u64 = 150 * 1024;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fifty_thousand_drone_boxes_are_refused_and_memory_stays_bounded() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = format!("sqlite://{}/boxes.db", dir.path().display());
    let srv = Server::start(&db, &[]);
    let mut c = srv.client().await;
    let id = open(&mut c, W, H).await;
    let warm = stream(&mut c, frames(&id, 1, 1, W, H))
        .await
        .expect("stream");
    assert_eq!(statuses(&warm), [AckStatus::AckStored]);
    let rss0 = srv.proc_status("VmRSS");
    let mut batch = frames(&id, 2, 4, W, H);
    for f in &mut batch {
        f.detections = (0..50_000)
            .map(|i| proto::BoxDetection {
                left: (i % 30) as f32,
                top: (i % 20) as f32,
                width: 2.0,
                height: 4.0,
                confidence: 0.9,
            })
            .collect();
    }
    batch.extend(frames(&id, 5, 5, W, H));
    let acks = tokio::time::timeout(Duration::from_secs(60), stream(&mut c, batch))
        .await
        .expect("acked within a minute")
        .expect("stream goes on");
    let st = statuses(&acks);
    assert_eq!(&st[..3], &[AckStatus::AckRejected; 3], "{acks:?}");
    assert!(acks[0].reason.contains("boxes"), "{}", acks[0].reason);
    assert_eq!(
        st[3],
        AckStatus::AckStored,
        "the next valid frame is stored"
    );
    let rss1 = srv.proc_status("VmRSS");
    assert!(
        rss1 < rss0 + RSS_GROWTH_MAX_KB,
        "RSS {rss0} kB -> {rss1} kB over three 50,000-box frames"
    );
    eprintln!("RSS {rss0} kB -> {rss1} kB");
    assert_eq!(srv.frame_seqs(&id).await, vec![1, 5]);
    srv.terminate();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn odd_sized_frames_with_every_pipeline_are_stored_and_the_session_goes_on() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = format!("sqlite://{}/odd.db", dir.path().display());
    let srv = Server::start(&db, &[]);
    let mut c = srv.client().await;
    // The shapes that panicked the SLAM stage and the pyramids before (issue 11).
    for (w, h) in [(3, 400), (640, 1), (6, 6), (7, 5)] {
        let id = open(&mut c, w, h).await;
        let acks = stream(&mut c, frames(&id, 1, 6, w, h))
            .await
            .expect("stream");
        assert_eq!(
            statuses(&acks),
            [AckStatus::AckStored; 6],
            "{w}x{h}: {acks:?}"
        );
        // Every stage took the frames (or skipped them) without being turned off.
        wait_processed(&srv, &id, "slam", 1).await;
        let s = srv.session(&id).await;
        assert_eq!(s["failed_stages"], serde_json::json!({}), "{w}x{h}: {s}");
        assert_eq!(srv.frame_seqs(&id).await, (1..=6).collect::<Vec<_>>());
    }
    srv.terminate();
}
