//! A Python grpcio drone (stubs generated from proto/ at test time) against the real server;
//! REST shows the same counts. Needs GS_TEST_PYTHON (a venv with grpcio and grpcio-tools).

use crate::e2e_support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn python_grpcio_drone_streams_and_rest_agrees() {
    let Some(py) = std::env::var_os("GS_TEST_PYTHON").filter(|p| !p.is_empty()) else {
        eprintln!("note: GS_TEST_PYTHON unset (a venv python with grpcio grpcio-tools), skipping");
        return;
    };
    let root = env!("CARGO_MANIFEST_DIR");
    for db in databases("e2e_python").await {
        let srv = Server::start(&db.url, &[]);
        let addr = srv.grpc.trim_start_matches("http://").to_string();
        let v = python_json(
            &py,
            &[
                &format!("{root}/tests/py/drone_client.py"),
                &addr,
                &format!("{root}/proto"),
                "12",
            ],
        )
        .await;
        assert_eq!(
            (
                v["received"].as_u64(),
                v["stored"].as_u64(),
                v["rejected"].as_u64()
            ),
            (Some(13), Some(12), Some(1))
        );
        let id = v["session_id"].as_str().expect("id");
        let s = srv.session(id).await;
        assert_eq!(s["frames_stored"], 12, "{}", db.backend);
        assert_eq!(s["frames_rejected"], 1);
        assert_eq!(s["depth_scale"], 1000.0);
        assert_eq!(srv.frame_seqs(id).await, (1..=12).collect::<Vec<_>>());
    }
}
