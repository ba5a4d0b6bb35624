//! The README's first command, `groundstation demo`, shows every capability from a fresh
//! start: the real binary flies the simulated drone into an empty SQLite database, and the
//! stored session has a SLAM map tracked over most frames, keyframes, 2D and 3D people, and
//! per-stage counts; a second, colour-only drone flies the aerial field beside it and its people
//! are on the SAR map too; the output ends with the URLs to look at.

use groundstation::store::{Store, TrackKind};
use std::process::Command;

/// The whole demo flight at its VGA (the 2D stage's people appear in its second half).
const FRAMES: u64 = 150;
/// Fraction of frames SLAM must track (not `lost`).
const MIN_TRACKED: f64 = 0.8;
/// Frames the aerial drone flies (4 s of its orbit).
const AERIAL_FRAMES: u64 = 120;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn demo_shows_a_map_keyframes_and_people() {
    let dir = tempfile::tempdir().expect("tmp");
    let url = format!("sqlite://{}/demo.db", dir.path().display());
    let out = Command::new(env!("CARGO_BIN_EXE_groundstation"))
        .args(["demo", "--exit", "--frames"])
        .arg(FRAMES.to_string())
        .args(["--aerial-frames", &AERIAL_FRAMES.to_string()])
        .args(["--database-url", &url])
        .args(["--grpc-addr", "127.0.0.1:0", "--http-addr", "127.0.0.1:0"])
        .env("RUST_LOG", "warn")
        .output()
        .expect("run demo");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "demo failed: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains(&format!("stored {FRAMES} of {FRAMES} frames")),
        "{stdout}"
    );
    for what in [
        "dashboard",
        "trajectory",
        "map.ply",
        "tracks.csv",
        "SAR map",
    ] {
        assert!(
            stdout.contains(what),
            "the demo does not point at {what}: {stdout}"
        );
    }

    let store = Store::connect(&url).await.expect("store");
    let sessions = store.list_sessions(10, 0).await.expect("sessions");
    assert_eq!(sessions.len(), 2);
    let s = sessions
        .iter()
        .find(|s| s.drone_id == "sim-drone")
        .expect("the RGB-D drone's session");
    let aerial = sessions
        .iter()
        .find(|s| s.drone_id == "sim-aerial")
        .expect("the aerial drone's session");
    assert_eq!(aerial.frames_stored, AERIAL_FRAMES);
    assert_eq!(s.frames_stored, FRAMES);
    for stage in ["slam", "mtdt2d", "mtdt3d"] {
        assert_eq!(
            s.frames_processed.get(stage),
            Some(&FRAMES),
            "{stage}: {:?}",
            s.frames_processed
        );
    }
    assert!(s.failed_stages.is_empty(), "{:?}", s.failed_stages);

    let traj = store.trajectory(&s.id).await.expect("trajectory");
    let tracked = traj.iter().filter(|r| r.pose.is_some()).count();
    assert!(
        tracked as f64 >= MIN_TRACKED * FRAMES as f64,
        "SLAM tracked {tracked} of {FRAMES} frames"
    );
    let keyframes = store.list_keyframes(&s.id).await.expect("keyframes");
    assert!(keyframes.len() >= 3, "{} keyframes", keyframes.len());

    let tracks = store.list_tracks(&s.id).await.expect("tracks");
    let people_3d = tracks
        .iter()
        .filter(|t| t.kind == TrackKind::ThreeD)
        .count();
    let people_2d = tracks.iter().filter(|t| t.kind == TrackKind::TwoD).count();
    assert!(people_3d >= 2, "3D people: {tracks:?}");
    assert!(people_2d >= 1, "2D people: {tracks:?}");
    // Track fields agree: length is the span from the first to the last detection.
    for t in &tracks {
        assert!(t.first_seq <= t.last_seq, "{t:?}");
        assert_eq!(t.length, t.last_seq - t.first_seq + 1, "{t:?}");
    }
    // The flight is geo-referenced: its path and its people are on the SAR map.
    assert!(store.gps_path(&s.id).await.expect("path").len() >= (FRAMES / 3) as usize);
    let finds = store.load_finds().await.expect("finds");
    assert!(
        finds
            .iter()
            .any(|f| f.drones == vec!["sim-drone".to_string()]),
        "no finds of the RGB-D drone on the SAR map: {finds:?}"
    );
    // The aerial drone's people: several, on its field east of the first flight.
    let first = finds
        .iter()
        .filter(|f| f.drones == vec!["sim-drone".to_string()])
        .map(|f| f.lon)
        .fold(f64::NAN, f64::max);
    let aerial_finds: Vec<_> = finds
        .iter()
        .filter(|f| f.drones == vec!["sim-aerial".to_string()])
        .collect();
    assert!(aerial_finds.len() >= 3, "{finds:?}");
    assert!(
        aerial_finds
            .iter()
            .all(|f| f.lon > first && f.sigma_m < 5.0),
        "{aerial_finds:?}"
    );
}
