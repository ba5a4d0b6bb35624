//! CLEAR MOT + IDF1 against py-motmetrics 1.4.0 run on the same files (MOTChallenge evaluation:
//! gt loaded with min_confidence=1, IoU distance, max distance 0.5). Needs GS_TEST_PYTHON: a
//! python with motmetrics 1.4.0, numpy<2, pandas<2.2; skipped with a note otherwise.

mod common;

use gs_core::BBox;
use gs_eval::readers::{format_mot, read_mot, MotRow};
use gs_eval::{evaluate_mot_challenge, Mot2dConfig, MotMetrics};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Agreement required on every metric.
const TOL: f64 = 1e-3;

const SCRIPT: &str = r#"
import sys, json
import motmetrics as mm
gt = mm.io.loadtxt(sys.argv[1], fmt='mot15-2D', min_confidence=1)
ts = mm.io.loadtxt(sys.argv[2], fmt='mot15-2D')
acc = mm.utils.compare_to_groundtruth(gt, ts, 'iou', distth=0.5)
names = ['mota', 'motp', 'idf1', 'idp', 'idr', 'idtp', 'idfp', 'idfn', 'num_switches',
         'num_false_positives', 'num_misses', 'num_matches', 'mostly_tracked',
         'partially_tracked', 'mostly_lost', 'num_fragmentations', 'num_frames', 'num_objects',
         'num_predictions', 'num_unique_objects', 'precision', 'recall']
s = mm.metrics.create().compute(acc, metrics=names, name='x')
print(json.dumps({k: float(s[k].iloc[0]) for k in names}))
"#;

fn motmetrics(python: &str, gt: &Path, res: &Path) -> Value {
    common::run_python_json(python, SCRIPT, &[gt, res])
}

fn compare(label: &str, ours: &MotMetrics, theirs: &Value) {
    let pairs: [(&str, f64); 22] = [
        ("mota", ours.mota),
        ("motp", 1.0 - ours.motp),
        ("idf1", ours.idf1),
        ("idp", ours.idp),
        ("idr", ours.idr),
        ("idtp", ours.idtp as f64),
        ("idfp", ours.idfp as f64),
        ("idfn", ours.idfn as f64),
        ("num_switches", ours.id_switches as f64),
        ("num_false_positives", ours.false_positives as f64),
        ("num_misses", ours.misses as f64),
        ("num_matches", ours.matches as f64),
        ("mostly_tracked", ours.mostly_tracked as f64),
        ("partially_tracked", ours.partially_tracked as f64),
        ("mostly_lost", ours.mostly_lost as f64),
        ("num_fragmentations", ours.fragmentations as f64),
        ("num_frames", ours.frames as f64),
        ("num_objects", ours.num_objects as f64),
        ("num_predictions", ours.num_predictions as f64),
        ("num_unique_objects", ours.num_unique_objects as f64),
        ("precision", ours.precision),
        ("recall", ours.recall),
    ];
    for (key, ours) in pairs {
        let theirs = theirs[key].as_f64().expect("metric present");
        assert!(
            (ours - theirs).abs() < TOL,
            "{label}: {key} ours {ours} motmetrics {theirs}"
        );
    }
    eprintln!(
        "{label}: MOTA {:.4} MOTP {:.4} IDF1 {:.4} IDSW {} FP {} FN {} (agrees with motmetrics)",
        ours.mota, ours.motp, ours.idf1, ours.id_switches, ours.false_positives, ours.misses
    );
}

/// A perturbed copy of the ground truth: jitter, dropped rows, swapped and split ids, FPs.
fn perturb(gt: &[MotRow], seed: u64) -> Vec<MotRow> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let max_frame = gt.iter().map(|r| r.frame).max().unwrap_or(1);
    let swap_at = rng.random_range(1..=max_frame);
    let split_at = rng.random_range(1..=max_frame);
    let mut out = Vec::new();
    for r in gt {
        if rng.random_bool(0.08) {
            continue;
        }
        let j = |rng: &mut ChaCha8Rng, s: f64| rng.random_range(-s..s);
        let scale = r.bbox.h * 0.05;
        let bbox = BBox::new(
            r.bbox.x + j(&mut rng, scale),
            r.bbox.y + j(&mut rng, scale),
            (r.bbox.w + j(&mut rng, scale)).max(1.0),
            (r.bbox.h + j(&mut rng, scale)).max(1.0),
        );
        let mut id = r.id;
        // Ids 1 and 2 swap from `swap_at` on; id 3 becomes a new id from `split_at` on.
        if r.frame >= swap_at && (id == 1 || id == 2) {
            id = 3 - id;
        }
        if r.frame >= split_at && id == 3 {
            id = 100;
        }
        out.push(MotRow {
            id,
            bbox,
            confidence: 1.0,
            ..*r
        });
        if rng.random_bool(0.05) {
            let x = rng.random_range(0.0..700.0);
            let y = rng.random_range(0.0..500.0);
            out.push(MotRow {
                id: 1000 + rng.random_range(0..40),
                bbox: BBox::new(x, y, 40.0, 90.0),
                confidence: 1.0,
                ..*r
            });
        }
    }
    // One false-positive id per frame at most: drop duplicates of (frame, id).
    let mut seen = std::collections::HashSet::new();
    out.retain(|r| seen.insert((r.frame, r.id)));
    out
}

/// Detections chained into tracks by greedy IoU with the previous frame (a naive tracker).
fn chain_detections(det: &[MotRow]) -> Vec<MotRow> {
    const LINK_IOU: f64 = 0.3;
    let mut frames: Vec<i64> = det.iter().map(|r| r.frame).collect();
    frames.dedup();
    let mut prev: Vec<MotRow> = Vec::new();
    let mut next_id = 1;
    let mut out = Vec::new();
    for f in frames {
        let cur: Vec<&MotRow> = det.iter().filter(|r| r.frame == f).collect();
        let mut cand: Vec<(f64, usize, usize)> = Vec::new();
        for (i, c) in cur.iter().enumerate() {
            for (k, p) in prev.iter().enumerate() {
                let iou = c.bbox.iou(&p.bbox);
                if iou >= LINK_IOU {
                    cand.push((iou, i, k));
                }
            }
        }
        cand.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut ids = vec![None; cur.len()];
        let mut used = vec![false; prev.len()];
        for (_, i, k) in cand {
            if ids[i].is_none() && !used[k] {
                ids[i] = Some(prev[k].id);
                used[k] = true;
            }
        }
        prev = cur
            .iter()
            .zip(ids)
            .map(|(r, id)| {
                let id = id.unwrap_or_else(|| {
                    next_id += 1;
                    next_id - 1
                });
                MotRow { id, ..**r }
            })
            .collect();
        out.extend(prev.iter().copied());
    }
    out
}

fn write(dir: &Path, name: &str, rows: &[MotRow]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, format_mot(rows)).expect("write track file");
    p
}

#[test]
fn agrees_with_py_motmetrics_on_pets09() {
    let Some(data) = common::shared_data("pets09-s2l1") else {
        return;
    };
    let Some(py) = common::test_python() else {
        return;
    };
    let gt_path = data.join("gt/gt.txt");
    let gt = read_mot(&gt_path).expect("gt");
    let det = read_mot(&data.join("det/det.txt")).expect("det");
    let tmp = tempfile::tempdir().expect("tempdir");
    // The gt file itself as a result: its flag-0 rows are hypotheses there, hence FPs.
    let mut cases: Vec<(String, PathBuf)> = vec![("gt file as result".into(), gt_path.clone())];
    let considered: Vec<MotRow> = gt.iter().filter(|r| r.confidence >= 1.0).copied().collect();
    cases.push((
        "gt vs itself".into(),
        write(tmp.path(), "self.txt", &considered),
    ));
    cases.push((
        "chained det.txt".into(),
        write(tmp.path(), "chained.txt", &chain_detections(&det)),
    ));
    for seed in [1, 2, 3] {
        let name = format!("perturbed{seed}.txt");
        cases.push((
            format!("perturbed gt seed {seed}"),
            write(tmp.path(), &name, &perturb(&gt, seed)),
        ));
    }
    let cfg = Mot2dConfig::default();
    for (label, res_path) in &cases {
        let res = read_mot(res_path).expect("result file");
        let ours = evaluate_mot_challenge(&gt, &res, &cfg).expect("evaluates");
        let theirs = motmetrics(&py, &gt_path, res_path);
        compare(label, &ours, &theirs);
        if label == "gt vs itself" {
            assert_eq!((ours.mota, ours.motp, ours.idf1), (1.0, 1.0, 1.0));
        }
    }
}
