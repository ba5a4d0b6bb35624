//! The SLAM store queries and endpoints on both backends: simulator frames run through the real
//! SLAM stage, are committed with their outputs, and are read back over HTTP (trajectory in
//! JSON and TUM, keyframes and their images, map products, jobs).

use crate::store_support::{at, frame, serve};
use groundstation::pipeline::stages::slam::SlamStage;
use groundstation::pipeline::{PipelineKind, SessionInfo, Stage, StageContext};
use groundstation::store::{FrameRecord, NewSession, SessionStatus, Store};
use gs_sim::{SimConfig, Simulator};
use reqwest::StatusCode;
use serde_json::{json, Value};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

const SESSION: &str = "s-slam";
/// Frames recorded (an arc of the loop flight).
const FRAMES: usize = 30;
/// Half resolution keeps the debug-build stage fast.
const SCALE: f64 = 0.5;
/// How long the backend or a job may take in a debug build.
const WAIT: Duration = Duration::from_secs(60);

fn sim() -> Simulator {
    Simulator::new(SimConfig::loop_flight().scaled(SCALE)).expect("sim")
}

/// The recorded frames with their SLAM outputs (computed once for both backends).
fn recorded() -> &'static Vec<FrameRecord> {
    static FRAMES_CELL: OnceLock<Vec<FrameRecord>> = OnceLock::new();
    FRAMES_CELL.get_or_init(|| {
        let sim = sim();
        let info = Arc::new(SessionInfo {
            id: SESSION.into(),
            drone_id: "drone-slam".into(),
            intrinsics: sim.config().intrinsics.clone(),
            depth_scale: sim.config().depth_scale,
            frame_rate: 30.0,
            pipelines: vec![PipelineKind::Slam],
            store_frames: false,
            detector_2d: None,
            wait_for_perception: false,
            gps_sigma_m: None,
        });
        let mut stage = SlamStage::new(&info).expect("stage");
        let mut out = Vec::new();
        for i in 0..FRAMES {
            let f = sim.render(i).expect("render").frame;
            let mut ctx = StageContext::new(info.clone());
            if i + 1 == FRAMES {
                // The last frame carries everything the backend still had to say.
                assert!(stage.finish(&mut ctx, WAIT).expect("finish"));
            }
            stage.process(&f, &mut ctx).expect("process");
            let mut rec = frame(SESSION, f.seq);
            rec.timestamp_ns = f.timestamp_ns;
            rec.width = f.color.width;
            rec.height = f.color.height;
            rec.has_depth = true;
            rec.color = None;
            rec.outputs = ctx.outputs;
            out.push(rec);
        }
        out
    })
}

async fn record_session(store: &Store) {
    let sim = sim();
    store
        .create_session(&NewSession {
            id: SESSION.into(),
            drone_id: "drone-slam".into(),
            intrinsics: sim.config().intrinsics.clone(),
            depth_scale: sim.config().depth_scale,
            frame_rate: 30.0,
            pipelines: vec![PipelineKind::Slam],
            store_frames: false,
            detector_2d: None,
            wait_for_perception: false,
            gps_sigma_m: None,
            mavlink_system_id: None,
            camera_pitch_deg: None,
            started_at: at(0),
        })
        .await
        .expect("create");
    store.commit_frames(recorded()).await.expect("commit");
}

async fn get(url: &str) -> reqwest::Response {
    reqwest::get(url).await.expect("request")
}

async fn get_json(url: &str, want: StatusCode) -> Value {
    let r = get(url).await;
    assert_eq!(r.status(), want, "{url}");
    r.json().await.expect("json")
}

async fn post_job(base: &str, session: &str, body: &str) -> reqwest::Response {
    reqwest::Client::new()
        .post(format!("{base}/api/v1/sessions/{session}/jobs"))
        .header("content-type", "application/json")
        .body(body.to_owned())
        .send()
        .await
        .expect("post")
}

/// Polls a job until it leaves queued/running.
async fn wait_job(base: &str, id: &str) -> Value {
    let t = std::time::Instant::now();
    loop {
        let j = get_json(&format!("{base}/api/v1/jobs/{id}"), StatusCode::OK).await;
        if j["status"] == "done" || j["status"] == "failed" {
            return j;
        }
        assert!(t.elapsed() < WAIT, "job {id} still {}", j["status"]);
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The vertex count a PLY header declares.
fn ply_vertices(body: &str) -> usize {
    assert!(
        body.starts_with("ply\n"),
        "not a PLY: {:?}",
        &body[..body.len().min(40)]
    );
    let header = &body[..body.find("end_header").expect("PLY header end")];
    header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .expect("vertex element")
        .trim()
        .parse()
        .expect("vertex count")
}

/// occupancy.json places the grid: its size is the PNG's and every keyframe's camera lands
/// on a free cell of it (the rays that carve free space start there).
async fn check_grid_frame(s: &str, grid: &image::DynamicImage, kfs: &[Value]) {
    /// gs-slam's grey value of a free cell.
    const FREE: u8 = 255;
    let f = get_json(&format!("{s}/map/occupancy.json"), StatusCode::OK).await;
    assert_eq!(f["session_id"], SESSION);
    assert_eq!(f["width"].as_u64(), Some(u64::from(grid.width())), "{f}");
    assert_eq!(f["height"].as_u64(), Some(u64::from(grid.height())), "{f}");
    let v = |k: &str| -> Vec<f64> {
        f[k].as_array()
            .expect("array")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect()
    };
    let (ax, ay, origin) = (v("x_axis"), v("y_axis"), v("origin"));
    let cell = f["cell"].as_f64().expect("cell");
    let grey = grid.to_luma8();
    for k in kfs {
        let p: Vec<f64> = (0..3)
            .map(|i| k["pose"][i].as_f64().expect("position"))
            .collect();
        let dot = |a: &[f64]| a.iter().zip(&p).map(|(x, y)| x * y).sum::<f64>();
        let col = (dot(&ax) / cell).floor() - origin[0];
        let row = (dot(&ay) / cell).floor() - origin[1];
        assert!(
            (0.0..f64::from(grid.width())).contains(&col)
                && (0.0..f64::from(grid.height())).contains(&row),
            "keyframe {k} off the grid at ({col}, {row})"
        );
        assert_eq!(
            grey.get_pixel(col as u32, row as u32)[0],
            FREE,
            "keyframe {k}"
        );
    }
}

async fn store_queries(store: Store) {
    record_session(&store).await;
    let rows = store.trajectory(SESSION).await.expect("trajectory");
    assert_eq!(rows.len(), FRAMES);
    assert!(rows
        .iter()
        .all(|r| r.pose.is_some() && r.reference.is_some()));
    let kfs = store.latest_keyframes(SESSION).await.expect("keyframes");
    let made = recorded()
        .iter()
        .filter(|f| f.outputs.keyframe.is_some())
        .count();
    assert!(made >= 2, "{made} keyframes");
    assert_eq!(kfs.len(), made);
    let version = store.latest_map_version(SESSION).await.expect("version");
    assert!(
        version > 0,
        "the backend's optimisation made no map version"
    );
    // Each keyframe's listed pose is its pose in the version it points at, else its own.
    let updates: Vec<_> = recorded()
        .iter()
        .flat_map(|f| f.outputs.slam.map_update.clone())
        .collect();
    for k in &kfs {
        match updates.iter().rev().find(|u| u.kf_id == k.kf_id) {
            Some(u) => {
                assert!(k.map_version > 0);
                let d = k.pose.iter().zip(&u.pose).map(|(a, b)| (a - b).abs());
                assert!(d.fold(0.0, f64::max) < 1e-12, "keyframe {}", k.kf_id);
            }
            None => assert_eq!(k.map_version, 0),
        }
    }
    let edges = store.list_edges(SESSION).await.expect("edges");
    let stored: usize = recorded().iter().map(|f| f.outputs.edges.len()).sum();
    assert_eq!(edges.len(), stored);
    assert!(edges.len() >= made - 1);
    let images = store.keyframe_images(SESSION).await.expect("images");
    assert_eq!(images.len(), made);
    assert!(images
        .iter()
        .zip(&kfs)
        .all(|(i, k)| i.pose == k.pose && i.kf_id == k.kf_id));
}
on_both!(store_queries);

async fn rest_endpoints(store: Store) {
    record_session(&store).await;
    let (base, _state) = serve(store.clone()).await;
    let s = format!("{base}/api/v1/sessions/{SESSION}");

    let traj = get_json(&format!("{s}/trajectory"), StatusCode::OK).await;
    let poses = traj["poses"].as_array().expect("poses");
    assert_eq!(poses.len(), FRAMES);
    assert_eq!(poses[0]["tracking_state"], "initializing");
    assert_eq!(poses[1]["tracking_state"], "ok");
    let tail = get_json(
        &format!("{s}/trajectory?offset={}", FRAMES - 2),
        StatusCode::OK,
    )
    .await;
    assert_eq!(
        tail["poses"].as_array().expect("poses")[..],
        poses[FRAMES - 2..]
    );
    assert_eq!(tail["page"]["total"].as_u64(), Some(FRAMES as u64));
    let kfs = get_json(&format!("{s}/keyframes"), StatusCode::OK).await;
    let kfs = kfs["keyframes"].as_array().expect("keyframes").clone();
    let one = get_json(&format!("{s}/keyframes?limit=1"), StatusCode::OK).await;
    assert_eq!(one["keyframes"].as_array().expect("one")[..], kfs[..1]);
    assert_eq!(one["page"]["total"].as_u64(), Some(kfs.len() as u64));
    // A keyframe's own frame sits exactly at the keyframe's latest pose.
    for k in &kfs {
        let p = poses
            .iter()
            .find(|p| p["seq"] == k["seq"])
            .expect("keyframe frame");
        let (a, b) = (
            p["pose"].as_array().expect("pose"),
            k["pose"].as_array().expect("pose"),
        );
        for (x, y) in a.iter().zip(b) {
            let (x, y) = (x.as_f64().expect("f64"), y.as_f64().expect("f64"));
            assert!((x - y).abs() < 1e-9, "frame {p} vs keyframe {k}");
        }
    }

    let tum = get(&format!("{s}/trajectory?format=tum")).await;
    assert_eq!(tum.status(), StatusCode::OK);
    let tum = tum.text().await.expect("text");
    let lines: Vec<&str> = tum.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(lines.len(), FRAMES);
    for (l, p) in lines.iter().zip(poses) {
        let v: Vec<f64> = l
            .split_whitespace()
            .map(|x| x.parse().expect("number"))
            .collect();
        assert_eq!(v.len(), 8);
        assert!((v[0] - p["timestamp"].as_f64().expect("ts")).abs() < 1e-6);
        assert!((v[1] - p["pose"][0].as_f64().expect("tx")).abs() < 1e-6);
    }
    for bad in ["format=xml", "fmt=tum"] {
        let e = get_json(&format!("{s}/trajectory?{bad}"), StatusCode::BAD_REQUEST).await;
        assert_eq!(e["error"]["code"], "invalid_argument", "{bad}");
    }

    let kf = kfs[1]["kf_id"].as_u64().expect("kf id");
    let color = get(&format!("{s}/keyframes/{kf}/color.jpg")).await;
    assert_eq!(color.status(), StatusCode::OK);
    let img = image::load_from_memory(&color.bytes().await.expect("bytes")).expect("jpeg");
    assert_eq!(img.width(), sim().config().intrinsics.width);
    let depth = get(&format!("{s}/keyframes/{kf}/depth.png")).await;
    assert_eq!(depth.status(), StatusCode::OK);
    let img = image::load_from_memory(&depth.bytes().await.expect("bytes")).expect("png");
    assert!(matches!(img, image::DynamicImage::ImageLuma16(_)));
    get_json(
        &format!("{s}/keyframes/999/color.jpg"),
        StatusCode::NOT_FOUND,
    )
    .await;
    get_json(
        &format!("{s}/keyframes/x/depth.png"),
        StatusCode::BAD_REQUEST,
    )
    .await;

    let ply = get(&format!("{s}/map.ply")).await;
    assert_eq!(ply.status(), StatusCode::OK);
    let ply = ply.text().await.expect("ply");
    let n = ply_vertices(&ply);
    assert!(n > 0);
    assert_eq!(
        ply[ply.find("end_header\n").expect("end") + 11..]
            .lines()
            .count(),
        n
    );
    let pcd = get(&format!("{s}/map.pcd"))
        .await
        .text()
        .await
        .expect("pcd");
    assert!(
        pcd.contains(&format!("\nPOINTS {n}\n")),
        "PCD and PLY disagree"
    );
    let occ = get(&format!("{s}/map/occupancy.png")).await;
    assert_eq!(occ.status(), StatusCode::OK);
    let grid = image::load_from_memory(&occ.bytes().await.expect("bytes")).expect("png");
    assert!(grid.width() > 0 && grid.height() > 0);
    check_grid_frame(&s, &grid, &kfs).await;
    crate::api_slam_octree::check_octree(&s, &ply, &kfs).await;

    for path in [
        "trajectory",
        "keyframes",
        "map.ply",
        "map/occupancy.png",
        "map/occupancy.json",
        "map.bt",
    ] {
        let e = get_json(
            &format!("{base}/api/v1/sessions/nope/{path}"),
            StatusCode::NOT_FOUND,
        )
        .await;
        assert_eq!(e["error"]["code"], "not_found", "{path}");
    }

    // Jobs: refused bodies, then a re-optimisation that makes a new map version.
    for bad in [
        r#"{"kind":"defrag"}"#,
        "not json",
        r#"{"kind":"reoptimize","x":1}"#,
    ] {
        let r = post_job(&base, SESSION, bad).await;
        assert_eq!(r.status(), StatusCode::BAD_REQUEST, "{bad}");
    }
    assert_eq!(
        post_job(&base, "nope", r#"{"kind":"reoptimize"}"#)
            .await
            .status(),
        StatusCode::NOT_FOUND
    );
    get_json(&format!("{base}/api/v1/jobs/nope"), StatusCode::NOT_FOUND).await;
    let before = traj["map_version"].as_u64().expect("version");
    let r = post_job(&base, SESSION, r#"{"kind":"reoptimize"}"#).await;
    assert_eq!(r.status(), StatusCode::ACCEPTED);
    let job: Value = r.json().await.expect("job");
    assert_eq!(job["status"], "queued");
    assert_eq!(job["kind"], "reoptimize");
    let done = wait_job(&base, job["id"].as_str().expect("id")).await;
    assert_eq!(done["status"], "done", "{done}");
    let version = done["result"]["map_version"].as_u64().expect("version");
    assert!(version > before);
    assert!(done["result"]["final_cost"].as_f64() <= done["result"]["initial_cost"].as_f64());
    let traj = get_json(&format!("{s}/trajectory"), StatusCode::OK).await;
    assert_eq!(traj["map_version"], json!(version));

    // A settled session serves the products a rebuild cached.
    store.close_session(SESSION, at(100)).await.expect("close");
    let rec = store
        .get_session(SESSION)
        .await
        .expect("get")
        .expect("session");
    assert_ne!(rec.status, SessionStatus::Open);
    let r = post_job(&base, SESSION, r#"{"kind":"rebuild_map"}"#).await;
    let job: Value = r.json().await.expect("job");
    let done = wait_job(&base, job["id"].as_str().expect("id")).await;
    assert_eq!(done["status"], "done", "{done}");
    assert_eq!(done["result"]["map_version"], json!(version));
    let cached = store
        .get_map_product(SESSION, version, "ply")
        .await
        .expect("cache")
        .expect("cached ply");
    assert_eq!(
        ply_vertices(&String::from_utf8(cached.data.clone()).expect("utf-8")),
        done["result"]["points"].as_u64().expect("points") as usize
    );
    let served = get(&format!("{s}/map.ply"))
        .await
        .bytes()
        .await
        .expect("bytes");
    assert_eq!(served.as_ref(), cached.data.as_slice());
}
on_both!(rest_endpoints);
