//! Every bench command documented in docs/BENCHMARKS.md runs as a short smoke run (a few
//! frames, a debug build), so none can rot unnoticed: it exits 0 and prints its report with
//! the figures the document quotes. (`bench slam` has its own test, bench_slam_cli.rs.)

use std::process::Command;

fn bench(args: &[&str]) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_groundstation"))
        .arg("bench")
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run groundstation bench");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "bench {args:?} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The report is the JSON document on stdout (some benches print a table before it).
    let start = stdout.find('{').expect("a JSON report");
    serde_json::from_str(&stdout[start..]).unwrap_or_else(|e| panic!("{e}: {stdout}"))
}

fn pets09() -> Option<std::path::PathBuf> {
    let d = std::env::var("GS_SHARED_DATA")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data"))
        .join("pets09-s2l1");
    d.join("vtest.avi").exists().then_some(d)
}

#[test]
fn bench_ingest_smoke() {
    let out = Command::new(env!("CARGO_BIN_EXE_groundstation"))
        .args([
            "bench", "ingest", "--frames", "5", "--width", "64", "--height", "48",
        ])
        .output()
        .expect("run groundstation bench");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // One line: "... stored 5 in S s = F frames/s".
    assert!(stdout.contains("stored 5 in"), "{stdout}");
}

#[test]
fn bench_load_smoke() {
    let v = bench(&[
        "load",
        "--drones",
        "2",
        "--fps",
        "10",
        "--seconds",
        "1",
        "--pipelines",
        "none",
        "--distinct",
        "3",
        "--scale",
        "0.25",
    ]);
    let drones = v["per_drone"].as_array().expect("per drone");
    assert_eq!(drones.len(), 2, "{v}");
    for d in drones {
        assert_eq!(d["sent"], d["stored"], "{d}");
    }
}

#[test]
fn bench_auth_smoke() {
    let v = bench(&["auth", "--tokens", "2", "--requests", "200"]);
    assert!(v["first_use_ms"].as_f64().expect("first use") > 0.0, "{v}");
    assert!(v["cached_us"].as_f64().expect("cached") > 0.0, "{v}");
}

#[test]
fn bench_people3d_smoke() {
    let v = bench(&["people3d", "--frames", "3"]);
    assert!(v.is_object(), "{v}");
}

#[test]
fn bench_mtdt2d_smoke_with_ground_truth() {
    let Some(d) = pets09() else {
        eprintln!("note: ../shared/data/pets09-s2l1 missing, skipping");
        return;
    };
    let (video, gt, det) = (
        d.join("vtest.avi"),
        d.join("gt/gt.txt"),
        d.join("det/det.txt"),
    );
    let v = bench(&[
        "mtdt2d",
        "--video",
        &video.display().to_string(),
        "--gt",
        &gt.display().to_string(),
        "--detections",
        &det.display().to_string(),
        "--frames",
        "20",
        "--repetitions",
        "1",
    ]);
    assert!(v.is_object(), "{v}");
    // The detectors alone, scored: the learned one (model from scripts/models.sh) and HOG.
    let detectors = v["detectors"].as_array().expect("detectors");
    let recall = |prefix: &str| {
        detectors
            .iter()
            .find(|d| d["name"].as_str().is_some_and(|n| n.starts_with(prefix)))
            .and_then(|d| d["recall"].as_f64())
            .unwrap_or_else(|| panic!("no scored {prefix} run (bash scripts/models.sh?): {v}"))
    };
    // Measured 0.65 and 0.57 on these frames.
    assert!(recall("rust learned") >= 0.5, "{v}");
    assert!(recall("rust HOG") >= 0.4, "{v}");
    assert!(
        v["targets"]["learned_stage_fps"]["measured"]
            .as_f64()
            .is_some(),
        "{v}"
    );
}

#[test]
fn bench_finds_smoke() {
    // Two drones, 60 frames each of the yard at 320x240, odometry as the local map; the
    // sightings kept for re-merging.
    let dump = tempfile::tempdir().expect("tempdir");
    let dir = dump.path().to_str().expect("utf-8 path");
    let v = bench(&[
        "finds",
        "--frames",
        "60",
        "--scale",
        "0.5",
        "--pipelines",
        "mtdt3d",
        "--dump",
        dir,
    ]);
    assert_eq!(v["people_in_scene"], 6, "{v}");
    assert_eq!(v["sessions"].as_array().map(Vec::len), Some(2), "{v}");
    for key in [
        "finds",
        "people_found",
        "people_in_several_finds",
        "finds_of_two_people",
        "finds_of_no_one",
        "horizontal_error_rms_m",
        "people_seen_by_both_drones",
        "of_them_in_one_find",
    ] {
        assert!(!v[key].is_null(), "{key} missing: {v}");
    }
    assert!(v["finds"].as_u64().is_some_and(|n| n >= 1), "{v}");

    // Merged again from the dump under the service's rules: the same people found, and the
    // same finds give or take one (the service merges sightings in batches as they queue, the
    // re-merge one at a time, so a held track may fall due a batch earlier).
    let again = bench(&["finds", "--remerge", dir]);
    assert_eq!(again["sessions"], v["sessions"], "{again}");
    assert_eq!(
        again["people_found"], v["people_found"],
        "{again} against {v}"
    );
    let (n, m) = (
        v["finds"].as_i64().expect("finds"),
        again["finds"].as_i64().expect("finds"),
    );
    assert!((n - m).abs() <= 1, "{again} against {v}");
    // A rule changed takes effect: with no gate, no two tracks share a find.
    let apart = bench(&[
        "finds",
        "--remerge",
        dir,
        "--merge-config",
        r#"{"max_gate_m": 0.0}"#,
    ]);
    assert_eq!(apart["of_them_in_one_find"], 0, "{apart}");
    let joined = again["of_them_in_one_find"].as_i64().expect("count");
    assert!(
        apart["finds"].as_i64().expect("finds") >= m + joined,
        "{apart} against {again}"
    );
    let bad = Command::new(env!("CARGO_BIN_EXE_groundstation"))
        .args([
            "bench",
            "finds",
            "--remerge",
            dir,
            "--merge-config",
            r#"{"gate": 1}"#,
        ])
        .output()
        .expect("run");
    assert!(!bad.status.success());
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("gate"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
}
