//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The shared data folder: $GS_SHARED_DATA, else ../shared/data beside the repository.
/// `None` (with a printed note) when it is absent, so tests can skip.
pub fn shared_data(sub: &str) -> Option<PathBuf> {
    let base = std::env::var_os("GS_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    let dir = base.join(sub);
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("note: {} absent, test skipped", dir.display());
        None
    }
}

/// $GS_TEST_PYTHON (a python with motmetrics 1.4.0); `None` with a printed note when unset.
pub fn test_python() -> Option<String> {
    match std::env::var("GS_TEST_PYTHON") {
        Ok(p) if !p.is_empty() => Some(p),
        _ => {
            eprintln!("note: GS_TEST_PYTHON unset, py-motmetrics agreement test skipped");
            None
        }
    }
}

/// Runs `script` with `args` under `python` and parses its stdout as JSON.
pub fn run_python_json(python: &str, script: &str, args: &[&std::path::Path]) -> serde_json::Value {
    let out = std::process::Command::new(python)
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "python failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("json on stdout")
}
