//! Learns the 3D people fusion weights from simulator sequences that are not the
//! evaluation one (`demo` and `loop_flight`; `people_crossing` is what `eval people3d` and
//! the tests score): every geometric proposal with all its cues is labelled a person when
//! its head is within 0.3 m of a true head, then P ~ exp(bias + sum w_j l_j) is fitted by
//! logistic regression (gs_mtdt::people3d::fit). Motion and face are held out (see
//! [`HELD_OUT`]) and keep their configured weights.
//!
//!     cargo run --release -p gs-mtdt --example fit_fusion -- [step] [--bias]
//!
//! Frames are taken in consecutive pairs every `step` frames (default 5): the second of a
//! pair has its 3D motion cue. Without `--bias` the bias stays 0 (the thesis's
//! P ~ exp(sum w_j l_j)). Prints the samples and the fitted weights as JSON.

use gs_mtdt::people3d::cues::Cue;
use gs_mtdt::people3d::fit::{fit_fusion, Sample};
use gs_mtdt::people3d::{People3dConfig, PeopleDetector};
use gs_sim::{SimConfig, Simulator};
use nalgebra::Vector3;

/// A proposal is a person when its head is this close to a true head, metres.
const LABEL_DISTANCE: f64 = 0.3;
/// Default stride between frame pairs.
const DEFAULT_STEP: usize = 5;
/// L2 penalty on the weights: small, only to keep a separable fit finite.
const L2: f64 = 0.1;
/// Cues left out of the fit (they keep their configured weight): motion, because every
/// simulated person walks and every simulated object stands still, so its weight would
/// learn the scripts, not people (and a still, injured person must still be found); face,
/// because the simulator draws no faces, so the cue never fires and there is nothing to
/// learn from.
const HELD_OUT: [Cue; 2] = [Cue::Motion, Cue::Face];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let fit_bias = args.iter().any(|a| a == "--bias");
    let step: usize = match args.iter().find(|a| !a.starts_with("--")) {
        Some(a) => a.parse()?,
        None => DEFAULT_STEP,
    };
    let mut cfg = People3dConfig::default();
    // Every proposal, every cue: the fit needs the rejected ones and complete values.
    cfg.fusion.min_confidence = 0.0;
    cfg.fusion.lazy = false;
    let mut samples = Vec::new();
    for (name, sim_cfg) in [
        ("demo", SimConfig::demo()),
        ("loop_flight", SimConfig::loop_flight()),
    ] {
        let sim = Simulator::new(sim_cfg)?;
        let k = sim.config().intrinsics.clone();
        let mut det = PeopleDetector::new(cfg.clone())?;
        let before = samples.len();
        for first in (0..sim.len().saturating_sub(1)).step_by(step.max(1)) {
            for i in [first, first + 1] {
                let f = sim.render(i)?;
                let depth = f.frame.depth.as_ref().ok_or("frame without depth")?;
                let out = det.detect(depth, Some(&f.frame.color), &k)?;
                if i == first {
                    continue;
                }
                let heads: Vec<Vector3<f64>> =
                    f.people.iter().map(|p| Vector3::from(p.head_cam)).collect();
                samples.extend(out.people.iter().map(|p| {
                    let mut cues = p.cues;
                    for c in HELD_OUT {
                        cues.set(c, None);
                    }
                    Sample {
                        cues,
                        person: heads.iter().any(|h| (h - p.head).norm() < LABEL_DISTANCE),
                    }
                }));
            }
        }
        let n = samples.len() - before;
        let pos = samples[before..].iter().filter(|s| s.person).count();
        eprintln!("{name}: {n} proposals, {pos} people");
    }
    let fit = fit_fusion(&samples, L2, fit_bias)?;
    let weights: serde_json::Map<String, serde_json::Value> = Cue::ALL
        .iter()
        .filter(|c| !HELD_OUT.contains(c))
        .map(|&c| (c.name().to_string(), fit.weights[c as usize].into()))
        .collect();
    let out = serde_json::json!({
        "samples": samples.len(),
        "people": samples.iter().filter(|s| s.person).count(),
        "weights": weights,
        "held_out": HELD_OUT.map(Cue::name),
        "bias": fit.bias,
        "log_loss": fit.log_loss,
        "iterations": fit.iterations,
    });
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
