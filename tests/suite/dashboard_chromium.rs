//! The dashboard in a real browser: Debian's Chromium, headless, loads `/` from the real
//! server after two drones streamed frames (one synthetic, one an arc of the simulator's loop
//! flight with SLAM), runs the page's JavaScript, and the rendered DOM shows the sessions, the
//! selected one's counts and its SLAM map: the occupancy PNG loaded with the trajectory drawn.

use crate::e2e_support::{
    for_session, frames, open, open_sim, python_json, stream, wait_processed, Server,
};
use groundstation::ingest::synth::encode_rgbd;
use groundstation::proto;
use gs_sim::{SimConfig, Simulator};
use std::process::Command;

/// Frames of the SLAM session (an arc of the loop flight at half resolution).
const SLAM_FRAMES: usize = 30;
/// Half resolution keeps the debug-build stage fast.
const SCALE: f64 = 0.5;
/// Session queue that holds every streamed frame.
const QUEUE_LEN: &str = "64";

/// How long Chromium lets the page's timers and fetches run before dumping the DOM (ms).
const VIRTUAL_TIME_BUDGET_MS: u32 = 8000;
/// Wall-clock bound on the browser, so a hang fails the test instead of stalling CI (s).
const CHROMIUM_TIMEOUT_S: u32 = 90;

/// The DOM of `url` after the page's scripts ran, from headless Chromium (without live
/// events: an open SSE stream would keep virtual time from running out, so pass `?live=0`).
pub(crate) fn dump_dom(browser: &str, url: &str) -> String {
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
        .arg(url)
        .output()
        .expect("run chromium");
    assert!(
        out.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Debian's Chromium (env GS_TEST_CHROMIUM), if installed.
pub(crate) fn chromium() -> Option<String> {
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
    // The queue holds the whole burst: a debug build tracks slower than it is sent.
    let server = Server::start(&db, &[("GS_QUEUE_LEN", QUEUE_LEN)]);
    let mut client = server.client().await;
    let (w, h) = (64, 48);
    let id = open(&mut client, w, h).await;
    let acks = stream(&mut client, frames(&id, 1, 5, w, h))
        .await
        .expect("stream");
    assert_eq!(acks.len(), 5);
    // The newest session, which the page selects first.
    let slam = slam_session(&server, &mut client).await;
    let occ = reqwest::get(format!(
        "{}/api/v1/sessions/{slam}/map/occupancy.png",
        server.http
    ))
    .await
    .expect("occupancy")
    .bytes()
    .await
    .expect("bytes");
    let grid = image::load_from_memory(&occ).expect("png");

    let dom = dump_dom(&browser, &format!("{}/?live=0", server.http));
    // The sessions table was filled by the page's script from /api/v1/sessions ...
    assert!(
        dom.contains(&format!("data-id=\"{id}\"")),
        "session row missing in DOM:\n{dom}"
    );
    assert!(
        dom.contains("test-drone"),
        "drone id missing in DOM:\n{dom}"
    );
    assert!(
        dom.contains(&format!("data-id=\"{slam}\"")),
        "SLAM session row missing in DOM:\n{dom}"
    );
    // ... the first (newest) session was selected and its counts fetched ...
    assert!(
        dom.contains(&format!("<code id=\"detail-id\">{slam}</code>")),
        "detail not shown:\n{dom}"
    );
    assert!(
        dom.contains(&format!("<b>{SLAM_FRAMES}</b><span>stored</span>")),
        "stored count missing:\n{dom}"
    );
    // ... its occupancy grid loaded (the browser decoded the PNG: its natural size is the
    // grid's) with every tracked pose drawn over it ...
    assert!(
        dom.contains(&format!(
            "data-loaded=\"{}x{}\"",
            grid.width(),
            grid.height()
        )),
        "occupancy image not loaded:\n{dom}"
    );
    assert!(
        dom.contains(&format!("data-points=\"{SLAM_FRAMES}\"")),
        "trajectory not drawn over the grid:\n{dom}"
    );
    assert!(
        !dom.contains("<div id=\"grid-wrap\" class=\"grid-wrap\" hidden"),
        "map panel hidden:\n{dom}"
    );
    // ... and readiness came from /readyz.
    assert!(dom.contains(">ready<"), "health pill missing:\n{dom}");
    server.terminate();
}

/// Streams an arc of the loop flight with PIPELINE_SLAM; returns the session id.
async fn slam_session(
    server: &Server,
    client: &mut groundstation::proto::ingest_client::IngestClient<tonic::transport::Channel>,
) -> String {
    let sim = Simulator::new(SimConfig::loop_flight().scaled(SCALE)).expect("sim");
    let id = open_sim(client, sim.config(), proto::Pipeline::Slam).await;
    let frames: Vec<proto::Frame> = (0..SLAM_FRAMES)
        .map(|i| {
            let mut f = sim.render(i).expect("render").frame;
            f.seq = i as u64 + 1;
            encode_rgbd(&f)
        })
        .collect();
    let acks = stream(client, for_session(&frames, &id))
        .await
        .expect("stream");
    assert!(acks
        .iter()
        .all(|a| a.status == proto::AckStatus::AckStored as i32));
    // SLAM runs after the acks.
    wait_processed(server, &id, "slam", SLAM_FRAMES as u64).await;
    let traj = server
        .get_json(&format!("/api/v1/sessions/{id}/trajectory"))
        .await;
    let tracked = traj["poses"]
        .as_array()
        .expect("poses")
        .iter()
        .filter(|p| p["pose"].is_array())
        .count();
    assert_eq!(tracked, SLAM_FRAMES, "every frame tracked");
    id
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn dashboard_asks_for_a_token_and_then_shows_the_sessions() {
    let Some(browser) = chromium() else {
        eprintln!("skipping: chromium not installed (apt-get install chromium)");
        return;
    };
    let Some(py) = std::env::var_os("GS_TEST_PYTHON").filter(|p| !p.is_empty()) else {
        eprintln!("note: GS_TEST_PYTHON unset, skipping");
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let db = format!("sqlite://{}/dash_auth.db", dir.path().display());
    let (_, drone) = crate::e2e_support::create_token(&db, "drone", Some("test-drone"));
    let (_, operator) = crate::e2e_support::create_token(&db, "operator", None);
    let server = Server::start_secure(&db);
    let mut client = server.client().await;
    let mut open = crate::e2e_support::open_req(32, 24);
    open.pipelines = vec![proto::Pipeline::None as i32];
    let req = crate::e2e_support::bearer(open, &drone);
    let id = client
        .open_session(req)
        .await
        .expect("open")
        .into_inner()
        .session_id;
    let root = env!("CARGO_MANIFEST_DIR");
    let v = python_json(
        &py,
        &[
            &format!("{root}/tests/py/dashboard_login.py"),
            &browser,
            &format!("{}/?live=0", server.http),
            &operator,
            &id,
        ],
    )
    .await;
    assert_eq!(v["login_shown"], true, "{v}");
    assert_eq!(v["row_before_token"], false, "no data without a token: {v}");
    assert_eq!(v["row_after_token"], true, "{v}");
    assert_eq!(v["login_hidden_after"], true, "{v}");
    assert_eq!(v["detail_id"], id.as_str(), "{v}");
    assert_eq!(v["token_in_url"], false, "{v}");
    assert_eq!(v["kept_for_tab"], true, "{v}");
    server.terminate();
}
