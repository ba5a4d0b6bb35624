//! Parameter sweep in one command: cabinet ATE/RPE (real TUM keyframes), the loop flight with
//! and without loop closure (with each loop edge's error against the simulator's truth) and the
//! frontend's CPU ms per frame at 640x480, for the default config patched by the JSON in
//! `SLAM_CFG` (e.g. `SLAM_CFG='{"dense":{"convergence":1e-4}}'`); `WHAT=cab,loop,bench` picks
//! the parts (`field` the open-air yard of `bench finds`, `FIELD_STEP=k` every k-th frame;
//! `pingpong` adds flights that revisit their path: keyframes per pass, ATE;
//! `holdout` the scene nobody tunes on; `thin` bench load's flight with the gaps a frontend
//! that fell behind sees, `THIN_GAPS=1` every frame).
//! `cargo run --release -p gs-slam --example sweep`.
use gs_core::{ColorImage, DepthImage, Intrinsics, RgbdFrame};
use gs_eval::readers::{read_rgbd_folder, StampedPose};
use gs_eval::{evaluate_trajectory, TrajectoryConfig};
use gs_sim::{SimConfig, Simulator};
use gs_slam::{Slam, SlamConfig, TrackingState};
use std::time::Instant;

/// Overwrites `a`'s fields with `b`'s, recursively.
fn merge(a: &mut serde_json::Value, b: &serde_json::Value) {
    if let (Some(ao), Some(bo)) = (a.as_object_mut(), b.as_object()) {
        for (k, v) in bo {
            merge(ao.entry(k.clone()).or_insert(serde_json::Value::Null), v);
        }
    } else {
        *a = b.clone();
    }
}
/// This thread's CPU seconds (Linux schedstat).
fn cpu() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .map_or(0.0, |ns| ns as f64 * 1e-9)
}
/// One frame's outcome as a letter: Lost, Relocalised, a new Keyframe, or tracked.
fn state_char(out: &gs_slam::TrackOutput) -> char {
    match (&out.state, out.new_keyframe.is_some()) {
        (TrackingState::Lost, _) => 'L',
        (TrackingState::Relocalised, _) => 'R',
        (_, true) => 'K',
        _ => '.',
    }
}
/// The optimised trajectory as stamped poses.
fn traj(slam: &Slam) -> Vec<StampedPose> {
    StampedPose::tracked(slam.trajectory())
}
/// The cabinet keyframes (GS_SHARED_DATA, else ../shared/data next to the repository).
fn cabinet_dir() -> std::path::PathBuf {
    std::env::var("GS_SHARED_DATA")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data").into())
        .join("tum-fr3-cabinet-keyframes")
}

fn main() {
    opencv::core::set_num_threads(1).unwrap();
    let mut v = serde_json::to_value(SlamConfig::default()).unwrap();
    if let Ok(s) = std::env::var("SLAM_CFG") {
        merge(&mut v, &serde_json::from_str(&s).unwrap());
    }
    let cfg: SlamConfig = serde_json::from_value(v).unwrap();
    let what = std::env::var("WHAT").unwrap_or("cab,loop,bench".into());
    if what.contains("cab") {
        let seq = read_rgbd_folder(&cabinet_dir()).unwrap();
        let k = Intrinsics {
            fx: 535.4,
            fy: 539.2,
            cx: 320.1,
            cy: 247.6,
            width: 640,
            height: 480,
            distortion: None,
        };
        let mut slam = Slam::new(&cfg, &k).unwrap();
        let (mut gt, mut lost, mut ft) = (Vec::new(), 0, 0.0);
        for (i, f) in seq.frames.iter().enumerate() {
            let rgb = image::open(&f.rgb).unwrap().into_rgb8();
            let d = image::open(&f.depth).unwrap().into_luma16();
            let (w, h) = rgb.dimensions();
            let frame = RgbdFrame {
                seq: i as u64,
                timestamp_ns: (f.timestamp * 1e9).round() as i64,
                color: ColorImage::new(w, h, rgb.into_raw()).unwrap(),
                depth: Some(DepthImage::new(w, h, d.into_raw(), seq.depth_scale as f32).unwrap()),
                pose_hint: None,
                gps: None,
                attitude: None,
                height_agl: None,
            };
            let c0 = cpu();
            let out = slam.track(&frame).unwrap();
            ft += cpu() - c0;
            if let Some(kf) = out.new_keyframe.clone() {
                slam.map_keyframe(kf).unwrap();
            }
            if out.state == TrackingState::Lost {
                lost += 1;
            }
            if let Some(p) = f.gt_pose {
                gt.push(StampedPose {
                    timestamp: f.timestamp,
                    pose: p,
                });
            }
        }
        let est = traj(&slam);
        if std::env::var("VERBOSE").is_ok() {
            let kfs = slam.backend().keyframes();
            for (i, f) in slam.frames().iter().enumerate().skip(50) {
                let r = f.reference.map(|(id, rel)| {
                    (
                        id.0,
                        kfs.get(id).map(|k| k.seq),
                        rel.translation.vector.norm(),
                    )
                });
                println!("  frame {i} {:?} ref {:?}", f.state, r);
            }
            for e in slam
                .backend()
                .edges()
                .iter()
                .filter(|e| e.to >= 50 || e.kind == gs_slam::pose_graph::EdgeKind::Loop)
            {
                let (a, b) = (
                    kfs.get(gs_core::KeyFrameId(e.from as u64))
                        .map(|k| k.seq as usize),
                    kfs.get(gs_core::KeyFrameId(e.to as u64))
                        .map(|k| k.seq as usize),
                );
                if let (Some(a), Some(b)) = (a, b) {
                    let g = gt[a].pose.inverse() * gt[b].pose;
                    let d = g.inverse() * e.measurement;
                    println!(
                        "  edge {:?} {}->{}: err {:.4} m {:.2} deg",
                        e.kind,
                        a,
                        b,
                        d.translation.vector.norm(),
                        d.rotation.angle().to_degrees()
                    );
                }
            }
            // Consecutive-pair errors (RPE terms) above 2 cm.
            for i in 1..est.len().min(gt.len()) {
                let g = gt[i - 1].pose.inverse() * gt[i].pose;
                let e = est[i - 1].pose.inverse() * est[i].pose;
                let d = g.inverse() * e;
                if d.translation.vector.norm() > 0.02 {
                    println!(
                        "  pair {i}: err {:.4} m {:.2} deg",
                        d.translation.vector.norm(),
                        d.rotation.angle().to_degrees()
                    );
                }
            }
        }
        let m = evaluate_trajectory(&gt, &est, &TrajectoryConfig::default()).unwrap();
        println!(
            "CAB ate {:.4} rpe {:.4} {:.2} lost {lost} loops {} front_ms {:.1}",
            m.ate_rmse,
            m.rpe_trans_rmse,
            m.rpe_rot_rmse_deg,
            slam.backend().loops(),
            ft * 1e3 / seq.frames.len() as f64
        );
    }
    if what.contains("loop") {
        let sim = Simulator::new(SimConfig::loop_flight().scaled(0.5)).unwrap();
        let frames: Vec<RgbdFrame> = (0..sim.len())
            .step_by(3)
            .map(|i| sim.render(i).unwrap().frame)
            .collect();
        let gt: Vec<StampedPose> = (0..sim.len())
            .step_by(3)
            .map(|i| StampedPose {
                timestamp: frames[i / 3].timestamp_ns as f64 * 1e-9,
                pose: sim.pose(i),
            })
            .collect();
        for lc in [true, false] {
            let mut c = cfg.clone();
            c.backend.loop_closure = lc;
            let mut slam = Slam::new(&c, &sim.config().intrinsics).unwrap();
            for f in &frames {
                slam.process(f).unwrap();
            }
            let est = traj(&slam);
            if std::env::var("VERBOSE").is_ok() {
                let states: String = slam
                    .frames()
                    .iter()
                    .map(|f| match f.state {
                        TrackingState::Lost => 'L',
                        TrackingState::Relocalised => 'R',
                        _ => {
                            if f.reference
                                .is_some_and(|r| r.1.translation.vector.norm() == 0.0)
                            {
                                'K'
                            } else {
                                '.'
                            }
                        }
                    })
                    .collect();
                println!("  states {states}");
            }
            let m = evaluate_trajectory(&gt, &est, &TrajectoryConfig::default()).unwrap();
            let kfs: Vec<_> = slam.backend().keyframes().iter().map(|k| k.seq).collect();
            for e in slam
                .backend()
                .edges()
                .iter()
                .filter(|e| e.kind == gs_slam::pose_graph::EdgeKind::Loop)
            {
                // The simulator numbers frames from 1 (`seq = index + 1`).
                let at = |kf: usize| sim.pose((kfs[kf] as usize).saturating_sub(1));
                let g = at(e.from).inverse() * at(e.to);
                let d = g.inverse() * e.measurement;
                println!(
                    "  loop kf {}->{} seq {}->{} gt dist {:.3} err {:.3} m {:.2} deg",
                    e.from,
                    e.to,
                    kfs[e.from],
                    kfs[e.to],
                    g.translation.vector.norm(),
                    d.translation.vector.norm(),
                    d.rotation.angle().to_degrees()
                );
            }
            println!(
                "LOOP lc={lc} ate {:.4} loops {} lost {}",
                m.ate_rmse,
                slam.backend().loops(),
                gt.len() - est.len()
            );
        }
    }
    if what.contains("field") {
        // bench finds' open-air yard (drone A's lap, 30 fps): what tracking costs outdoors,
        // where much of the view is far ground or nothing, frame by frame and per keyframe.
        let sim = Simulator::new(SimConfig::field_search()).unwrap();
        let n: usize = std::env::var("FIELD_FRAMES").map_or(sim.len(), |v| v.parse().unwrap());
        let step: usize = std::env::var("FIELD_STEP").map_or(1, |v| v.parse().unwrap());
        let mut slam = Slam::new(&cfg, &sim.config().intrinsics).unwrap();
        let (mut gt, mut states, mut ft, mut bt, mut worst) =
            (Vec::new(), String::new(), 0.0, 0.0, 0.0f64);
        let frames: Vec<usize> = (0..n.min(sim.len())).step_by(step.max(1)).collect();
        let mut parts = [0.0f64; 6];
        for &i in &frames {
            let f = sim.render(i).unwrap().frame;
            gt.push(StampedPose {
                timestamp: f.timestamp_ns as f64 * 1e-9,
                pose: sim.pose(i),
            });
            let c0 = cpu();
            let out = slam.track(&f).unwrap();
            let dt = cpu() - c0;
            ft += dt;
            worst = worst.max(dt);
            if std::env::var("VERBOSE").is_ok() {
                print!("{:.2}{} ", out.fitness, state_char(&out));
            }
            states.push(state_char(&out));
            if let Some(kf) = out.new_keyframe.clone() {
                let c1 = cpu();
                let up = slam.map_keyframe(kf).unwrap();
                bt += cpu() - c1;
                let t = &up.timing;
                for (a, b) in parts.iter_mut().zip([
                    t.features,
                    t.odometry,
                    t.loop_search,
                    t.loop_verify,
                    t.places,
                    t.optimise,
                ]) {
                    *a += b;
                }
            }
        }
        println!("  states {states}");
        let per = |x: f64| x * 1e3 / slam.backend().keyframes().len().max(1) as f64;
        println!(
            "  backend ms a keyframe: features {:.0} odometry {:.0} loop search {:.0} verify {:.0} \
             places {:.0} optimise {:.0}",
            per(parts[0]),
            per(parts[1]),
            per(parts[2]),
            per(parts[3]),
            per(parts[4]),
            per(parts[5])
        );
        let kfs = slam.backend().keyframes().len();
        let ate = evaluate_trajectory(&gt, &traj(&slam), &TrajectoryConfig::default())
            .map(|m| m.ate_rmse)
            .unwrap_or(f64::NAN);
        println!(
            "FIELD step {step} frames {} ate {ate:.4} lost {} kfs {kfs} front_ms {:.1} \
             worst_ms {:.0} backend_ms_per_kf {:.0}",
            frames.len(),
            states.matches('L').count(),
            ft * 1e3 / frames.len().max(1) as f64,
            worst * 1e3,
            bt * 1e3 / kfs.max(1) as f64
        );
    }
    if what.contains("thin") {
        // bench load's flight (the loop flight's first 150 frames forth and back, 15 fps) as a
        // SLAM frontend that has fallen behind sees it: every frame, or gaps cycling through
        // THIN_GAPS (default 3,9,5,12,7,4,10,6 = ~7 frames, 2 frames/s of 15).
        let mut sc = SimConfig::loop_flight();
        sc.frames = 450;
        let sim = Simulator::new(sc).unwrap();
        let gaps: Vec<usize> = std::env::var("THIN_GAPS")
            .unwrap_or("3,9,5,12,7,4,10,6".into())
            .split(',')
            .map(|g| g.parse().unwrap())
            .collect();
        let sent: usize = std::env::var("THIN_FRAMES").map_or(900, |v| v.parse().unwrap());
        let (distinct, fps) = (150usize, 15.0);
        let at = |i: usize| {
            let p = i % (2 * distinct - 2);
            if p < distinct {
                p
            } else {
                2 * distinct - 2 - p
            }
        };
        let mut slam = Slam::new(&cfg, &sim.config().intrinsics).unwrap();
        let (mut gt, mut states, mut times) = (Vec::new(), String::new(), Vec::new());
        let (mut i, mut g) = (0usize, 0usize);
        while i < sent {
            let mut f = sim.render(at(i)).unwrap().frame;
            f.seq = i as u64;
            f.timestamp_ns = (i as f64 * 1e9 / fps) as i64;
            gt.push(StampedPose {
                timestamp: f.timestamp_ns as f64 * 1e-9,
                pose: sim.pose(at(i)),
            });
            let c0 = cpu();
            let out = slam.track(&f).unwrap();
            times.push(cpu() - c0);
            states.push(state_char(&out));
            if let Some(kf) = out.new_keyframe.clone() {
                slam.map_keyframe(kf).unwrap();
            }
            i += gaps[g % gaps.len()];
            g += 1;
        }
        if std::env::var("VERBOSE").is_ok() {
            println!("  states {states}");
        }
        let ate = evaluate_trajectory(&gt, &traj(&slam), &TrajectoryConfig::default())
            .map(|m| m.ate_rmse)
            .unwrap_or(f64::NAN);
        let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
        times.sort_by(f64::total_cmp);
        let p90 = times.get(times.len() * 9 / 10).copied().unwrap_or(0.0);
        println!(
            "THIN gaps {gaps:?} frames {} ate {ate:.4} lost {} reloc {} kfs {} front_ms {:.1} \
             p90_ms {:.1}",
            states.len(),
            states.matches('L').count(),
            states.matches('R').count(),
            states.matches('K').count(),
            mean * 1e3,
            p90 * 1e3
        );
    }
    if what.contains("demo") {
        // The demo flight (`groundstation demo`): a sideways glide past three walking people.
        let sim = Simulator::new(SimConfig::demo()).unwrap();
        let frames: Vec<RgbdFrame> = (0..sim.len())
            .map(|i| sim.render(i).unwrap().frame)
            .collect();
        let gt: Vec<StampedPose> = (0..sim.len())
            .map(|i| StampedPose {
                timestamp: frames[i].timestamp_ns as f64 * 1e-9,
                pose: sim.pose(i),
            })
            .collect();
        let mut slam = Slam::new(&cfg, &sim.config().intrinsics).unwrap();
        let mut states = String::new();
        for f in &frames {
            let out = slam.track(f).unwrap();
            states.push(match (out.pose.is_some(), out.new_keyframe.is_some()) {
                (false, _) => 'L',
                (true, true) => 'K',
                (true, false) => '.',
            });
            if let Some(kf) = out.new_keyframe.clone() {
                slam.map_keyframe(kf).unwrap();
            }
        }
        println!("  states {states}");
        let est = traj(&slam);
        let lost = gt.len() - est.len();
        let ate = evaluate_trajectory(&gt, &est, &TrajectoryConfig::default())
            .map(|m| m.ate_rmse)
            .unwrap_or(f64::NAN);
        println!(
            "DEMO ate {ate:.4} lost {lost} kfs {}",
            slam.backend().keyframes().len()
        );
    }
    if what.contains("pingpong") {
        // Three passes forth and back over one stretch of path, 640x480 at 30 fps: a map that
        // reuses its keyframes stops growing after the first pass. The loop flight's first
        // 150 frames (tuned on) and the validation arc (never tuned on).
        for (name, cfg_sim, n) in [
            ("loop_flight", SimConfig::loop_flight(), 150),
            ("validation_arc", SimConfig::validation_arc(), 300),
            ("validation_group", SimConfig::validation_group(), 300),
        ] {
            let mut cfg_sim = cfg_sim;
            if std::env::var("NOPEOPLE").is_ok() {
                cfg_sim.people.clear();
            }
            let sim = Simulator::new(cfg_sim).unwrap();
            let n = n.min(sim.len());
            if !std::env::var("SCENES").map_or(true, |v| v.contains(name)) {
                continue;
            }
            let passes: usize = std::env::var("PASSES").map_or(3, |v| v.parse().unwrap());
            let n = std::env::var("PASS_FRAMES").map_or(n, |v| v.parse::<usize>().unwrap().min(n));
            let period = 2 * n - 2;
            let mut slam = Slam::new(&cfg, &sim.config().intrinsics).unwrap();
            let (mut gt, mut ft, mut lost, mut per_pass) = (Vec::new(), 0.0, 0, Vec::new());
            for k in 0..passes * n {
                let i = if k % period < n {
                    k % period
                } else {
                    period - k % period
                };
                let sf = sim.render(i).unwrap();
                let mut f = sf.frame;
                if std::env::var("MASKPEOPLE").is_ok() {
                    // Oracle: the people's true boxes left out, as the stage leaves out the
                    // boxes its person detectors found.
                    let boxes: Vec<_> = sf.people.iter().filter_map(|p| p.bbox).collect();
                    f = gs_slam::mask::without_people(&f, &boxes, cfg.frontend.people_margin);
                }
                f.seq = k as u64;
                f.timestamp_ns = (k as f64 * 1e9 / 30.0) as i64;
                gt.push(StampedPose {
                    timestamp: f.timestamp_ns as f64 * 1e-9,
                    pose: sim.pose(i),
                });
                let c0 = cpu();
                let out = slam.track(&f).unwrap();
                ft += cpu() - c0;
                lost += usize::from(out.pose.is_none());
                if std::env::var("VERBOSE").is_ok() {
                    let err = out.pose.map(|p| {
                        let d = sim.pose(0).inverse() * sim.pose(i);
                        (d.inverse() * p).translation.vector.norm()
                    });
                    println!(
                        "  {k} src {i} {:?} kf {} fit {:.3} err {err:?} ms {:.0}",
                        out.state,
                        out.new_keyframe.is_some(),
                        out.fitness,
                        (cpu() - c0) * 1e3
                    );
                }
                if let Some(kf) = out.new_keyframe.clone() {
                    slam.map_keyframe(kf).unwrap();
                }
                if (k + 1) % n == 0 {
                    per_pass.push(slam.backend().keyframes().len());
                }
            }
            let m = evaluate_trajectory(&gt, &traj(&slam), &TrajectoryConfig::default()).unwrap();
            println!(
                "PINGPONG {name} kfs_per_pass {per_pass:?} ate {:.4} lost {lost} loops {} \
                 front_cpu_ms {:.1}",
                m.ate_rmse,
                slam.backend().loops(),
                ft * 1e3 / (passes * n) as f64
            );
        }
    }
    if what.contains("holdout") {
        // The SLAM hold-out scene (gs-sim `slam_holdout`): nobody tunes or diagnoses on it;
        // one lap, 640x480, every frame.
        let sim = Simulator::new(SimConfig::slam_holdout()).unwrap();
        let mut slam = Slam::new(&cfg, &sim.config().intrinsics).unwrap();
        let (mut gt, mut lost) = (Vec::new(), 0);
        for i in 0..sim.len() {
            let sf = sim.render(i).unwrap();
            let mut f = sf.frame;
            if std::env::var("MASKPEOPLE").is_ok() {
                let boxes: Vec<_> = sf.people.iter().filter_map(|p| p.bbox).collect();
                f = gs_slam::mask::without_people(&f, &boxes, cfg.frontend.people_margin);
            }
            gt.push(StampedPose {
                timestamp: f.timestamp_ns as f64 * 1e-9,
                pose: sim.pose(i),
            });
            lost += usize::from(slam.process(&f).unwrap().pose.is_none());
        }
        let m = evaluate_trajectory(&gt, &traj(&slam), &TrajectoryConfig::default()).unwrap();
        println!(
            "HOLDOUT ate {:.4} rpe {:.4} {:.2} lost {lost} of {} kfs {} loops {}",
            m.ate_rmse,
            m.rpe_trans_rmse,
            m.rpe_rot_rmse_deg,
            sim.len(),
            slam.backend().keyframes().len(),
            slam.backend().loops()
        );
    }
    if what.contains("bench") {
        let sim = Simulator::new(SimConfig::loop_flight()).unwrap();
        let frames: Vec<RgbdFrame> = (0..90).map(|i| sim.render(i).unwrap().frame).collect();
        let mut slam = Slam::new(&cfg, &sim.config().intrinsics).unwrap();
        let (mut ft, mut lost) = (0.0, 0);
        let t = Instant::now();
        for f in &frames {
            let c0 = cpu();
            let out = slam.track(f).unwrap();
            ft += cpu() - c0;
            lost += usize::from(out.pose.is_none());
            if let Some(kf) = out.new_keyframe.clone() {
                slam.map_keyframe(kf).unwrap();
            }
        }
        let gt: Vec<StampedPose> = (0..90)
            .map(|i| StampedPose {
                timestamp: frames[i].timestamp_ns as f64 * 1e-9,
                pose: sim.pose(i),
            })
            .collect();
        let m = evaluate_trajectory(&gt, &traj(&slam), &TrajectoryConfig::default()).unwrap();
        println!(
            "BENCH front_cpu_ms {:.1} lost {lost} kfs {} ate {:.4} total_s {:.1}",
            ft * 1e3 / 90.0,
            slam.backend().keyframes().len(),
            m.ate_rmse,
            t.elapsed().as_secs_f64()
        );
    }
}
