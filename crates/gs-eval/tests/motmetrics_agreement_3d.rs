//! 3D CLEAR MOT + IDF1 (heads within 0.5 m) against py-motmetrics' Euclidean distance
//! ('euc', distth 0.5) on seeded synthetic scenes. Needs GS_TEST_PYTHON (see
//! motmetrics_agreement.rs); skipped with a note otherwise.

mod common;

use gs_eval::{evaluate_mot3d, Mot3dConfig, Point3Row};
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt::Write;
use std::path::Path;

/// Agreement required on every metric.
const TOL: f64 = 1e-3;

const SCRIPT: &str = r#"
import sys, json
import pandas as pd
import motmetrics as mm
def load(p):
    return pd.read_csv(p, sep=' ', header=None, names=['FrameId', 'Id', 'X', 'Y', 'Z'],
                       index_col=[0, 1])
acc = mm.utils.compare_to_groundtruth(load(sys.argv[1]), load(sys.argv[2]), 'euc',
                                      distfields=['X', 'Y', 'Z'], distth=0.5)
names = ['mota', 'motp', 'idf1', 'idp', 'idr', 'num_switches', 'num_false_positives',
         'num_misses', 'mostly_tracked', 'mostly_lost', 'num_frames', 'precision', 'recall']
s = mm.metrics.create().compute(acc, metrics=names, name='x')
print(json.dumps({k: float(s[k].iloc[0]) for k in names}))
"#;

/// People walking straight lines across a 10 x 10 m area (crossings happen), 200 frames.
fn scene(rng: &mut ChaCha8Rng) -> Vec<Point3Row> {
    let mut rows = Vec::new();
    for id in 1..=8 {
        let start = rng.random_range(0..120);
        let len = rng.random_range(40..80);
        let (x0, z0) = (rng.random_range(-5.0..5.0), rng.random_range(2.0..12.0));
        let (vx, vz) = (rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1));
        for k in 0..len {
            let t = k as f64;
            rows.push(Point3Row {
                frame: start + k,
                id,
                head: Point3::new(x0 + vx * t, -1.7, z0 + vz * t),
            });
        }
    }
    rows.sort_by_key(|r| (r.frame, r.id));
    rows
}

/// A tracker's view: noise, dropouts, an id change mid-way, a swap and false positives.
fn track(gt: &[Point3Row], rng: &mut ChaCha8Rng) -> Vec<Point3Row> {
    let mut out = Vec::new();
    let mut next_fp_id = 100;
    for r in gt {
        if rng.random_bool(0.07) {
            continue;
        }
        let n = |rng: &mut ChaCha8Rng| rng.random_range(-0.3..0.3);
        let mut id = r.id + 10;
        if r.id == 3 && r.frame % 50 > 30 {
            id = 40; // re-identified under a new id for part of its life
        }
        out.push(Point3Row {
            frame: r.frame,
            id,
            head: r.head + nalgebra::Vector3::new(n(rng), n(rng) * 0.2, n(rng)),
        });
        if rng.random_bool(0.04) {
            out.push(Point3Row {
                frame: r.frame,
                id: next_fp_id,
                head: Point3::new(
                    rng.random_range(-5.0..5.0),
                    -1.7,
                    rng.random_range(2.0..12.0),
                ),
            });
            next_fp_id += 1;
        }
    }
    out
}

fn write(path: &Path, rows: &[Point3Row]) {
    let mut s = String::new();
    for r in rows {
        let _ = writeln!(
            s,
            "{} {} {} {} {}",
            r.frame, r.id, r.head.x, r.head.y, r.head.z
        );
    }
    std::fs::write(path, s).expect("write");
}

#[test]
fn agrees_with_py_motmetrics_euclidean() {
    let Some(py) = common::test_python() else {
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    for seed in [11, 12, 13] {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let gt = scene(&mut rng);
        let est = track(&gt, &mut rng);
        let (gp, ep) = (dir.path().join("gt.txt"), dir.path().join("est.txt"));
        write(&gp, &gt);
        write(&ep, &est);
        let ours = evaluate_mot3d(&gt, &est, &Mot3dConfig::default()).expect("evaluates");
        let theirs = common::run_python_json(&py, SCRIPT, &[&gp, &ep]);
        let pairs = [
            ("mota", ours.mota),
            ("motp", ours.motp),
            ("idf1", ours.idf1),
            ("idp", ours.idp),
            ("idr", ours.idr),
            ("num_switches", ours.id_switches as f64),
            ("num_false_positives", ours.false_positives as f64),
            ("num_misses", ours.misses as f64),
            ("mostly_tracked", ours.mostly_tracked as f64),
            ("mostly_lost", ours.mostly_lost as f64),
            ("num_frames", ours.frames as f64),
            ("precision", ours.precision),
            ("recall", ours.recall),
        ];
        for (key, v) in pairs {
            let t = theirs[key].as_f64().expect("metric");
            assert!(
                (v - t).abs() < TOL,
                "seed {seed}: {key} ours {v} motmetrics {t}"
            );
        }
        eprintln!(
            "seed {seed}: MOTA {:.4} MOTP {:.3} m IDF1 {:.4} IDSW {} (agrees with motmetrics)",
            ours.mota, ours.motp, ours.idf1, ours.id_switches
        );
    }
}
