//! schemathesis (PyPI, an independent OpenAPI checker) against the real binary with tokens on
//! and a session holding frames and tracks: every check, deterministic generation; the
//! service and its spec must agree (no schema-valid request refused, no invalid one accepted,
//! no 5xx, the documented status codes and bodies, 405 for undeclared methods).

use crate::e2e_support::*;
use groundstation::proto::{self, AckStatus};

const W: u32 = 64;
const H: u32 = 48;
/// Examples per operation and phase: enough to hit every parameter's bounds, small enough
/// for a debug build in CI.
const MAX_EXAMPLES: &str = "25";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn schemathesis_finds_nothing() {
    let Some(py) = std::env::var_os("GS_TEST_PYTHON").filter(|p| !p.is_empty()) else {
        eprintln!("note: GS_TEST_PYTHON unset (a venv with schemathesis), skipping");
        return;
    };
    let st = std::path::Path::new(&py).with_file_name("schemathesis");
    if !st.exists() {
        eprintln!(
            "note: {} missing (pip install schemathesis), skipping",
            st.display()
        );
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let db = format!("sqlite://{}/st.db", dir.path().display());
    let (_, drone) = create_token(&db, "drone", Some("test-drone"));
    let (_, admin) = create_token(&db, "admin", None);
    let srv = Server::start_secure(&db);
    let mut c = srv.client().await;
    let mut open = open_req(W, H);
    open.pipelines = vec![proto::Pipeline::Mtdt2d as i32];
    let req = crate::e2e_support::bearer(open, &drone);
    let id = c
        .open_session(req)
        .await
        .expect("open")
        .into_inner()
        .session_id;
    let req = crate::e2e_support::bearer(tokio_stream::iter(frames(&id, 1, 10, W, H)), &drone);
    let mut acks = c.stream_frames(req).await.expect("stream").into_inner();
    let mut stored = 0;
    while let Some(a) = acks.message().await.expect("ack") {
        stored += u32::from(a.status() == AckStatus::AckStored);
    }
    assert_eq!(stored, 10);
    let out = tokio::process::Command::new(&st)
        .args([
            "run",
            &format!("{}/api/v1/openapi.json", srv.http),
            "-H",
            &format!("Authorization: Bearer {admin}"),
            "--checks",
            "all",
            "--max-examples",
            MAX_EXAMPLES,
            "--generation-deterministic",
            // Live SSE streams never end; tests/suite/api_events.rs and e2e_sar_map.rs cover them.
            "--exclude-path",
            "/api/v1/sessions/{id}/events",
            "--exclude-path",
            "/api/v1/events",
        ])
        .env("NO_COLOR", "1")
        .output()
        .await
        .expect("run schemathesis");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "schemathesis found problems:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    srv.terminate();
}
