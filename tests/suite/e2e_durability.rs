//! Durability and idempotence over the real binary: SIGKILL right after acks loses nothing,
//! resends are ACK_DUPLICATE and never stored twice, and a drone that loses the server
//! mid-flight reconnects, resumes and ends with every frame stored exactly once.

use crate::e2e_support::*;
use groundstation::cli::replay::drone::{self, Pacing};
use groundstation::proto::{self, AckStatus};

const W: u32 = 64;
const H: u32 = 48;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigkill_after_acks_loses_nothing_and_the_session_resumes() {
    for db in databases("e2e_kill").await {
        let srv = Server::start(&db.url, &[]);
        let mut c = srv.client().await;
        let id = open(&mut c, W, H).await;
        let acks = stream(&mut c, frames(&id, 1, 30, W, H))
            .await
            .expect("stream");
        assert!(statuses(&acks).iter().all(|s| *s == AckStatus::AckStored));
        srv.kill();

        let srv = Server::start(&db.url, &[]);
        assert_eq!(
            srv.frame_seqs(&id).await,
            (1..=30).collect::<Vec<_>>(),
            "{}",
            db.backend
        );
        let mut c = srv.client().await;
        let resumed = c
            .open_session(proto::OpenSessionRequest {
                resume_session_id: Some(id.clone()),
                ..open_req(W, H)
            })
            .await
            .expect("resume")
            .into_inner();
        assert_eq!(resumed.session_id, id);
        assert_eq!(resumed.last_stored_seq, 30);
        // Resend an overlap (the drone did not see some acks) and continue.
        let acks = stream(&mut c, frames(&id, 26, 40, W, H))
            .await
            .expect("stream");
        let st = statuses(&acks);
        assert!(
            st[..5].iter().all(|s| *s == AckStatus::AckDuplicate),
            "{st:?}"
        );
        assert!(st[5..].iter().all(|s| *s == AckStatus::AckStored), "{st:?}");
        let r = c
            .close_session(proto::CloseSessionRequest {
                session_id: id.clone(),
            })
            .await
            .expect("close")
            .into_inner();
        assert_eq!((r.frames_stored, r.frames_duplicate), (40, 5));
        assert_eq!(srv.frame_seqs(&id).await, (1..=40).collect::<Vec<_>>());
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn duplicates_on_new_streams_and_within_a_stream_are_not_stored_twice() {
    for db in databases("e2e_dup").await {
        let srv = Server::start(&db.url, &[]);
        let mut c = srv.client().await;
        let id = open(&mut c, W, H).await;
        stream(&mut c, frames(&id, 1, 10, W, H))
            .await
            .expect("stream");
        // A new stream to the same session, no OpenSession: a reconnecting drone.
        let acks = stream(&mut c, frames(&id, 5, 15, W, H))
            .await
            .expect("stream");
        let st = statuses(&acks);
        assert!(
            st[..6].iter().all(|s| *s == AckStatus::AckDuplicate),
            "{st:?}"
        );
        assert!(st[6..].iter().all(|s| *s == AckStatus::AckStored), "{st:?}");
        // The same seq twice in flight on one stream.
        let mut batch = frames(&id, 16, 16, W, H);
        batch.extend(frames(&id, 16, 17, W, H));
        let acks = stream(&mut c, batch).await.expect("stream");
        assert_eq!(
            acks.iter().map(|a| a.seq).collect::<Vec<_>>(),
            vec![16, 16, 17]
        );
        assert_eq!(
            statuses(&acks),
            vec![
                AckStatus::AckStored,
                AckStatus::AckDuplicate,
                AckStatus::AckStored
            ]
        );
        let r = c
            .close_session(proto::CloseSessionRequest {
                session_id: id.clone(),
            })
            .await
            .expect("close")
            .into_inner();
        assert_eq!(
            (r.frames_received, r.frames_stored, r.frames_duplicate),
            (24, 17, 7)
        );
        let s = srv.session(&id).await;
        assert_eq!(s["frames_duplicate"], 7);
        assert_eq!(srv.frame_seqs(&id).await, (1..=17).collect::<Vec<_>>());
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .expect("bind")
        .local_addr()
        .expect("addr")
        .port()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_drone_reconnects_after_a_server_crash_and_nothing_is_lost_or_doubled() {
    const N: u64 = 120;
    for db in databases("e2e_reconnect").await {
        let port = free_port();
        let addr = format!("127.0.0.1:{port}");
        let env = [("GS_GRPC_ADDR", addr.as_str())];
        let start = |db: &str| {
            let mut cmd_env = env.to_vec();
            cmd_env.push(("GS_HTTP_ADDR", "127.0.0.1:0"));
            Server::start_with_grpc_env(db, &cmd_env)
        };
        let srv = start(&db.url);
        let url = drone::Target::new(&srv.grpc, None);
        let pb = indicatif::ProgressBar::hidden();
        let flight = tokio::spawn(async move {
            let pb = pb;
            drone::fly(
                &url,
                open_req(W, H),
                N,
                |i| Ok(groundstation::ingest::synth::rgbd_frame("", i + 1, W, H)),
                Pacing::Fps(200.0),
                &pb,
            )
            .await
        });
        tokio::time::sleep(std::time::Duration::from_millis(300)).await;
        srv.kill();
        let srv = start(&db.url);
        let (id, tally) = flight.await.expect("task").expect("flight completes");
        assert!(tally.reconnects >= 1, "{tally:?}");
        assert_eq!(tally.stored + tally.duplicate, N, "{tally:?}");
        assert_eq!(
            srv.frame_seqs(&id).await,
            (1..=N).collect::<Vec<_>>(),
            "{}",
            db.backend
        );
        let r = drone::close(&drone::Target::new(&srv.grpc, None), &id)
            .await
            .expect("close");
        assert_eq!(r.frames_stored, N);
    }
}
