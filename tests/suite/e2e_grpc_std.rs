//! Stock gRPC tooling works: the standard health service and server reflection are served on
//! the gRPC port; SIGTERM shuts down cleanly after committing queued frames.

use crate::e2e_support::*;
use tonic_health::pb::{
    health_check_response::ServingStatus, health_client::HealthClient, HealthCheckRequest,
};
use tonic_reflection::pb::v1::{
    server_reflection_client::ServerReflectionClient, server_reflection_request::MessageRequest,
    server_reflection_response::MessageResponse, ServerReflectionRequest,
};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn health_and_reflection_are_served() {
    let dir = tempfile::tempdir().expect("tmp");
    let srv = Server::start(&format!("sqlite://{}/g.db", dir.path().display()), &[]);
    let ch = tonic::transport::Channel::from_shared(srv.grpc.clone())
        .expect("url")
        .connect()
        .await
        .expect("connect");
    let mut h = HealthClient::new(ch.clone());
    for service in ["", "groundstation.v1.Ingest"] {
        let r = h
            .check(HealthCheckRequest {
                service: service.into(),
            })
            .await
            .expect("health")
            .into_inner();
        assert_eq!(
            r.status,
            ServingStatus::Serving as i32,
            "service {service:?}"
        );
    }
    let mut r = ServerReflectionClient::new(ch);
    let req = ServerReflectionRequest {
        host: String::new(),
        message_request: Some(MessageRequest::ListServices(String::new())),
    };
    let mut resp = r
        .server_reflection_info(tokio_stream::iter(vec![req]))
        .await
        .expect("reflection")
        .into_inner();
    let msg = resp
        .message()
        .await
        .expect("message")
        .expect("one response");
    let Some(MessageResponse::ListServicesResponse(list)) = msg.message_response else {
        panic!("unexpected reflection answer {msg:?}");
    };
    let names: Vec<_> = list.service.iter().map(|s| s.name.as_str()).collect();
    assert!(names.contains(&"groundstation.v1.Ingest"), "{names:?}");
    assert!(names.contains(&"grpc.health.v1.Health"), "{names:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_shuts_down_cleanly_and_sessions_stay_resumable() {
    let dir = tempfile::tempdir().expect("tmp");
    let db = format!("sqlite://{}/t.db", dir.path().display());
    let srv = Server::start(&db, &[]);
    let mut c = srv.client().await;
    let id = open(&mut c, 32, 24).await;
    stream(&mut c, frames(&id, 1, 5, 32, 24))
        .await
        .expect("stream");
    drop(c);
    assert!(srv.terminate().success(), "clean exit on SIGTERM");
    let srv = Server::start(&db, &[]);
    let s = srv.session(&id).await;
    assert_eq!(s["status"], "open");
    assert_eq!(s["frames_received"], 5, "counters were flushed at shutdown");
    assert_eq!(srv.frame_seqs(&id).await, vec![1, 2, 3, 4, 5]);
}
