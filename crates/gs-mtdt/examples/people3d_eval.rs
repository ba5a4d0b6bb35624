//! Scores the 3D people chain on simulated sequences: the tuned family (`people_crossing`,
//! the sequence the chain was tuned on) and the validation family (`validation_arc`,
//! `validation_group`: never tuned on), 3D CLEAR MOT in the world frame.
//!
//!     cargo run -p gs-mtdt --example people3d_eval -- [frames] [sequence...] [--learnt] [--served old|any|confirmed] [--world] [--diag] [--pose-net] [--dump DIR] [--no-cascade] [--no-same-person]
//!
//! `--no-cascade` and `--no-same-person` turn the tracker's matching cascade and
//! same-person rule off (ablation). `--dump DIR` writes each sequence's served heads and true heads (with visibility) as CSV
//! for diagnosis (e.g. with py-motmetrics); `--world` tracks in the world frame with the true camera pose (`process_in_world`);
//! `--diag` prints where the false people far from everyone stand; `--pose-net` loads
//! models/openpose_mobilenet_thin.pb so that sitting and lying people are looked for too;
//! `PEOPLE3D_CFG='{"tracker":{"level_velocity":false}}'` overrides config fields.
//!
//! Sequences: people_crossing (= tuned), tuned_all (people_crossing, demo, loop_flight),
//! validation_arc, validation_group, validation (both), close_pair, group_of_three,
//! coat_stand (default: tuned and validation). Prints one line per sequence.

#[path = "../tests/support/json_patch.rs"]
mod json_patch;
#[allow(dead_code)]
#[path = "../tests/support/sim3d.rs"]
mod sim3d;

use gs_mtdt::people3d::People3dConfig;
use gs_sim::SimConfig;
use sim3d::{score_sequence_with, Served};

/// Frames per sequence by default (all of them).
const DEFAULT_FRAMES: usize = 300;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut frames = DEFAULT_FRAMES;
    let mut names: Vec<String> = Vec::new();
    let mut learnt = false;
    let mut diag = false;
    let mut world = false;
    let mut pose_net = false;
    let (mut no_cascade, mut no_same_person) = (false, false);
    let mut dump: Option<std::path::PathBuf> = None;
    let mut served = Served::Confirmed;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--learnt" => learnt = true,
            "--diag" => diag = true,
            "--world" => world = true,
            "--pose-net" => pose_net = true,
            "--no-cascade" => no_cascade = true,
            "--no-same-person" => no_same_person = true,
            "--dump" => dump = args.next().map(Into::into),
            "--served" => {
                served = match args.next().as_deref() {
                    Some("old") => Served::ValidatedVisible,
                    Some("any") => Served::AnyVisible,
                    Some("confirmed") => Served::Confirmed,
                    other => {
                        return Err(format!("--served old|any|confirmed, got {other:?}").into())
                    }
                }
            }
            _ => match a.parse::<usize>() {
                Ok(n) => frames = n,
                Err(_) => names.push(a),
            },
        }
    }
    if names.is_empty() {
        names = vec!["tuned".into(), "validation".into()];
    }
    let mut seqs: Vec<(String, SimConfig)> = Vec::new();
    for n in &names {
        match n.as_str() {
            "tuned" | "people_crossing" => seqs.push((
                "people_crossing (tuned)".into(),
                SimConfig::people_crossing(),
            )),
            "tuned_all" => {
                seqs.push((
                    "people_crossing (tuned)".into(),
                    SimConfig::people_crossing(),
                ));
                seqs.push(("demo (tuned, fusion fit)".into(), SimConfig::demo()));
                seqs.push((
                    "loop_flight (tuned, fusion fit)".into(),
                    SimConfig::loop_flight(),
                ));
            }
            "validation" => seqs.extend(
                SimConfig::validation_family()
                    .into_iter()
                    .map(|(n, c)| (format!("{n} (validation)"), c)),
            ),
            "holdout" => seqs.extend(
                SimConfig::holdout_family()
                    .into_iter()
                    .map(|(n, c)| (format!("{n} (hold-out)"), c)),
            ),
            "holdout_dolly" => seqs.push((n.clone(), SimConfig::holdout_dolly())),
            "holdout_pan" => seqs.push((n.clone(), SimConfig::holdout_pan())),
            "validation_arc" => seqs.push((n.clone(), SimConfig::validation_arc())),
            "validation_group" => seqs.push((n.clone(), SimConfig::validation_group())),
            "group_arc" => seqs.push(("group_arc (tuned)".into(), SimConfig::group_arc())),
            "crossing_arc" => seqs.push(("crossing_arc (tuned)".into(), SimConfig::crossing_arc())),
            "close_pair" => seqs.push((n.clone(), SimConfig::close_pair(0.30))),
            "group_of_three" => seqs.push((n.clone(), SimConfig::group_of_three())),
            "coat_stand" => seqs.push((n.clone(), SimConfig::coat_stand_scene())),
            "field_search" => seqs.push((n.clone(), SimConfig::field_search())),
            "field_search_b" => seqs.push((n.clone(), SimConfig::field_search_second_drone())),
            other => return Err(format!("unknown sequence {other}").into()),
        }
    }
    let cfg = if learnt {
        People3dConfig::default().with_learnt_fusion()
    } else {
        People3dConfig::default()
    };
    // `PEOPLE3D_CFG='{"tracker":{...}}'` overrides config fields (parameter studies).
    let mut cfg = json_patch::patched(cfg, "PEOPLE3D_CFG");
    if no_cascade {
        cfg.tracker.matching_cascade = false;
    }
    if no_same_person {
        cfg.tracker.same_person_radius = 0.0;
    }
    println!(
        "fusion {}, served {served:?}, {} frame, {frames} frames, pose net {pose_net}",
        if learnt { "learnt" } else { "hand-set" },
        if world { "world" } else { "camera" }
    );
    for (name, sim) in seqs {
        let net = if pose_net {
            let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../models")
                .join(gs_mtdt::skeleton::MODEL_FILE);
            Some(gs_mtdt::skeleton::PoseNet::new(
                gs_mtdt::skeleton::SkeletonConfig {
                    model,
                    ..Default::default()
                },
            )?)
        } else {
            None
        };
        let r = score_sequence_with(sim, frames, cfg.clone(), served, world, net);
        println!("{name}: {}", r.line());
        if let Some(dir) = &dump {
            write_rows(dir, &name, &r)?;
        }
        if diag {
            // Where the false people far from everyone stand, on a 0.5 m grid.
            let mut cells: std::collections::BTreeMap<(i64, i64), (usize, f64)> =
                Default::default();
            for p in &r.object_fps {
                let e = cells
                    .entry(((p[0] * 2.0).round() as i64, (p[1] * 2.0).round() as i64))
                    .or_default();
                e.0 += 1;
                e.1 += p[2];
            }
            let mut v: Vec<_> = cells.into_iter().collect();
            v.sort_by_key(|e| std::cmp::Reverse(e.1 .0));
            for ((x, y), (n, z)) in v.iter().take(8) {
                println!(
                    "  object FPs at x {:.1} y {:.1} (z {:.2}): {n}",
                    *x as f64 / 2.0,
                    *y as f64 / 2.0,
                    z / *n as f64
                );
            }
        }
    }
    Ok(())
}

/// Writes `<seq>_served.csv` (frame,id,x,y,z) and `<seq>_truth.csv` (frame,id,x,y,z,visibility).
fn write_rows(dir: &std::path::Path, name: &str, r: &sim3d::SeqReport) -> std::io::Result<()> {
    use std::fmt::Write as _;
    std::fs::create_dir_all(dir)?;
    let stem: String = name.chars().take_while(|c| *c != ' ').collect();
    let mut s = String::from("frame,id,x,y,z\n");
    for p in &r.served_rows {
        let _ = writeln!(
            s,
            "{},{},{:.4},{:.4},{:.4}",
            p.frame, p.id, p.head.x, p.head.y, p.head.z
        );
    }
    std::fs::write(dir.join(format!("{stem}_served.csv")), s)?;
    let mut s = String::from("frame,id,x,y,z,visibility\n");
    for (p, v) in &r.truth_rows {
        let _ = writeln!(
            s,
            "{},{},{:.4},{:.4},{:.4},{v:.3}",
            p.frame, p.id, p.head.x, p.head.y, p.head.z
        );
    }
    std::fs::write(dir.join(format!("{stem}_truth.csv")), s)
}
