//! `groundstation bench people3d --hog-compare`: the HOG cue's two candidate classifiers on
//! the same 3D proposals of simulated sequences with ground truth. OpenCV's Dalal-Triggs
//! people SVM (the cue in `gs_mtdt::people3d::cues::hog`) against PCL's HOG + linear SVM
//! (`pcl::people::PersonClassifier`, via bench/peers/pcl_people's `pcl_person_classifier`).
//!
//! Every proposal of the detection chain (before the fusion's cut) is labelled a person when
//! a visible true head lies within [`MATCH_M`]; both classifiers score the same window (the
//! person box, 0.75 of a 64x128 window, which is also PCL's convention).

use anyhow::Context;
use gs_core::ColorImage;
use gs_mtdt::people3d::config::HogConfig;
use gs_mtdt::people3d::cues::hog::HogCue;
use gs_mtdt::people3d::{People3dConfig, PeopleDetector};
use gs_sim::{SimConfig, Simulator};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use std::io::Write;
use std::path::Path;
use std::time::Instant;

/// A proposal is a person when a true head is this close (metres).
const MATCH_M: f64 = 0.3;
/// True people less visible than this are not counted as present.
const MIN_VISIBILITY: f64 = 0.0;

/// One scored proposal.
struct Scored {
    person: bool,
    opencv: f64,
    opencv_ms: f64,
    /// Person box height, pixels.
    height_px: f64,
}

/// Runs the comparison over `frames` frames of each simulated sequence.
pub fn run(frames: usize, peer: &Path) -> anyhow::Result<()> {
    opencv::core::set_num_threads(1)?;
    let min_conf = HogConfig::default().min_confidence;
    let cue = HogCue::new(HogConfig::default())?;
    let dir = std::env::temp_dir().join(format!("gs-hog-compare-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let sequences = [
        ("people_crossing", SimConfig::people_crossing()),
        ("loop_flight", SimConfig::loop_flight()),
        ("demo", SimConfig::demo()),
    ];
    let mut scored: Vec<Scored> = Vec::new();
    let mut requests = String::new();
    for (name, mut cfg) in sequences {
        cfg.frames = cfg.frames.min(frames);
        let sim = Simulator::new(cfg)?;
        let k = sim.config().intrinsics.clone();
        // Keep every proposal: the fusion's cut would hide the HOG cue's false positives.
        let mut pcfg = People3dConfig::default();
        pcfg.fusion.min_confidence = 0.0;
        let mut det = PeopleDetector::new(pcfg)?;
        let n = sim.config().frames;
        let bar = ProgressBar::new(n as u64);
        bar.set_style(ProgressStyle::with_template(&format!(
            "{name} {{bar:40}} {{pos}}/{{len}}"
        ))?);
        for i in 0..n {
            let f = sim.render(i)?;
            let depth = f
                .frame
                .depth
                .as_ref()
                .context("simulator frame without depth")?;
            let color = &f.frame.color;
            let out = det.detect(depth, Some(color), &k)?;
            if out.people.is_empty() {
                bar.inc(1);
                continue;
            }
            let ppm = dir.join(format!("{name}_{i:05}.ppm"));
            write_ppm(&ppm, color)?;
            requests.push_str(&format!("image {}\n", ppm.display()));
            for p in &out.people {
                let person = f.people.iter().any(|t| {
                    t.visibility > MIN_VISIBILITY
                        && (nalgebra::Vector3::from(t.head_cam) - p.head).norm() < MATCH_M
                });
                let t0 = Instant::now();
                let opencv = cue.score(color, &p.bbox)?;
                let opencv_ms = t0.elapsed().as_secs_f64() * 1e3;
                let (xc, yc) = p.bbox.center();
                requests.push_str(&format!("window {} {xc} {yc}\n", p.bbox.h));
                scored.push(Scored {
                    person,
                    opencv,
                    opencv_ms,
                    height_px: p.bbox.h,
                });
            }
            bar.inc(1);
        }
        bar.finish_and_clear();
    }
    let pcl = if peer.is_file() {
        let svm = groundstation::cli::replay::shared_data().join(super::bench_people3d::PCL_SVM);
        Some(run_classifier(peer, &svm, &requests)?)
    } else {
        eprintln!(
            "note: PCL classifier {} not built (needs libpcl-dev and cmake); see \
             bench/peers/pcl_people/README.md. Reporting OpenCV only.",
            peer.display()
        );
        None
    };
    std::fs::remove_dir_all(&dir).ok();
    if let Some(p) = &pcl {
        anyhow::ensure!(
            p.len() == scored.len(),
            "PCL classifier answered {} of {} windows",
            p.len(),
            scored.len()
        );
    }
    let labels: Vec<bool> = scored.iter().map(|s| s.person).collect();
    let ocv: Vec<f64> = scored.iter().map(|s| s.opencv).collect();
    let ocv_ms: Vec<f64> = scored.iter().map(|s| s.opencv_ms).collect();
    let mut report = json!({
        "proposals": scored.len(),
        "persons": labels.iter().filter(|&&l| l).count(),
        "match_m": MATCH_M,
        "min_confidence": min_conf,
        "mean_box_height_px": scored.iter().map(|s| s.height_px).sum::<f64>() / scored.len().max(1) as f64,
        "opencv_hog": classifier_report(&labels, &ocv, &ocv_ms, min_conf),
        "pcl_svm": Value::Null,
    });
    if let Some(p) = pcl {
        let (conf, ms): (Vec<f64>, Vec<f64>) = p.into_iter().unzip();
        report["pcl_svm"] = classifier_report(&labels, &conf, &ms, min_conf);
    }
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}

/// ROC AUC, recall/precision at `threshold`, the best F1 over thresholds and ms per window.
fn classifier_report(labels: &[bool], scores: &[f64], ms: &[f64], threshold: f64) -> Value {
    let (tp, fp, fn_) = counts(labels, scores, threshold);
    let ratio = |a: usize, b: usize| {
        if b == 0 {
            None
        } else {
            Some(a as f64 / b as f64)
        }
    };
    let mut best = (0.0f64, threshold);
    for &t in scores.iter().filter(|s| s.is_finite()) {
        let (tp, fp, fn_) = counts(labels, scores, t);
        let f1 = 2.0 * tp as f64 / (2 * tp + fp + fn_).max(1) as f64;
        if f1 > best.0 {
            best = (f1, t);
        }
    }
    let mut sorted = ms.to_vec();
    sorted.sort_by(f64::total_cmp);
    json!({
        "auc": auc(labels, scores),
        "recall": ratio(tp, tp + fn_),
        "precision": ratio(tp, tp + fp),
        "best_f1": best.0,
        "best_f1_threshold": best.1,
        "ms_per_window_mean": ms.iter().sum::<f64>() / ms.len().max(1) as f64,
        "ms_per_window_p50": sorted.get(sorted.len() / 2),
    })
}

/// True positives, false positives and false negatives of `score >= t` (NaN = rejected).
fn counts(labels: &[bool], scores: &[f64], t: f64) -> (usize, usize, usize) {
    let (mut tp, mut fp, mut fn_) = (0, 0, 0);
    for (&l, &s) in labels.iter().zip(scores) {
        match (l, s >= t) {
            (true, true) => tp += 1,
            (false, true) => fp += 1,
            (true, false) => fn_ += 1,
            _ => {}
        }
    }
    (tp, fp, fn_)
}

/// ROC AUC as the Mann-Whitney statistic (ties count half; NaN scores rank lowest).
fn auc(labels: &[bool], scores: &[f64]) -> Option<f64> {
    let key = |s: f64| if s.is_nan() { f64::NEG_INFINITY } else { s };
    let pos: Vec<f64> = labels
        .iter()
        .zip(scores)
        .filter(|p| *p.0)
        .map(|p| key(*p.1))
        .collect();
    let neg: Vec<f64> = labels
        .iter()
        .zip(scores)
        .filter(|p| !*p.0)
        .map(|p| key(*p.1))
        .collect();
    if pos.is_empty() || neg.is_empty() {
        return None;
    }
    let mut wins = 0.0;
    for &p in &pos {
        for &n in &neg {
            wins += match p.total_cmp(&n) {
                std::cmp::Ordering::Greater => 1.0,
                std::cmp::Ordering::Equal => 0.5,
                std::cmp::Ordering::Less => 0.0,
            };
        }
    }
    Some(wins / (pos.len() * neg.len()) as f64)
}

/// Runs the PCL classifier on `requests`; one (confidence, ms) per window.
fn run_classifier(peer: &Path, svm: &Path, requests: &str) -> anyhow::Result<Vec<(f64, f64)>> {
    let mut child = std::process::Command::new(peer)
        .arg(svm)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .with_context(|| format!("running {}", peer.display()))?;
    // Requests are written from a thread so a full stdout pipe cannot deadlock us.
    let mut stdin = child.stdin.take().context("classifier stdin")?;
    let req = requests.to_owned();
    let writer = std::thread::spawn(move || stdin.write_all(req.as_bytes()));
    let out = child.wait_with_output()?;
    writer
        .join()
        .map_err(|_| anyhow::anyhow!("request writer panicked"))??;
    anyhow::ensure!(
        out.status.success(),
        "PCL classifier failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| {
            let mut it = l.split_whitespace().map(str::parse::<f64>);
            match (it.next(), it.next()) {
                (Some(Ok(c)), Some(Ok(ms))) => Ok((c, ms)),
                _ => Err(anyhow::anyhow!("bad classifier line: {l}")),
            }
        })
        .collect()
}

/// A binary 8-bit PPM (P6), the classifier's input format.
fn write_ppm(path: &Path, img: &ColorImage) -> anyhow::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    write!(f, "P6\n{} {}\n255\n", img.width, img.height)?;
    f.write_all(&img.data)?;
    f.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auc_and_counts_on_a_known_ranking() {
        let labels = [true, true, false, false];
        assert_eq!(auc(&labels, &[3.0, 2.0, 1.0, 0.0]), Some(1.0));
        assert_eq!(auc(&labels, &[0.0, 1.0, 2.0, 3.0]), Some(0.0));
        assert_eq!(auc(&labels, &[1.0, f64::NAN, 1.0, 0.0]), Some(0.375));
        assert_eq!(counts(&labels, &[3.0, 0.0, 2.0, 0.0], 1.0), (1, 1, 1));
    }
}
