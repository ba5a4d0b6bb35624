//! The 2D pipeline on a simulated flight, scored against the people's visible boxes
//! (visibility >= 0.3) with CLEAR MOT and IDF1: `cargo run --release -p gs-mtdt --example
//! sim_mot2d -- [motion_hog|learned|auto|external] [validation_arc|validation_group|loop_flight|
//! demo_flight|crossing_arc|postures_a|holdout_dolly|holdout_pan|aerial|aerial_b|aerial_c|aerial_c_high] [learned_every]`. `external` tracks the
//! simulated onboard detector's boxes (as a colour-only drone sends them, as `bench finds` does;
//! the aerial scenes' `_high` is their second drone). Prints one JSON line. One thread
//! (OpenCV), rendering outside the clock. The tracker runs at the flight's frame rate as the
//! service runs it; `MTDT_CFG='{"tracker":{"frame_rate":null}}'` overrides config fields (JSON),
//! `DUMP=dir` writes the ground truth and the reported tracks there as CSV (and every person
//! with a box, with their visibility, as people.csv; the stage's detections as detections.csv).

#[path = "../tests/support/json_patch.rs"]
mod json_patch;

use gs_core::Detection2D;
use gs_eval::readers::MotRow;
use gs_eval::{evaluate_mot_challenge, Mot2dConfig};
use gs_mtdt::report::{TrackLog, DEFAULT_MAX_BRIDGED_GAP};
use gs_mtdt::{DetectorKind, Mtdt2d, Mtdt2dConfig};
use gs_sim::{SimConfig, Simulator};
use std::time::Instant;

/// Ground-truth people less visible than this are not expected.
const MIN_VISIBILITY: f64 = 0.3;

/// A second drone's flight, seeded as `bench finds` seeds it.
fn high(mut cfg: SimConfig) -> SimConfig {
    cfg.seed += 1000;
    cfg
}

/// Overwrites `a`'s fields with `b`'s, recursively.
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .map_or(0.0, |ns| ns as f64 * 1e-9)
}

/// Frames skipped before each processed one: the irregular pattern of a busy stage.
const BUSY_GAPS: [usize; 7] = [0, 2, 0, 3, 1, 0, 4];

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = args.get(1).map(String::as_str).unwrap_or("learned");
    let scene = args.get(2).map(String::as_str).unwrap_or("validation_arc");
    let every: u32 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3);
    let _ = opencv::core::set_num_threads(1);
    let sim_cfg = match scene {
        "aerial" => SimConfig::aerial(),
        "aerial_high" => high(SimConfig::aerial_second_drone()),
        "aerial_b" => SimConfig::aerial_b(),
        "aerial_b_high" => high(SimConfig::aerial_b_second_drone()),
        "aerial_c" => SimConfig::aerial_c(),
        "aerial_c_high" => high(SimConfig::aerial_c_second_drone()),
        "validation_group" => SimConfig::validation_group(),
        "loop_flight" => SimConfig::loop_flight(),
        "demo_flight" => SimConfig::demo_flight(),
        "crossing_arc" => SimConfig::crossing_arc(),
        "postures_a" => SimConfig::postures_a(),
        "holdout_dolly" => SimConfig::holdout_dolly(),
        "holdout_pan" => SimConfig::holdout_pan(),
        _ => SimConfig::validation_arc(),
    };
    let sim = Simulator::new(sim_cfg).expect("simulator");
    let cfg = match kind {
        "motion_hog" => Mtdt2dConfig::default(),
        "external" => Mtdt2dConfig::external(),
        "auto" => Mtdt2dConfig {
            learned_every: every,
            ..Mtdt2dConfig::auto()
        },
        _ => Mtdt2dConfig {
            learned_every: every,
            ..Mtdt2dConfig::learned()
        },
    };
    // The tracker at the flight's frame rate, as the service runs it.
    let mut cfg = cfg;
    cfg.tracker.frame_rate = Some(sim.config().fps);
    // `MTDT_CFG='{"tracker":{...}}'` overrides fields of the chosen config (parameter studies).
    let cfg = json_patch::patched(cfg, "MTDT_CFG");
    let learned = cfg.detector == DetectorKind::Learned;
    // The onboard detector of the drone `bench finds` flies as this one (seeded per drone).
    let onboard = gs_sim::OnboardDetector {
        seed: 0x0b0a + u64::from(scene.ends_with("_high")),
        ..Default::default()
    };
    let mut m = Mtdt2d::new(cfg).expect("pipeline (bash scripts/models.sh?)");
    let (mut log, mut gt) = (TrackLog::new(), Vec::new());
    // Every person with a box, with their visibility (for `DUMP`).
    let mut all_people: Vec<String> = Vec::new();
    // The stage's detections (source, score) per frame (for `DUMP`).
    let mut all_dets: Vec<String> = Vec::new();
    let (mut wall, mut cpu) = (0.0, 0.0);
    // `SKIP=irregular|K`: the stage skips frames as a busy one does (scored on the frames it
    // processed); `SKIP_TELL=0` keeps the tracker blind to the skipped frames.
    let gaps: Vec<usize> = match std::env::var("SKIP").as_deref() {
        Ok("irregular") => BUSY_GAPS.to_vec(),
        Ok(k) => vec![k.parse().expect("SKIP is irregular or a number")],
        Err(_) => vec![0],
    };
    let tell = std::env::var("SKIP_TELL").map_or(true, |v| v != "0");
    // The frames processed, each with the frames skipped after it.
    let mut schedule: Vec<(usize, usize)> = Vec::new();
    let mut i = 0;
    while i < sim.len() {
        let gap = gaps[schedule.len() % gaps.len()];
        schedule.push((i, gap));
        i += gap + 1;
    }
    let processed = schedule.len();
    let seen: std::collections::HashSet<i64> =
        schedule.iter().map(|&(i, _)| i as i64 + 1).collect();
    for &(i, skip_after) in &schedule {
        let f = sim.render(i).expect("render");
        let seq = i as u64 + 1;
        for p in &f.people {
            if let Some(b) = p.bbox {
                all_people.push(format!(
                    "{seq},{},{:.1},{:.1},{:.1},{:.1},{:.3}\n",
                    p.id, b.x, b.y, b.w, b.h, p.visibility
                ));
            }
            if let (Some(b), true) = (p.bbox, p.visibility >= MIN_VISIBILITY) {
                gt.push(MotRow {
                    frame: seq as i64,
                    id: p.id as i64,
                    bbox: b,
                    confidence: 1.0,
                    extra: [-1.0; 3],
                });
            }
        }
        let (t, c) = (Instant::now(), thread_cpu_s());
        let boxes: Vec<Detection2D> = if kind == "external" {
            onboard
                .detect(&f, i)
                .into_iter()
                .map(|(bbox, score)| Detection2D {
                    bbox,
                    score,
                    source: "external".into(),
                })
                .collect()
        } else {
            Vec::new()
        };
        let out = m.process(&f.frame.color, &boxes).expect("process");
        wall += t.elapsed().as_secs_f64();
        cpu += thread_cpu_s() - c;
        log.push(seq, &out.tracks);
        for d in &out.detections {
            let b = d.bbox;
            all_dets.push(format!(
                "{seq},{},{:.1},{:.1},{:.1},{:.1},{:.3}\n",
                d.source, b.x, b.y, b.w, b.h, d.score
            ));
        }
        if tell {
            m.skip_frames(skip_after as u32);
        }
    }
    let rows: Vec<MotRow> = log
        .report(DEFAULT_MAX_BRIDGED_GAP)
        .into_iter()
        .map(|s| MotRow {
            frame: s.seq as i64,
            id: s.id.0 as i64,
            bbox: s.bbox,
            confidence: 1.0,
            extra: [-1.0; 3],
        })
        .collect();
    if let Ok(dir) = std::env::var("DUMP") {
        let csv = |rows: &[MotRow]| -> String {
            rows.iter()
                .map(|r| {
                    format!(
                        "{},{},{:.1},{:.1},{:.1},{:.1}\n",
                        r.frame, r.id, r.bbox.x, r.bbox.y, r.bbox.w, r.bbox.h
                    )
                })
                .collect()
        };
        std::fs::write(format!("{dir}/gt.csv"), csv(&gt)).expect("write gt");
        std::fs::write(format!("{dir}/tracks.csv"), csv(&rows)).expect("write tracks");
        std::fs::write(format!("{dir}/people.csv"), all_people.concat()).expect("write people");
        std::fs::write(format!("{dir}/detections.csv"), all_dets.concat()).expect("write dets");
    }
    // Only the frames the stage processed are scored (no bridged states between them).
    let rows: Vec<MotRow> = rows
        .into_iter()
        .filter(|r| seen.contains(&r.frame))
        .collect();
    let mm = evaluate_mot_challenge(&gt, &rows, &Mot2dConfig::default()).expect("metrics");
    let n = processed as f64;
    println!(
        "{{\"detector\":\"{kind}\",\"scene\":\"{scene}\",\"learned_every\":{},\"frames\":{},\"ms_per_frame\":{:.1},\"cpu_ms_per_frame\":{:.1},\"mota\":{:.4},\"idf1\":{:.4},\"id_switches\":{},\"fp\":{},\"fn\":{},\"gt_boxes\":{}}}",
        if learned { every } else { 0 },
        processed,
        1e3 * wall / n,
        1e3 * cpu / n,
        mm.mota,
        mm.idf1,
        mm.id_switches,
        mm.false_positives,
        mm.misses,
        gt.len()
    );
}
