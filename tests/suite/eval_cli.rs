//! `groundstation eval trajectory` and `eval mot-metrics` on ../shared/data: one JSON object on
//! stdout with the documented keys and evo's / py-motmetrics' numbers.

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn shared(sub: &str) -> Option<PathBuf> {
    let base = std::env::var_os("GS_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    let dir = base.join(sub);
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("note: {} absent, test skipped", dir.display());
        None
    }
}

fn eval(args: &[&std::ffi::OsStr]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_groundstation"))
        .arg("eval")
        .args(args)
        .output()
        .expect("binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn eval_trajectory_prints_evo_numbers_and_plots() {
    let Some(dir) = shared("evo-reference") else {
        return;
    };
    let tmp = tempfile::tempdir().expect("tempdir");
    let plot = tmp.path().join("traj.png");
    let gt = dir.join("freiburg1_xyz-groundtruth.txt");
    let est = dir.join("freiburg1_xyz-rgbdslam.txt");
    let (ok, stdout, stderr) = eval(&[
        "trajectory".as_ref(),
        "--gt".as_ref(),
        gt.as_os_str(),
        "--est".as_ref(),
        est.as_os_str(),
        "--plot".as_ref(),
        plot.as_os_str(),
    ]);
    assert!(ok, "{stderr}");
    assert_eq!(stdout.lines().count(), 1, "one JSON object: {stdout}");
    let v: Value = serde_json::from_str(&stdout).expect("json");
    let num = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} missing"));
    assert!((num("ate_rmse") - 0.013470088849733695).abs() < 1e-4);
    assert!((num("rpe_trans_rmse") - 0.005764370848928318).abs() < 1e-4);
    assert!((num("rpe_rot_rmse_deg") - 0.3536131610447985).abs() < 1e-4);
    assert_eq!(num("matched_poses"), 785.0);
    assert!(std::fs::metadata(&plot).expect("plot written").len() > 1000);
}

#[test]
fn eval_mot_metrics_prints_the_documented_keys() {
    let Some(dir) = shared("pets09-s2l1") else {
        return;
    };
    let gt = dir.join("gt/gt.txt");
    let det = dir.join("det/det.txt");
    let (ok, stdout, stderr) = eval(&[
        "mot-metrics".as_ref(),
        "--gt".as_ref(),
        gt.as_os_str(),
        "--tracks".as_ref(),
        gt.as_os_str(),
    ]);
    assert!(ok, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).expect("json");
    for key in [
        "mota",
        "motp",
        "idf1",
        "idp",
        "idr",
        "id_switches",
        "false_positives",
        "misses",
        "mostly_tracked",
        "mostly_lost",
        "frames",
    ] {
        assert!(v[key].is_number(), "{key} missing in {stdout}");
    }
    // The gt file as a result: its 174 ignored rows become false positives.
    assert_eq!(v["false_positives"], 174);
    assert_eq!(v["misses"], 0);
    assert_eq!(v["frames"], 795);
    // det.txt (all ids -1) repeats an id within a frame: refused with a clear error.
    let (ok, _, stderr) = eval(&[
        "mot-metrics".as_ref(),
        "--gt".as_ref(),
        gt.as_os_str(),
        "--tracks".as_ref(),
        det.as_os_str(),
    ]);
    assert!(!ok);
    assert!(stderr.contains("twice in one frame"), "{stderr}");
}
