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
    let server = Server::start(&db, &[("GS_MODELS_DIR", models.to_str().expect("utf-8"))]);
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
