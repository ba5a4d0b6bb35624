//! The dashboard in a real browser: Debian's Chromium, headless, loads `/` from the real
//! server after a drone streamed frames, runs the page's JavaScript, and the rendered DOM
//! shows the session and its counts.

mod e2e_support;

use e2e_support::{frames, open, stream, Server};
use std::process::Command;

/// How long Chromium lets the page's timers and fetches run before dumping the DOM (ms).
const VIRTUAL_TIME_BUDGET_MS: u32 = 8000;
/// Wall-clock bound on the browser, so a hang fails the test instead of stalling CI (s).
const CHROMIUM_TIMEOUT_S: u32 = 90;

fn chromium() -> Option<String> {
    let path = std::env::var("GS_TEST_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    std::path::Path::new(&path).exists().then_some(path)
}

#[tokio::test(flavor = "multi_thread")]
async fn dashboard_lists_the_session_in_a_real_browser() {
    let Some(browser) = chromium() else {
        eprintln!("skipping: chromium not installed (apt-get install chromium)");
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let db = format!("sqlite://{}/dash.db", dir.path().display());
    let server = Server::start(&db, &[]);
    let mut client = server.client().await;
    let (w, h) = (64, 48);
    let id = open(&mut client, w, h).await;
    let acks = stream(&mut client, frames(&id, 1, 5, w, h))
        .await
        .expect("stream");
    assert_eq!(acks.len(), 5);

    let profile = tempfile::tempdir().expect("profile dir");
    let out = Command::new("timeout")
        .arg(CHROMIUM_TIMEOUT_S.to_string())
        .arg(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("--virtual-time-budget={VIRTUAL_TIME_BUDGET_MS}"))
        .arg("--dump-dom")
        // Without live events: an open SSE stream would keep virtual time from running out.
        .arg(format!("{}/?live=0", server.http))
        .output()
        .expect("run chromium");
    let dom = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The sessions table was filled by the page's script from /api/v1/sessions ...
    assert!(
        dom.contains(&format!("data-id=\"{id}\"")),
        "session row missing in DOM:\n{dom}"
    );
    assert!(
        dom.contains("test-drone"),
        "drone id missing in DOM:\n{dom}"
    );
    // ... the first session was selected and its counts fetched from /api/v1/sessions/{id} ...
    assert!(
        dom.contains(&format!("<code id=\"detail-id\">{id}</code>")),
        "detail not shown:\n{dom}"
    );
    assert!(
        dom.contains("<b>5</b><span>stored</span>"),
        "stored count missing:\n{dom}"
    );
    // ... and readiness came from /readyz.
    assert!(dom.contains(">ready<"), "health pill missing:\n{dom}");
    server.terminate();
}
