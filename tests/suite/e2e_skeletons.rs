//! Skeletons and postures through the real binary: the first PETS09-S2L1 frames replayed with
//! the learned detector; each person's latest skeleton comes back over REST
//! (`/skeletons`) with its keypoints on the person and a standing posture, the track's states
//! carry the keypoints they were estimated on and the posture after, and the dashboard in
//! headless Chromium draws every skeleton with its posture.
//!
//! Data: PETS09 from GS_SHARED_DATA (skipped with a note when absent); the models from models/
//! (`bash scripts/models.sh`), required.

use crate::dashboard_chromium::{chromium, dump_dom};
use crate::e2e_learned::{clip_and_gt, models_dir, processed, replay_into};
use crate::e2e_support::Server;
use gs_mtdt::skeleton::MODEL_FILE;

/// Fewest people with a skeleton after the clip (PETS09 has 5-7 walkers in its first frames).
const MIN_SKELETONS: usize = 3;
/// Fewest keypoints of a walker seen whole.
const MIN_KEYPOINTS: usize = 8;
/// Frames of the RGB-D posture flight streamed.
const RGBD_FRAMES: usize = 45;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pets09_people_get_skeletons_and_postures_over_rest_and_on_the_dashboard() {
    let dir = tempfile::tempdir().expect("tempdir");
    let Some((clip, _)) = clip_and_gt(dir.path()) else {
        return;
    };
    let models = models_dir();
    assert!(
        models.join(MODEL_FILE).is_file(),
        "{} missing: run `bash scripts/models.sh`",
        models.join(MODEL_FILE).display()
    );
    let db = format!("sqlite://{}/gs.db", dir.path().display());
    // A full core for skeletons: their count does not depend on how loaded the machine is.
    let server = Server::start(
        &db,
        &[
            ("GS_MODELS_DIR", models.to_str().expect("utf-8")),
            ("GS_SKELETON_BUDGET", "1.0"),
        ],
    );
    let id = replay_into(&server, &clip, "learned").await;
    let session = server.session(&id).await;
    assert!(processed(&session) > 0, "{session}");

    let list = server
        .get_json(&format!("/api/v1/sessions/{id}/skeletons"))
        .await;
    let skeletons = list["skeletons"].as_array().expect("skeletons");
    println!("{} skeletons: {list}", skeletons.len());
    assert!(skeletons.len() >= MIN_SKELETONS, "{list}");
    let mut standing = 0;
    for s in skeletons {
        assert_eq!(s["kind"], "2d", "{s}");
        let b = &s["bbox"];
        let (x, y, w, h) = (
            b["x"].as_f64().expect("x"),
            b["y"].as_f64().expect("y"),
            b["w"].as_f64().expect("w"),
            b["h"].as_f64().expect("h"),
        );
        let kps = s["keypoints"].as_array().expect("keypoints");
        assert!(kps.len() >= 5, "{s}");
        for k in kps {
            let (kx, ky) = (k["x"].as_f64().expect("x"), k["y"].as_f64().expect("y"));
            // On the person: within the tracked box and a fifth of it around.
            assert!(
                kx > x - 0.2 * w && kx < x + 1.2 * w && ky > y - 0.2 * h && ky < y + 1.2 * h,
                "keypoint {k} off the box {b}"
            );
            assert!(
                k["xyz"].is_null(),
                "a colour-only session has no 3D keypoints"
            );
        }
        standing += usize::from(s["posture"] == "standing");
    }
    // Walkers stand (a few may show too little of their legs to tell).
    assert!(standing * 10 >= skeletons.len() * 7, "{list}");
    let whole = skeletons
        .iter()
        .filter(|s| s["keypoints"].as_array().map_or(0, Vec::len) >= MIN_KEYPOINTS)
        .count();
    assert!(whole >= 2, "{list}");

    // The track's states: keypoints where they were estimated, the posture from then on.
    let first = &skeletons[0];
    let track = server
        .get_json(&format!(
            "/api/v1/sessions/{id}/tracks/{}?kind=2d",
            first["track_id"]
        ))
        .await;
    let states = track["states"].as_array().expect("states");
    let with_kps: Vec<u64> = states
        .iter()
        .filter(|s| s["keypoints"].is_array())
        .map(|s| s["seq"].as_u64().expect("seq"))
        .collect();
    assert!(
        with_kps.contains(&first["seq"].as_u64().expect("seq")),
        "{track}"
    );
    assert!(
        with_kps.len() < states.len(),
        "refreshed, not on every frame"
    );
    let since = with_kps[0];
    for s in states.iter().filter(|s| s["seq"].as_u64() > Some(since)) {
        assert!(s["posture"].is_string(), "posture carried on {s}");
    }

    let Some(browser) = chromium() else {
        eprintln!("skipping the dashboard: chromium not installed (apt-get install chromium)");
        return;
    };
    let dom = dump_dom(&browser, &format!("{}/?live=0", server.http));
    let figures = dom.matches("class=\"skeleton\"").count();
    assert_eq!(figures, skeletons.len(), "one drawing a skeleton:\n{dom}");
    for s in skeletons {
        let n = s["keypoints"].as_array().map_or(0, Vec::len);
        let want = format!(
            "data-track=\"{}\" data-posture=\"{}\" data-keypoints=\"{n}\"",
            s["track_id"],
            s["posture"].as_str().unwrap_or("unknown")
        );
        assert!(dom.contains(&want), "{want} missing:\n{dom}");
    }
    assert!(dom.contains("<td>standing</td>"), "posture column:\n{dom}");
    server.terminate();
}

/// An RGB-D drone over gs-sim's posture scene (people standing, sitting and lying; the tuning
/// family): the skeletons served have keypoints lifted to 3D and a head pose near a true head.
/// (The 2D detectors rarely confirm the sitting and lying people there, so only who they
/// track gets a skeleton: a limit noted in BENCHMARKS.)
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_rgbd_drone_gets_3d_skeletons_and_head_poses() {
    use crate::e2e_support::{for_session, open_sim, statuses, stream_at};
    use groundstation::ingest::synth::encode_rgbd;
    use groundstation::proto;
    use gs_sim::{SimConfig, Simulator};

    let models = models_dir();
    assert!(
        models.join(MODEL_FILE).is_file(),
        "{} missing: run `bash scripts/models.sh`",
        models.join(MODEL_FILE).display()
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let db = format!("sqlite://{}/gs.db", dir.path().display());
    let server = Server::start(
        &db,
        &[
            ("GS_MODELS_DIR", models.to_str().expect("utf-8")),
            ("GS_SKELETON_BUDGET", "1.0"),
        ],
    );
    let mut client = server.client().await;
    let sim = Simulator::new(SimConfig::postures_a()).expect("sim");
    let id = open_sim(&mut client, sim.config(), proto::Pipeline::Mtdt2d).await;
    // The first 45 frames (1.5 s) of the pan.
    let n = RGBD_FRAMES.min(sim.len());
    let mut truth = Vec::new();
    let frames: Vec<proto::Frame> = (0..n)
        .map(|i| {
            let s = sim.render(i).expect("render");
            truth.push(s.people.clone());
            let mut f = s.frame;
            f.seq = i as u64 + 1;
            f.timestamp_ns = i as i64 * 1_000_000_000 / 30;
            encode_rgbd(&f)
        })
        .collect();
    // At the scene's 30 fps: a burst faster than a drone streams may overflow the store's
    // queue on a loaded machine (CI saw 4 of 45 dropped), which is not what this tests.
    let acks = stream_at(&mut client, for_session(&frames, &id), 30.0)
        .await
        .expect("stream");
    assert_eq!(acks.len(), n);
    let stored = statuses(&acks)
        .iter()
        .filter(|s| **s == proto::AckStatus::AckStored)
        .count();
    assert!(stored * 10 >= n * 9, "most frames stored: {acks:?}");
    // The stage may skip frames it fell behind on (and says so): wait until it handled all
    // that were stored.
    let t0 = std::time::Instant::now();
    loop {
        let s = server.get_json(&format!("/api/v1/sessions/{id}")).await;
        let handled = s["frames_processed"]["mtdt2d"].as_u64().unwrap_or(0)
            + s["frames_skipped"]["mtdt2d"].as_u64().unwrap_or(0);
        if handled >= stored as u64 {
            break;
        }
        assert!(t0.elapsed().as_secs() < 180, "2D stage stalled: {s}");
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }

    let list = server
        .get_json(&format!("/api/v1/sessions/{id}/skeletons"))
        .await;
    let skeletons = list["skeletons"].as_array().expect("skeletons");
    println!("{} skeletons", skeletons.len());
    assert!(!skeletons.is_empty(), "{list}");
    let lifted = skeletons
        .iter()
        .flat_map(|s| s["keypoints"].as_array().cloned().unwrap_or_default())
        .filter(|k| k["xyz"].is_array())
        .count();
    assert!(
        lifted >= 5,
        "keypoints lifted with the frame's depth: {list}"
    );
    // A head pose within 0.3 m of a person's true head in the same frame.
    let near_a_head = skeletons.iter().any(|s| {
        let (Some(seq), Some(p)) = (s["seq"].as_u64(), s["head_pose"]["position"].as_array())
        else {
            return false;
        };
        let p: Vec<f64> = p.iter().filter_map(serde_json::Value::as_f64).collect();
        truth[seq as usize - 1].iter().any(|t| {
            let d: f64 = (0..3).map(|i| (p[i] - t.head_cam[i]).powi(2)).sum();
            d.sqrt() < 0.3
        })
    });
    assert!(near_a_head, "no head pose near a true head: {list}");
    for s in skeletons {
        assert_eq!(
            s["head"], s["head_pose"]["position"],
            "the state's head is the pose's"
        );
    }
    server.terminate();
}
