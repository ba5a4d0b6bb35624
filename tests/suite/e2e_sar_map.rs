//! The SAR map end to end over the real binary: a simulated drone with GNSS (RTK, 10 Hz) and
//! odometry streams the people-crossing sequence with PIPELINE_MTDT_3D; its people become
//! finds near the drone, served over REST and the global SSE stream; every export is read by
//! an independent library (geojson-validator, fastkml, gpxpy; tests/py/geo_check.py); and the
//! WGS84 <-> ENU conversion agrees with pymap3d to a millimetre. A fix outside the Earth
//! leaves its frame stored, without it, and the ack says so.

use crate::e2e_support::*;
use groundstation::ingest::synth::encode_rgbd;
use groundstation::proto::{self, AckStatus};
use gs_core::GeoFix;
use gs_geo::EnuFrame;
use gs_sim::{GeoSpec, SimConfig, Simulator};
use nalgebra::Vector3;
use serde_json::Value;

/// Frames streamed (the 3D tracker confirms a person after 8).
const FRAMES: usize = 60;
/// Frames the second drone streams: fewer sightings than confirm a find.
const GLIMPSE_FRAMES: usize = 8;
/// How far east of the first the second drone flies, metres (its people are others).
const GLIMPSE_EAST_M: f64 = 80.0;
/// A fix every this many frames (10 Hz at 30 fps).
const GPS_EVERY: usize = 3;
/// RTK-class receiver, metres.
const GPS_SIGMA_M: f64 = 0.03;
/// Agreement with pymap3d, metres.
const REFERENCE_TOLERANCE_M: f64 = 1e-3;

fn origin() -> GeoFix {
    GeoFix::new(46.55, 7.98, 2100.0).expect("fix")
}

fn python() -> Option<std::ffi::OsString> {
    let py = std::env::var_os("GS_TEST_PYTHON").filter(|p| !p.is_empty());
    if py.is_none() {
        eprintln!("note: GS_TEST_PYTHON unset (a venv with pymap3d, geojson-validator, fastkml, gpxpy), skipping");
    }
    py
}

fn script() -> String {
    format!("{}/tests/py/geo_check.py", env!("CARGO_MANIFEST_DIR"))
}

async fn check(py: &std::ffi::OsStr, what: &str, body: &str, ext: &str) -> Value {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join(format!("doc.{ext}"));
    std::fs::write(&path, body).expect("write");
    python_json(py, &[&script(), what, path.to_str().expect("utf-8")]).await
}

#[tokio::test]
async fn enu_conversion_agrees_with_pymap3d_to_a_millimetre() {
    let Some(py) = python() else { return };
    let o = origin();
    let frame = EnuFrame::new(o);
    let enu: Vec<Vector3<f64>> = (0..40)
        .map(|i| {
            let a = i as f64 * 0.7;
            Vector3::new(3000.0 * a.cos(), 2000.0 * a.sin(), 40.0 * a.sin())
        })
        .collect();
    let geo: Vec<[f64; 3]> = enu
        .iter()
        .map(|e| {
            let g = frame.to_geo(e).expect("on Earth");
            [g.lat, g.lon, g.alt]
        })
        .collect();
    let body = serde_json::to_string(&geo).expect("json");
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("points.json");
    std::fs::write(&path, body).expect("write");
    let origin_arg = format!("{},{},{}", o.lat, o.lon, o.alt);
    let reference = python_json(
        &py,
        &[&script(), "enu", &origin_arg, path.to_str().expect("utf-8")],
    )
    .await;
    for (mine, theirs) in enu.iter().zip(reference.as_array().expect("list")) {
        let t: Vec<f64> = theirs
            .as_array()
            .expect("xyz")
            .iter()
            .filter_map(Value::as_f64)
            .collect();
        let err = (mine - Vector3::new(t[0], t[1], t[2])).norm();
        assert!(err < REFERENCE_TOLERANCE_M, "{mine} vs {t:?}: {err} m");
    }
}

/// The sequence with GNSS and odometry, and the camera's ENU positions by seq.
fn render() -> (Vec<proto::Frame>, SimConfig, Vec<Vector3<f64>>) {
    render_at(origin(), FRAMES)
}

/// The first `n` frames of the sequence flown at `at`.
fn render_at(at: GeoFix, n: usize) -> (Vec<proto::Frame>, SimConfig, Vec<Vector3<f64>>) {
    let mut cfg = SimConfig::people_crossing().scaled(0.5);
    cfg.frames = n;
    cfg.geo = Some(GeoSpec {
        sigma_m: GPS_SIGMA_M,
        every: GPS_EVERY,
        ..GeoSpec::at(at)
    });
    let sim = Simulator::new(cfg.clone()).expect("sim");
    let mut frames = Vec::new();
    let mut cams = Vec::new();
    for i in 0..n {
        let f = sim.render(i).expect("render");
        cams.push(f.pose.translation.vector);
        frames.push(encode_rgbd(&f.frame));
    }
    (frames, cfg, cams)
}

/// Opens a 3D session of `drone` with an RTK receiver; its id.
async fn open_gnss(
    c: &mut proto::ingest_client::IngestClient<tonic::transport::Channel>,
    drone: &str,
    cfg: &SimConfig,
) -> String {
    c.open_session(proto::OpenSessionRequest {
        drone_id: drone.into(),
        intrinsics: Some(groundstation::ingest::synth::proto_intrinsics(
            &cfg.intrinsics,
        )),
        depth_scale: cfg.depth_scale,
        frame_rate: cfg.fps as f32,
        pipelines: vec![proto::Pipeline::Mtdt3d as i32],
        wait_for_perception: Some(true),
        store_frames: Some(true),
        gps_sigma_m: Some(GPS_SIGMA_M),
        ..Default::default()
    })
    .await
    .expect("open")
    .into_inner()
    .session_id
}

#[tokio::test]
async fn people_seen_by_a_gnss_drone_become_finds_on_the_map_in_every_format() {
    let Some(py) = python() else { return };
    let (mut frames, cfg, cams) = render();
    // One fix outside the Earth: the frame is stored without it.
    let bad_seq = 2;
    frames[bad_seq as usize - 1].gps = Some(proto::Gps {
        lat: 95.0,
        lon: 7.0,
        alt: 0.0,
    });
    let srv = Server::start("sqlite::memory:", &[("GS_QUEUE_LEN", "256")]);
    let events = reqwest::get(format!("{}/api/v1/events", srv.http))
        .await
        .expect("subscribe");
    assert!(events.status().is_success());
    let mut c = srv.client().await;
    let id = open_gnss(&mut c, "rtk-drone", &cfg).await;
    let acks = stream(&mut c, for_session(&frames, &id))
        .await
        .expect("stream");
    assert!(
        statuses(&acks).iter().all(|s| *s == AckStatus::AckStored),
        "{acks:?}"
    );
    let bad = acks.iter().find(|a| a.seq == bad_seq).expect("ack");
    assert!(
        bad.reason.contains("stored without its gps") && bad.reason.contains("95"),
        "{}",
        bad.reason
    );
    wait_processed(&srv, &id, "mtdt3d", FRAMES as u64).await;

    // The global stream told of the finds.
    let got = tokio::time::timeout(
        std::time::Duration::from_secs(30),
        sse_until(events, |m| m.iter().any(|(n, _)| n == "find")),
    )
    .await
    .expect("a find event");
    let (_, first) = got.iter().find(|(n, _)| n == "find").expect("find");
    assert_eq!(first["payload"]["change"], "new", "{first}");
    assert_eq!(first["session_id"], Value::String(id.clone()));

    // Finds: near the (hovering) drone, as uncertain as the person is far from it: the
    // rotation of its odometry to ENU is unknown while it does not move.
    // A new track's sightings are held half a second before they join a find: wait until the
    // map stops changing.
    let mut list = srv.get_json("/api/v1/finds").await;
    let mut same_since = std::time::Instant::now();
    let t0 = std::time::Instant::now();
    while same_since.elapsed() < std::time::Duration::from_secs(1)
        && t0.elapsed() < std::time::Duration::from_secs(15)
    {
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
        let now = srv.get_json("/api/v1/finds").await;
        if now != list {
            list = now;
            same_since = std::time::Instant::now();
        }
    }
    let finds = list["finds"].as_array().expect("finds");
    assert!(!finds.is_empty(), "{list}");
    let enu = EnuFrame::new(origin());
    let cam = cams[FRAMES - 1];
    for f in finds {
        assert_eq!(f["drones"], serde_json::json!(["rtk-drone"]), "{f}");
        let at = GeoFix::new(
            f["lat"].as_f64().expect("lat"),
            f["lon"].as_f64().expect("lon"),
            f["alt"].as_f64().expect("alt"),
        )
        .expect("fix");
        let d = (enu.to_enu(&at) - cam).xy().norm();
        let sigma = f["sigma_m"].as_f64().expect("sigma");
        assert!(sigma > 1.0 && sigma < 10.0, "{f}");
        assert!(d <= sigma, "find {d} m from the drone, sigma {sigma}: {f}");
        assert_eq!(f["latest"]["session_id"], Value::String(id.clone()));
    }
    // Filters: a box around the field keeps them, one elsewhere none; a bad box is a 400.
    let o = origin();
    let near = format!(
        "{},{},{},{}",
        o.lon - 0.01,
        o.lat - 0.01,
        o.lon + 0.01,
        o.lat + 0.01
    );
    let kept = srv.get_json(&format!("/api/v1/finds?bbox={near}")).await;
    assert_eq!(kept["finds"].as_array().map(Vec::len), Some(finds.len()));
    let none = srv.get_json("/api/v1/finds?bbox=0,0,1,1").await;
    assert_eq!(none["finds"].as_array().map(Vec::len), Some(0));
    let r = reqwest::get(format!("{}/api/v1/finds?bbox=1,2,3", srv.http))
        .await
        .expect("get");
    assert_eq!(r.status(), 400);
    let body: Value = r.json().await.expect("json");
    assert!(
        body["error"]["message"]
            .as_str()
            .unwrap_or("")
            .contains("bbox"),
        "{body}"
    );

    // Confirmed (two drones, or seen often) and tentative (a glimpse) partition the finds.
    let of = |v: &Value| v["finds"].as_array().map_or(0, Vec::len);
    let confirmed = srv.get_json("/api/v1/finds?confirmed=true").await;
    let tentative = srv.get_json("/api/v1/finds?confirmed=false").await;
    assert_eq!(of(&confirmed) + of(&tentative), finds.len());
    let cfg = gs_geo::MergeConfig::default();
    for f in finds {
        let sightings = f["sightings"].as_u64().expect("sightings");
        let glimpse =
            sightings < cfg.confirm_sightings && f["drones"].as_array().map(Vec::len) == Some(1);
        assert_eq!(f["confirmed"], Value::Bool(!glimpse), "{f}");
    }
    assert!(
        of(&confirmed) >= 1,
        "a person seen all flight is confirmed: {list}"
    );
    let r = reqwest::get(format!("{}/api/v1/finds?confirmed=maybe", srv.http))
        .await
        .expect("get");
    assert_eq!(r.status(), 400);

    let get = |p: String| {
        let url = format!("{}{p}", srv.http);
        async move {
            let r = reqwest::get(url).await.expect("get");
            assert!(r.status().is_success(), "{}", r.status());
            let ct = r.headers()[reqwest::header::CONTENT_TYPE]
                .to_str()
                .expect("ct")
                .to_string();
            (ct, r.text().await.expect("body"))
        }
    };
    let (ct, gj) = get("/api/v1/finds.geojson".into()).await;
    assert_eq!(ct, "application/geo+json");
    let v = check(&py, "geojson", &gj, "geojson").await;
    assert_eq!(v["structure"], serde_json::json!({}), "{v}");
    assert_eq!(v["invalid"], serde_json::json!({}), "{v}");
    assert!(
        v["problematic"]
            .as_array()
            .expect("list")
            .iter()
            .all(|p| p == "3d_coordinates"),
        "{v}"
    );
    assert_eq!(v["types"].as_array().map(Vec::len), Some(finds.len()));
    let (_, kml) = get("/api/v1/finds.kml".into()).await;
    let v = check(&py, "kml", &kml, "kml").await;
    let marks = v["placemarks"].as_array().expect("placemarks");
    assert_eq!(marks.len(), finds.len(), "{v}");
    for m in marks {
        let (lat, lon) = (
            m["lat"].as_f64().expect("lat"),
            m["lon"].as_f64().expect("lon"),
        );
        assert!(
            (lat - o.lat).abs() < 0.001 && (lon - o.lon).abs() < 0.001,
            "{m}"
        );
    }

    // The flight path: one fix per GPS_EVERY frames, less the one outside the Earth.
    let fixes = frames.iter().filter(|f| f.gps.is_some()).count() - 1;
    let (ct, gpx) = get(format!("/api/v1/sessions/{id}/path.gpx")).await;
    assert_eq!(ct, "application/gpx+xml");
    let v = check(&py, "gpx", &gpx, "gpx").await;
    assert_eq!(v["version"], "1.1");
    assert_eq!(v["points"].as_array().map(Vec::len), Some(fixes), "{v}");
    let (_, pj) = get(format!("/api/v1/sessions/{id}/path.geojson")).await;
    let v = check(&py, "geojson", &pj, "geojson").await;
    assert_eq!(v["types"], serde_json::json!(["LineString"]), "{v}");
    assert_eq!(v["invalid"], serde_json::json!({}), "{v}");
    let frames_list = srv
        .get_json(&format!("/api/v1/sessions/{id}/frames?limit=5"))
        .await;
    let rows = frames_list["frames"].as_array().expect("frames");
    assert!(
        rows[0]["gps"]["lat"].as_f64().is_some(),
        "seq 1 carried a fix: {frames_list}"
    );
    assert!(
        rows[1]["gps"].is_null(),
        "seq 2's fix was outside the Earth"
    );

    // A second drone 80 m east glimpses its people for a few frames (its first sightings come
    // at the third): its finds are tentative, and the map page draws them so.
    let east = EnuFrame::new(origin())
        .to_geo(&Vector3::new(GLIMPSE_EAST_M, 0.0, 0.0))
        .expect("east");
    let (glimpse, gcfg, _) = render_at(east, GLIMPSE_FRAMES);
    let gid = open_gnss(&mut c, "glimpse-drone", &gcfg).await;
    stream(&mut c, for_session(&glimpse, &gid))
        .await
        .expect("stream");
    wait_processed(&srv, &gid, "mtdt3d", GLIMPSE_FRAMES as u64).await;
    let t0 = std::time::Instant::now();
    let tentative = loop {
        let t = srv.get_json("/api/v1/finds?confirmed=false").await;
        if of(&t) > 0 || t0.elapsed() > std::time::Duration::from_secs(15) {
            break t;
        }
        tokio::time::sleep(std::time::Duration::from_millis(200)).await;
    };
    assert!(
        of(&tentative) >= 1,
        "a glimpse is tentative: {tentative} of {}",
        srv.get_json("/api/v1/finds").await
    );
    for f in tentative["finds"].as_array().expect("finds") {
        assert_eq!(f["drones"], serde_json::json!(["glimpse-drone"]), "{f}");
        assert!(f["sightings"].as_u64() < Some(gs_geo::MergeConfig::default().confirm_sightings));
    }
    let finds = srv.get_json("/api/v1/finds").await;
    let finds = finds["finds"].as_array().expect("finds").clone();

    // The SAR map page in Chromium: a marker per find, tentative ones drawn (and listed) so,
    // the path, and a click on a marker shows its coordinates and crop.
    if let Some(browser) = crate::dashboard_chromium::chromium() {
        let check = format!("{}/tests/py/sar_map_check.py", env!("CARGO_MANIFEST_DIR"));
        let url = format!("{}/map", srv.http);
        let n = finds.len().to_string();
        let v = python_json(&py, &[&check, &browser, &url, &n]).await;
        assert_eq!(v["markers_drawn"], true, "{v}");
        assert_eq!(v["markers"].as_u64(), Some(finds.len() as u64), "{v}");
        assert_eq!(v["tentative"].as_u64(), Some(of(&tentative) as u64), "{v}");
        assert_eq!(v["tentative_listed"], v["tentative"], "{v}");
        assert_eq!(v["paths_drawn"], true, "{v}");
        assert_eq!(v["list"].as_u64(), Some(finds.len() as u64), "{v}");
        assert_eq!(v["leaflet_loaded"], true, "{v}");
        assert_eq!(v["detail_shown"], true, "{v}");
        assert_eq!(v["crop_shown"], true, "{v}");
        assert!(v["coords"].as_str().is_some_and(|c| c.contains(',')), "{v}");
    } else {
        eprintln!("note: chromium not installed, the SAR map page is not checked");
    }
}
