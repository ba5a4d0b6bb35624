//! docker-compose.yml is valid for Debian's docker-compose (`docker-compose config`) and has
//! the services and healthchecks the deployment relies on.

#[test]
fn compose_file_validates_and_has_the_services() {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = match std::process::Command::new("docker-compose")
        .args(["-f", &format!("{root}/docker-compose.yml"), "config"])
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            eprintln!("note: docker-compose not installed ({e}), skipping (apt-get install -y docker-compose)");
            return;
        }
    };
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for needle in [
        "postgres:",
        "groundstation:",
        "tests:",
        "healthcheck:",
        "service_healthy",
        "GS_TEST_POSTGRES_URL",
    ] {
        assert!(
            text.contains(needle),
            "compose config lacks {needle}:\n{text}"
        );
    }
}
