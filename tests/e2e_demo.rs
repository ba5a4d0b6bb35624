//! `groundstation demo --exit` flies the simulated drone into a fresh SQLite database over
//! real gRPC and stores every frame.

#[test]
fn demo_flies_the_simulator_and_stores_every_frame() {
    let dir = tempfile::tempdir().expect("tempdir");
    let db = format!("sqlite://{}/demo.db", dir.path().display());
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_groundstation"))
        .args([
            "demo",
            "--exit",
            "--frames",
            "8",
            "--scale",
            "0.25",
            "--database-url",
            &db,
        ])
        .args(["--grpc-addr", "127.0.0.1:0", "--http-addr", "127.0.0.1:0"])
        .env("RUST_LOG", "warn")
        .output()
        .expect("run demo");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("stored 8 of 8 frames"), "{text}");
    assert!(
        text.contains("/api/v1/sessions/") && text.contains("/docs"),
        "{text}"
    );
}
