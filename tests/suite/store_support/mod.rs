//! Shared helpers of the store and API tests: fresh databases on both backends, sample records.
#![allow(dead_code)]

use chrono::{DateTime, TimeZone, Utc};
use groundstation::store::{Blob, FrameRecord, NewSession, StageOutputs, Store};

/// The environment variable naming the test PostgreSQL server.
pub const PG_ENV: &str = "GS_TEST_POSTGRES_URL";

/// A fresh file-backed SQLite store; keep the TempDir alive for the test's duration.
pub async fn sqlite_store() -> (Store, tempfile::TempDir) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("gs.db");
    let store = Store::connect(path.to_str().expect("utf-8 path"))
        .await
        .expect("open sqlite store");
    (store, dir)
}

/// A store on a fresh PostgreSQL database, or None (with a note) when the server is not set.
pub async fn pg_store() -> Option<Store> {
    let Ok(base) = std::env::var(PG_ENV) else {
        println!("skipping postgres: {PG_ENV} not set");
        return None;
    };
    let url = groundstation::store::admin::create_test_database(&base)
        .await
        .expect("create test database");
    Some(Store::connect(&url).await.expect("open postgres store"))
}

/// A fixed instant plus `secs` seconds (whole microseconds, which both backends keep exactly).
pub fn at(secs: i64) -> DateTime<Utc> {
    Utc.timestamp_opt(1_765_700_000 + secs, 123_456_000)
        .single()
        .expect("valid time")
}

/// A session of `drone` started at `at(start)`.
pub fn new_session(id: &str, drone: &str, start: i64) -> NewSession {
    NewSession {
        id: id.to_owned(),
        drone_id: drone.to_owned(),
        intrinsics: gs_core::Intrinsics::kinect(),
        depth_scale: 5000.0,
        frame_rate: 30.0,
        pipelines: vec![
            groundstation::pipeline::PipelineKind::Mtdt2d,
            groundstation::pipeline::PipelineKind::Slam,
        ],
        store_frames: true,
        detector_2d: None,
        wait_for_perception: false,
        gps_sigma_m: None,
        mavlink_system_id: None,
        camera_pitch_deg: None,
        started_at: at(start),
    }
}

/// A frame of `session` with a colour blob and no stage outputs.
pub fn frame(session: &str, seq: u64) -> FrameRecord {
    FrameRecord {
        session_id: session.to_owned(),
        seq,
        timestamp_ns: 1_000_000_000 + seq as i64 * 33_333_333,
        received_at: at(seq as i64),
        width: 640,
        height: 480,
        has_depth: seq.is_multiple_of(2),
        gps: None,
        color: Some(Blob {
            mime: "image/jpeg".into(),
            data: vec![0xff, 0xd8, seq as u8, 0xff, 0xd9],
        }),
        depth: None,
        outputs: StageOutputs::default(),
    }
}

/// Runs one async check on SQLite and on PostgreSQL as two tests.
#[macro_export]
macro_rules! on_both {
    ($check:ident) => {
        mod $check {
            #[tokio::test]
            async fn sqlite() {
                let (store, _dir) = $crate::store_support::sqlite_store().await;
                super::$check(store).await;
            }

            #[tokio::test]
            async fn postgres() {
                if let Some(store) = $crate::store_support::pg_store().await {
                    super::$check(store).await;
                }
            }
        }
    };
}

/// Serves the API over `store` on an ephemeral loopback port; returns its base URL and state.
pub async fn serve(store: Store) -> (String, groundstation::api::ApiState) {
    let state = groundstation::api::ApiState::new(store);
    let addr: std::net::SocketAddr = "127.0.0.1:0".parse().expect("addr");
    // The server lives until the test's runtime ends.
    let server = groundstation::api::serve_http(addr, state.clone(), std::future::pending())
        .await
        .expect("serve");
    (format!("http://{}", server.addr), state)
}
