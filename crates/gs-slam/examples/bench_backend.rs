//! Backend cost per keyframe and how it grows with the map, one thread:
//! (1) the simulator's whole loop flight at 640x480, per-phase ms per keyframe in buckets of
//! keyframes; (2) loop search alone against maps of N keyframes (the flight's keyframes
//! repeated, moved far away so only appearance can propose them), with the place shortlist and
//! matching every keyframe; (3) pose-graph optimisation alone on synthetic circles of N
//! keyframes with a loop: the whole graph (a loop closed) and the local window (no loop).
//!
//! `cargo run --release -p gs-slam --example bench_backend [FRAMES]`; one JSON object per line.

use gs_core::Pose;
use gs_sim::{SimConfig, Simulator};
use gs_slam::backend::BackendTiming;
use gs_slam::keyframes::{KeyFrame, KeyFrames};
use gs_slam::loop_closure::candidates;
use gs_slam::places::PlaceIndex;
use gs_slam::pose_graph::{optimise, optimise_from, Edge, EdgeKind};
use gs_slam::{Slam, SlamConfig};
use nalgebra::{Matrix6, Translation3, UnitQuaternion, Vector3};
use std::time::Instant;

/// Keyframes per row of the growth table.
const BUCKET: usize = 10;
/// Map sizes of parts (2) and (3).
const MAP_SIZES: [usize; 4] = [50, 200, 1000, 2000];
/// Part (2) matches every keyframe only up to this map size (it takes minutes beyond).
const EVERY_KEYFRAME_MAX: usize = 200;
/// How far part (2) moves the copies, metres (beyond any proximity search).
const FAR_AWAY_M: f64 = 1000.0;
/// Part (3): metres between synthetic keyframes.
const STEP_M: f64 = 0.15;
/// Part (3): heading drift of the estimate over the whole circle, radians (10 degrees).
const TOTAL_DRIFT_RAD: f64 = 0.17;
/// Part (3): odometry edges per keyframe (as the backend makes).
const ODOMETRY_EDGES: usize = 4;

fn ms(s: f64) -> f64 {
    (s * 1e4).round() / 10.0
}

fn flight(n: usize, cfg: &SlamConfig) -> Result<Vec<KeyFrame>, Box<dyn std::error::Error>> {
    let sim = Simulator::new(SimConfig::loop_flight())?;
    let mut slam = Slam::new(cfg, &sim.config().intrinsics)?;
    let mut rows: Vec<BackendTiming> = Vec::new();
    for i in 0..n.min(sim.len()) {
        let f = sim.render(i)?.frame;
        let out = slam.track(&f)?;
        if let Some(kf) = out.new_keyframe {
            let t = Instant::now();
            let up = slam.map_keyframe(kf)?;
            let total = t.elapsed().as_secs_f64();
            rows.push(up.timing);
            if rows.len().is_multiple_of(BUCKET) || i + 1 == n.min(sim.len()) {
                let b = &rows[rows.len().saturating_sub(BUCKET)..];
                let mean = |g: fn(&BackendTiming) -> f64| {
                    ms(b.iter().map(g).sum::<f64>() / b.len() as f64)
                };
                println!(
                    "{{\"part\": \"flight\", \"keyframes\": {}, \"loops\": {}, \"features_ms\": {}, \"odometry_ms\": {}, \"loop_search_ms\": {}, \"loop_verify_ms\": {}, \"places_ms\": {}, \"optimise_ms\": {}, \"last_total_ms\": {}}}",
                    rows.len(),
                    slam.backend().loops(),
                    mean(|t| t.features),
                    mean(|t| t.odometry),
                    mean(|t| t.loop_search),
                    mean(|t| t.loop_verify),
                    mean(|t| t.places),
                    mean(|t| t.optimise),
                    ms(total)
                );
            }
        }
    }
    Ok(slam.backend().keyframes().iter().cloned().collect())
}

fn loop_search(real: &[KeyFrame], cfg: &SlamConfig) -> Result<(), Box<dyn std::error::Error>> {
    let Some(query) = real.last() else {
        return Ok(());
    };
    for &n in &MAP_SIZES {
        let mut map = KeyFrames::default();
        for i in 0..n {
            let mut kf = real[i % (real.len() - 1)].clone();
            kf.pose = Pose::from_parts(
                Translation3::new(FAR_AWAY_M + i as f64, 0.0, 0.0),
                UnitQuaternion::identity(),
            );
            map.push(kf);
        }
        let mut places = PlaceIndex::default();
        places.update(&map, &cfg.places)?;
        let mut q = query.clone();
        q.id = map.next_id();
        let mut all = cfg.clone();
        all.places.shortlist = 0;
        for (name, c) in [("shortlist", cfg), ("every_keyframe", &all)] {
            if name == "every_keyframe" && n > EVERY_KEYFRAME_MAX {
                continue;
            }
            let t = Instant::now();
            let bag = match places.vocabulary() {
                Some(v) => Some(v.quantise(&q.features.descriptors)?),
                None => None,
            };
            let found = candidates(&q, bag.as_ref(), &map, &places, c)?;
            println!(
                "{{\"part\": \"loop_search\", \"mode\": \"{name}\", \"map_keyframes\": {n}, \"ms\": {}, \"candidates\": {}}}",
                ms(t.elapsed().as_secs_f64()),
                found.len()
            );
        }
    }
    Ok(())
}

fn pose_graph(cfg: &SlamConfig) -> Result<(), Box<dyn std::error::Error>> {
    for &n in &MAP_SIZES {
        // A circle of n keyframes; odometry measured exactly, estimates drifted, one loop.
        let radius = STEP_M * n as f64 / std::f64::consts::TAU;
        let truth: Vec<Pose> = (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                Pose::from_parts(
                    Translation3::new(radius * a.cos(), radius * a.sin(), 0.0),
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a),
                )
            })
            .collect();
        let mut edges = Vec::new();
        for j in 1..n {
            for i in j.saturating_sub(ODOMETRY_EDGES)..j {
                edges.push(Edge {
                    from: i,
                    to: j,
                    measurement: truth[i].inverse() * truth[j],
                    information: Matrix6::identity() * 1e4,
                    kind: EdgeKind::Odometry,
                });
            }
        }
        edges.push(Edge {
            from: 0,
            to: n - 1,
            measurement: truth[0].inverse() * truth[n - 1],
            information: Matrix6::identity() * 1e4,
            kind: EdgeKind::Loop,
        });
        let drift = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), TOTAL_DRIFT_RAD / n as f64);
        let mut nodes: Vec<Pose> = Vec::with_capacity(n);
        for (i, t) in truth.iter().enumerate() {
            nodes.push(match i {
                0 => *t,
                _ => {
                    let prev = nodes[i - 1];
                    prev * Pose::from_parts(Translation3::identity(), drift)
                        * (truth[i - 1].inverse() * t)
                }
            });
        }
        // What a keyframe that closes no loop costs: the newest `local_window` keyframes.
        let mut local = nodes.clone();
        let fixed = n.saturating_sub(cfg.pose_graph.local_window);
        let t = Instant::now();
        optimise_from(&mut local, &edges, &cfg.pose_graph, fixed)?;
        let local_ms = ms(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let r = optimise(&mut nodes, &edges, &cfg.pose_graph)?;
        let err = nodes
            .iter()
            .zip(&truth)
            .map(|(a, b)| (a.translation.vector - b.translation.vector).norm())
            .fold(0.0, f64::max);
        println!(
            "{{\"part\": \"pose_graph\", \"keyframes\": {n}, \"edges\": {}, \"ms\": {}, \"iterations\": {}, \"max_error_m\": {err:.4}, \"local_window_ms\": {local_ms}}}",
            edges.len(),
            ms(t.elapsed().as_secs_f64()),
            r.iterations
        );
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    opencv::core::set_num_threads(1)?;
    let n: usize = match std::env::args().nth(1) {
        Some(s) => s.parse()?,
        None => usize::MAX,
    };
    let cfg = SlamConfig::default();
    let real = flight(n, &cfg)?;
    if real.len() >= 2 {
        loop_search(&real, &cfg)?;
    }
    pose_graph(&cfg)?;
    Ok(())
}
