//! ATE / RPE against evo's own figures on TUM fr1/xyz (../shared/data/evo-reference).

mod common;

use gs_eval::readers::read_tum;
use gs_eval::trajectory::{associate_and_align, evaluate_trajectory, TrajectoryConfig};
use serde_json::Value;

/// Agreement required with evo's stored figures.
const TOL: f64 = 1e-4;

fn field(v: &Value, section: &str, key: &str) -> f64 {
    v[section][key]
        .as_f64()
        .expect("number in evo_reference.json")
}

#[test]
fn ate_and_rpe_match_evo() {
    let Some(dir) = common::shared_data("evo-reference") else {
        return;
    };
    let reference: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("evo_reference.json")).expect("reference json"),
    )
    .expect("valid json");
    let gt = read_tum(&dir.join("freiburg1_xyz-groundtruth.txt")).expect("gt");
    let est = read_tum(&dir.join("freiburg1_xyz-rgbdslam.txt")).expect("est");
    let m = evaluate_trajectory(&gt, &est, &TrajectoryConfig::default()).expect("evaluates");

    assert_eq!(
        m.matched_poses as f64,
        field(&reference, "ape_translation_m", "pairs")
    );
    assert_eq!(
        m.rpe_trans.count as f64,
        field(&reference, "rpe_translation_m", "pairs")
    );
    for (section, stats) in [
        ("ape_translation_m", &m.ate),
        ("rpe_translation_m", &m.rpe_trans),
        ("rpe_rotation_deg", &m.rpe_rot_deg),
    ] {
        for (key, ours) in [
            ("rmse", stats.rmse),
            ("mean", stats.mean),
            ("median", stats.median),
            ("std", stats.std),
            ("min", stats.min),
            ("max", stats.max),
        ] {
            let theirs = field(&reference, section, key);
            assert!(
                (ours - theirs).abs() < TOL,
                "{section}.{key}: ours {ours}, evo {theirs}"
            );
        }
    }
    assert!((m.ate_rmse - 0.013470).abs() < TOL);
    assert!((m.rpe_trans_rmse - 0.005764).abs() < TOL);
    assert!((m.rpe_rot_rmse_deg - 0.3536).abs() < TOL);
    assert_eq!(m.matched_poses, 785);

    // Without alignment, as `evo_ape` without --align.
    let raw_cfg = TrajectoryConfig {
        align: false,
        ..TrajectoryConfig::default()
    };
    let raw = evaluate_trajectory(&gt, &est, &raw_cfg).expect("evaluates");
    let theirs = field(&reference, "ape_translation_m_no_align", "rmse");
    assert!(
        (raw.ate_rmse - theirs).abs() < TOL,
        "{} vs {theirs}",
        raw.ate_rmse
    );
}

#[test]
fn alignment_matches_evo_transform() {
    let Some(dir) = common::shared_data("evo-reference") else {
        return;
    };
    let gt = read_tum(&dir.join("freiburg1_xyz-groundtruth.txt")).expect("gt");
    let est = read_tum(&dir.join("freiburg1_xyz-rgbdslam.txt")).expect("est");
    let pair = associate_and_align(&gt, &est, &TrajectoryConfig::default()).expect("aligns");
    // The aligned first pose equals evo's S * T_est_0 with S from evo_reference.json.
    let reference: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("evo_reference.json")).expect("reference json"),
    )
    .expect("valid json");
    let s = &reference["ape_alignment_T_ref_est (SE3 Umeyama, scale 1.0)"];
    let s = nalgebra::Matrix4::from_fn(|r, c| s[r][c].as_f64().expect("number"));
    // The first estimate pose has a ground-truth partner, so it is the first aligned pose.
    let expected = s * est[0].pose.to_homogeneous();
    let ours = pair.est[0].to_homogeneous();
    assert!((expected - ours).norm() < 1e-6, "{expected} vs {ours}");
}
