//! `groundstation serve --help` documents every serve setting with its GS_* variable.

use std::process::Command;

#[test]
fn serve_help_names_each_setting_and_its_environment_variable() {
    let out = Command::new(env!("CARGO_BIN_EXE_groundstation"))
        .args(["serve", "--help"])
        .output()
        .expect("run groundstation");
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    for (flag, env) in [
        ("--grpc-addr", "GS_GRPC_ADDR"),
        ("--http-addr", "GS_HTTP_ADDR"),
        ("--database-url", "GS_DATABASE_URL"),
        ("--finish-wait-ms", "GS_FINISH_WAIT_MS"),
    ] {
        assert!(help.contains(flag), "{flag} missing:\n{help}");
        assert!(help.contains(env), "{env} missing:\n{help}");
    }
}
