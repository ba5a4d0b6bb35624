//! MAVLink telemetry as the other way to position frames: a real pymavlink autopilot (PyPI)
//! sends GLOBAL_POSITION_INT and ATTITUDE over UDP to `serve --mavlink-udp`; a session opened
//! with its system id gets the position interpolated to each frame's arrival, another system's
//! session gets that system's, a session without an id gets none, and a frame's own gps wins.
//! A colour-only session opened with the system id and its gimbal's pitch takes its height
//! above ground (relative_alt) and camera heading (ATTITUDE.yaw) from the telemetry too: the
//! person in its frames is placed on the ground ahead of the drone, along its heading.

use crate::e2e_support::*;
use groundstation::proto::{self, AckStatus};
use serde_json::Value;
use std::process::Stdio;
use std::time::Duration;
use tokio::io::{AsyncBufReadExt, AsyncReadExt, BufReader};

const W: u32 = 32;
const H: u32 = 24;
/// Where the first autopilot starts and how fast it flies north (about 2.2 m/s).
const LAT0: f64 = 46.5;
const LON0: f64 = 7.9;
const DLAT: f64 = 2e-5;
/// The second autopilot, far away (MAVLink 1).
const LAT_B: f64 = -33.9;
const LON_B: f64 = 151.2;
/// How long the autopilots send at most, seconds (the test stops them), and how often, Hz.
const SEND_S: &str = "300";
const RATE_HZ: &str = "20";
/// Frames sent to the first session, one every FRAME_GAP.
const FRAMES: u64 = 12;
const FRAME_GAP: Duration = Duration::from_millis(200);
/// The frame that carries its own fix.
const OWN_FIX_SEQ: u64 = 6;
/// The autopilot's height above home (mavlink_send.py's relative_alt) and heading, and the
/// gimbal's pitch of the colour-only session.
const REL_ALT_M: f64 = 30.0;
const YAW_DEG: f64 = 10.0;
const GIMBAL_PITCH_DEG: f64 = -60.0;
/// The third autopilot hovers 1.1 km north of the first; its gimbal reports looking this far
/// down and this far right of the vehicle's heading (GIMBAL_DEVICE_ATTITUDE_STATUS).
const LAT_G: f64 = 46.51;
const G_PITCH_DEG: f64 = -45.0;
const G_YAW_DEG: f64 = 20.0;
/// Frames of each colour-only session, one every FRAME_GAP_D.
const FRAMES_D: u64 = 20;
const FRAME_GAP_D: Duration = Duration::from_millis(100);

/// Places the colour-only session's find is expected: the optical axis from REL_ALT_M up
/// at GIMBAL_PITCH_DEG meets the ground this far ahead, metres.
fn ahead_m() -> f64 {
    REL_ALT_M / (-GIMBAL_PITCH_DEG).to_radians().tan()
}

fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("a free port")
        .port()
}

async fn open_with(
    c: &mut proto::ingest_client::IngestClient<tonic::transport::Channel>,
    sys: Option<u32>,
) -> Result<String, tonic::Status> {
    let mut r = open_req(W, H);
    r.pipelines = vec![proto::Pipeline::None as i32];
    r.mavlink_system_id = sys;
    Ok(c.open_session(r).await?.into_inner().session_id)
}

/// A stored frame: seq, its position (lat, lon, alt) if any, when it arrived (RFC 3339).
type Positioned = (u64, Option<(f64, f64, f64)>, String);

fn frame_gps(frames: &Value) -> Vec<Positioned> {
    frames["frames"]
        .as_array()
        .expect("frames")
        .iter()
        .map(|f| {
            let gps = f["gps"].as_object().map(|g| {
                let v = |k: &str| g[k].as_f64().expect("number");
                (v("lat"), v("lon"), v("alt"))
            });
            let at = f["received_at"].as_str().expect("received_at").to_string();
            (f["seq"].as_u64().expect("seq"), gps, at)
        })
        .collect()
}

/// A running mavlink_send.py autopilot.
struct Autopilot {
    child: tokio::process::Child,
    /// When it started sending (Unix seconds, the test's clock).
    t0: f64,
}

impl Autopilot {
    /// Starts the script and waits until its first sample is out (python and pymavlink take
    /// seconds to start on a busy machine).
    async fn start(py: &std::ffi::OsStr, args: &[&str], mavlink2: bool) -> Self {
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/py/mavlink_send.py");
        let mut cmd = tokio::process::Command::new(py);
        cmd.arg(script)
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .kill_on_drop(true);
        if mavlink2 {
            cmd.env("MAVLINK20", "1");
        } else {
            cmd.env_remove("MAVLINK20");
        }
        let mut child = cmd.spawn().expect("python");
        let mut lines = BufReader::new(child.stdout.take().expect("stdout")).lines();
        let first = tokio::time::timeout(Duration::from_secs(60), lines.next_line())
            .await
            .expect("the autopilot starts within a minute")
            .expect("read");
        let Some(first) = first else {
            panic!(
                "the autopilot ended before its first sample: {}",
                stderr_of(&mut child).await
            );
        };
        let started: Value = serde_json::from_str(&first).expect("json");
        let t0 = started["started"].as_f64().expect("started");
        Self { child, t0 }
    }

    /// Stops it: telemetry ends. It must have been sending until now.
    async fn stop(mut self) {
        let running = self.child.try_wait().expect("status").is_none();
        assert!(
            running,
            "the autopilot ended early: {}",
            stderr_of(&mut self.child).await
        );
        self.child.kill().await.expect("kill");
    }
}

async fn stderr_of(child: &mut tokio::process::Child) -> String {
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut err).await;
    }
    err
}

/// Opens a colour-only session positioned by autopilot `sys` and streams FRAMES_D frames, each
/// with its onboard detector's box on the image centre (a person on the optical axis); no
/// gps, height or attitude of its own.
async fn colour_only(
    c: &mut proto::ingest_client::IngestClient<tonic::transport::Channel>,
    drone: &str,
    sys: u32,
    pitch_deg: Option<f64>,
) -> String {
    let mut r = open_req(W, H);
    r.drone_id = drone.into();
    r.pipelines = vec![proto::Pipeline::Mtdt2d as i32];
    r.mavlink_system_id = Some(sys);
    r.camera_pitch_deg = pitch_deg;
    r.wait_for_perception = Some(true);
    let id = c
        .open_session(r)
        .await
        .expect("open")
        .into_inner()
        .session_id;
    for seq in 1..=FRAMES_D {
        let mut f = frames(&id, seq, seq, W, H);
        f[0].depth = None;
        // Its ground point (half the narrow side above the bottom) is the principal point.
        let (cx, cy) = ((W as f32 - 1.0) / 2.0, (H as f32 - 1.0) / 2.0);
        f[0].detections = vec![proto::BoxDetection {
            left: cx - 3.0,
            top: cy - 9.0,
            width: 6.0,
            height: 12.0,
            confidence: 0.9,
        }];
        let acks = stream(c, f).await.expect("stream");
        assert_eq!(statuses(&acks), vec![AckStatus::AckStored], "{acks:?}");
        tokio::time::sleep(FRAME_GAP_D).await;
    }
    id
}

/// The find `drone` alone saw, polled for up to 20 s (the 2D stage of a busy machine may
/// lag the acks).
async fn find_of(srv: &Server, drone: &str) -> Value {
    for _ in 0..200 {
        let list = srv.get_json("/api/v1/finds").await;
        let find = list["finds"].as_array().and_then(|v| {
            v.iter()
                .find(|f| f["drones"] == serde_json::json!([drone]))
                .cloned()
        });
        if let Some(f) = find {
            return f;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    panic!("no find of {drone} on the map");
}

fn fix_of(find: &Value) -> gs_core::GeoFix {
    let v = |k: &str| find[k].as_f64().expect("number");
    gs_core::GeoFix::new(v("lat"), v("lon"), v("alt")).expect("fix")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pymavlink_telemetry_positions_frames() {
    let Some(py) = std::env::var_os("GS_TEST_PYTHON").filter(|p| !p.is_empty()) else {
        eprintln!("note: GS_TEST_PYTHON unset (a venv with pymavlink), skipping");
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let db = format!("sqlite://{}/mav.db", dir.path().display());
    let port = free_udp_port();
    let listen = format!("127.0.0.1:{port}");
    let srv = Server::start(&db, &[("GS_MAVLINK_UDP", listen.as_str())]);
    let port_s = port.to_string();
    let (lat0, lon0, dlat) = (LAT0.to_string(), LON0.to_string(), DLAT.to_string());
    let (lat_b, lon_b) = (LAT_B.to_string(), LON_B.to_string());
    // Both autopilots fly before the drones stream.
    let args_a = [&port_s, "42", &lat0, &lon0, "512.5", &dlat, SEND_S, RATE_HZ];
    let args_b = [&port_s, "43", &lat_b, &lon_b, "20", "0", SEND_S, RATE_HZ];
    let (lat_g, g_pitch, g_yaw) = (
        LAT_G.to_string(),
        G_PITCH_DEG.to_string(),
        G_YAW_DEG.to_string(),
    );
    let args_g = [
        &port_s, "44", &lat_g, &lon0, "512.5", "0", SEND_S, RATE_HZ, &g_pitch, &g_yaw,
    ];
    let (a, b, g) = tokio::join!(
        Autopilot::start(&py, &args_a, true),
        Autopilot::start(&py, &args_b, false),
        Autopilot::start(&py, &args_g, true),
    );

    let mut c = srv.client().await;
    let bad = open_with(&mut c, Some(300))
        .await
        .expect_err("system id 300");
    assert_eq!(bad.code(), tonic::Code::InvalidArgument);
    assert!(
        bad.message().contains("mavlink_system_id"),
        "{}",
        bad.message()
    );
    let sa = open_with(&mut c, Some(42)).await.expect("open a");
    let sb = open_with(&mut c, Some(43)).await.expect("open b");
    let sc = open_with(&mut c, None).await.expect("open c");

    for seq in 1..=FRAMES {
        let mut f = frames(&sa, seq, seq, W, H);
        if seq == OWN_FIX_SEQ {
            f[0].gps = Some(proto::Gps {
                lat: 1.5,
                lon: 2.5,
                alt: 3.5,
            });
        }
        let acks = stream(&mut c, f).await.expect("stream a");
        assert_eq!(statuses(&acks), vec![AckStatus::AckStored], "{acks:?}");
        tokio::time::sleep(FRAME_GAP).await;
    }
    for id in [&sb, &sc] {
        let acks = stream(&mut c, frames(id, 1, 3, W, H))
            .await
            .expect("stream");
        assert_eq!(statuses(&acks), vec![AckStatus::AckStored; 3]);
    }
    // The colour-only drones: one with a gimbal at a fixed pitch that does not report, one
    // whose gimbal reports its attitude.
    let sd = colour_only(&mut c, "gimbal-drone", 42, Some(GIMBAL_PITCH_DEG)).await;
    let se = colour_only(&mut c, "gimbal-status-drone", 44, None).await;

    let t0 = a.t0;
    tokio::join!(a.stop(), b.stop(), g.stop());

    let fa = frame_gps(
        &srv.get_json(&format!("/api/v1/sessions/{sa}/frames?limit=100"))
            .await,
    );
    assert_eq!(fa.len(), FRAMES as usize);
    for (seq, gps, at) in &fa {
        let (lat, lon, alt) = gps.unwrap_or_else(|| panic!("frame {seq} has no position"));
        if *seq == OWN_FIX_SEQ {
            assert_eq!((lat, lon, alt), (1.5, 2.5, 3.5), "a frame's own gps wins");
            continue;
        }
        let t = chrono::DateTime::parse_from_rfc3339(at)
            .expect("time")
            .timestamp_micros() as f64
            * 1e-6;
        let want = LAT0 + DLAT * (t - t0);
        // Samples are timed by the autopilot's clock and carried on with its velocity past
        // the newest: what is left is the frame's own arrival jitter. 0.15 s of flight, ~0.3 m.
        assert!(
            (lat - want).abs() < DLAT * 0.15,
            "frame {seq}: lat {lat}, flown {want}"
        );
        assert!(
            (lon - LON0).abs() < 1e-7 && (alt - 512.5).abs() < 1e-3,
            "frame {seq}: {gps:?}"
        );
    }
    let fb = frame_gps(
        &srv.get_json(&format!("/api/v1/sessions/{sb}/frames?limit=100"))
            .await,
    );
    assert!(
        fb.iter().all(|(_, g, _)| g
            .is_some_and(|(lat, lon, _)| (lat - LAT_B).abs() < 1e-7 && (lon - LON_B).abs() < 1e-7)),
        "{fb:?}"
    );
    let fc = frame_gps(
        &srv.get_json(&format!("/api/v1/sessions/{sc}/frames?limit=100"))
            .await,
    );
    assert!(fc.iter().all(|(_, g, _)| g.is_none()), "{fc:?}");
    assert_eq!(srv.session(&sa).await["mavlink_system_id"], 42);
    assert_eq!(srv.session(&sd).await["camera_pitch_deg"], GIMBAL_PITCH_DEG);

    // The colour-only drone's person: on the ground ahead of it along its heading.
    let fd = frame_gps(
        &srv.get_json(&format!("/api/v1/sessions/{sd}/frames?limit=100"))
            .await,
    );
    let fixes: Vec<(f64, f64)> = fd.iter().filter_map(|f| f.1.map(|g| (g.0, g.1))).collect();
    assert_eq!(fixes.len(), FRAMES_D as usize, "{fd:?}");
    let n = fixes.len() as f64;
    let (lat_d, lon_d) = (
        fixes.iter().map(|f| f.0).sum::<f64>() / n,
        fixes.iter().map(|f| f.1).sum::<f64>() / n,
    );
    let find = find_of(&srv, "gimbal-drone").await;
    let enu = gs_geo::EnuFrame::new(gs_core::GeoFix::new(lat_d, lon_d, 512.5).expect("fix"));
    let at = enu.to_enu(&fix_of(&find));
    let want =
        nalgebra::Vector2::new(YAW_DEG.to_radians().sin(), YAW_DEG.to_radians().cos()) * ahead_m();
    // The drone flew 4.4 m north while the frames came: the filtered find lags its newest.
    assert!(
        (at.xy() - want).norm() < 3.0,
        "find at {at} from the drone's mean position, expected {want}: {find}"
    );

    // The reporting gimbal's drone hovers: its gimbal looks G_YAW_DEG right of the heading,
    // G_PITCH_DEG down, and the person is on the ground there.
    assert_eq!(srv.session(&se).await["camera_pitch_deg"], Value::Null);
    let find = find_of(&srv, "gimbal-status-drone").await;
    let enu = gs_geo::EnuFrame::new(gs_core::GeoFix::new(LAT_G, LON0, 512.5).expect("fix"));
    let at = enu.to_enu(&fix_of(&find));
    let (bearing, ahead) = (
        (YAW_DEG + G_YAW_DEG).to_radians(),
        REL_ALT_M / (-G_PITCH_DEG).to_radians().tan(),
    );
    let want = nalgebra::Vector2::new(bearing.sin(), bearing.cos()) * ahead;
    assert!(
        (at.xy() - want).norm() < 2.0,
        "find at {at} from the hovering drone, expected {want}: {find}"
    );

    // Telemetry stops: a later frame is stored without a position.
    tokio::time::sleep(Duration::from_millis(1200)).await;
    let acks = stream(&mut c, frames(&sa, FRAMES + 1, FRAMES + 1, W, H))
        .await
        .expect("stream");
    assert_eq!(statuses(&acks), vec![AckStatus::AckStored]);
    let last = frame_gps(
        &srv.get_json(&format!("/api/v1/sessions/{sa}/frames?limit=100"))
            .await,
    );
    assert_eq!(
        last.last().map(|l| l.1),
        Some(None),
        "stale telemetry is not used"
    );
    srv.terminate();
}
