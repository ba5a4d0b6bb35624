//! MAVLink telemetry as the other way to position frames: a real pymavlink autopilot (PyPI)
//! sends GLOBAL_POSITION_INT and ATTITUDE over UDP to `serve --mavlink-udp`; a session opened
//! with its system id gets the position interpolated to each frame's arrival, another system's
//! session gets that system's, a session without an id gets none, and a frame's own gps wins.

use crate::e2e_support::*;
use groundstation::proto::{self, AckStatus};
use serde_json::Value;
use std::time::Duration;

const W: u32 = 32;
const H: u32 = 24;
/// Where the first autopilot starts and how fast it flies north (about 2.2 m/s).
const LAT0: f64 = 46.5;
const LON0: f64 = 7.9;
const DLAT: f64 = 2e-5;
/// The second autopilot, far away (MAVLink 1).
const LAT_B: f64 = -33.9;
const LON_B: f64 = 151.2;
/// How long the autopilots send, seconds, and how often, Hz.
const SEND_S: &str = "5";
const RATE_HZ: &str = "20";
/// Frames sent to the first session, one every FRAME_GAP.
const FRAMES: u64 = 12;
const FRAME_GAP: Duration = Duration::from_millis(200);
/// The frame that carries its own fix.
const OWN_FIX_SEQ: u64 = 6;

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
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/py/mavlink_send.py");
    let port_s = port.to_string();
    let (lat0, lon0, dlat) = (LAT0.to_string(), LON0.to_string(), DLAT.to_string());
    let (lat_b, lon_b) = (LAT_B.to_string(), LON_B.to_string());
    let a = {
        let args = [
            script, &port_s, "42", &lat0, &lon0, "512.5", &dlat, SEND_S, RATE_HZ,
        ];
        let mut cmd = tokio::process::Command::new(&py);
        cmd.args(args).env("MAVLINK20", "1");
        tokio::spawn(async move { cmd.output().await })
    };
    let b = {
        let args = [
            script, &port_s, "43", &lat_b, &lon_b, "20", "0", SEND_S, RATE_HZ,
        ];
        let mut cmd = tokio::process::Command::new(&py);
        cmd.args(args).env_remove("MAVLINK20");
        tokio::spawn(async move { cmd.output().await })
    };
    // The autopilots start (python imports pymavlink) before the drones stream.
    tokio::time::sleep(Duration::from_millis(1500)).await;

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

    let out = a.await.expect("join").expect("python a");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sent: Value = serde_json::from_slice(
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .last()
            .expect("line")
            .as_bytes(),
    )
    .expect("json");
    let t0 = sent["t0"].as_f64().expect("t0");
    let out_b = b.await.expect("join").expect("python b");
    assert!(
        out_b.status.success(),
        "{}",
        String::from_utf8_lossy(&out_b.stderr)
    );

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
        // 50 ms between samples plus both processes' scheduling: 0.15 s of flight, ~0.3 m.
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
