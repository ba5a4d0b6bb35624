//! The committed openapi/openapi.json must match the spec generated from the code.
//! Regenerate with: GS_UPDATE_OPENAPI=1 cargo test --test api_openapi

use std::path::PathBuf;

#[test]
fn openapi_json_has_not_drifted() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("openapi/openapi.json");
    let generated = groundstation::api::openapi_json().expect("generate spec");
    if std::env::var_os("GS_UPDATE_OPENAPI").is_some() {
        std::fs::write(&path, &generated).expect("write openapi/openapi.json");
        println!("wrote {}", path.display());
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    if committed != generated {
        let line = committed
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| committed.lines().count().min(generated.lines().count()));
        panic!(
            "openapi/openapi.json has drifted from the code (first difference at line {}).\n\
             committed: {:?}\ngenerated: {:?}\n\
             Regenerate it with: GS_UPDATE_OPENAPI=1 cargo test --test api_openapi",
            line + 1,
            committed.lines().nth(line).unwrap_or("<end of file>"),
            generated.lines().nth(line).unwrap_or("<end of file>"),
        );
    }
}

#[test]
fn spec_is_openapi_3_1_with_the_contract_paths() {
    let spec: serde_json::Value =
        serde_json::from_str(&groundstation::api::openapi_json().expect("spec")).expect("json");
    assert!(spec["openapi"]
        .as_str()
        .expect("version")
        .starts_with("3.1"));
    for p in [
        "/api/v1/sessions",
        "/api/v1/sessions/{id}",
        "/api/v1/sessions/{id}/frames",
        "/api/v1/sessions/{id}/events",
        "/healthz",
        "/readyz",
        "/metrics",
    ] {
        assert!(spec["paths"][p]["get"].is_object(), "spec lacks GET {p}");
    }
    let session = &spec["components"]["schemas"]["SessionRecord"]["properties"];
    for f in [
        "id",
        "drone_id",
        "status",
        "started_at",
        "ended_at",
        "intrinsics",
        "frames_received",
        "frames_stored",
        "frames_duplicate",
        "frames_dropped",
        "frames_rejected",
        "frames_processed",
        "frames_skipped",
        "failed_stages",
    ] {
        assert!(session[f].is_object(), "SessionRecord lacks {f}");
    }
}
