//! `groundstation bench slam`: the SLAM frontend's speed at 640x480 on one thread, on the
//! simulator's loop flight written as a TUM folder, against Open3D's hybrid RGB-D odometry
//! (bench/peers/open3d_odometry.py) on the same files in the same run.

use super::bench_mtdt2d::thread_cpu_seconds;
use anyhow::Context;
use clap::Args;
use gs_eval::readers::{read_rgbd_folder, StampedPose};
use gs_eval::{evaluate_trajectory, TrajectoryConfig};
use gs_sim::{SimConfig, Simulator};
use gs_slam::{BackendSync, SlamConfig, ThreadedSlam};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The Open3D peer script.
const DEFAULT_PEER: &str = "bench/peers/open3d_odometry.py";
/// Target: frontend frames per second at 640x480, one thread.
const TARGET_FPS: f64 = 30.0;

/// Arguments of `bench slam`.
#[derive(Debug, Args)]
pub struct BenchSlamArgs {
    /// Frames of the loop flight (30 fps motion, 640x480).
    #[arg(long, default_value_t = 150)]
    pub frames: usize,
    /// Python with open3d-cpu and numpy for the peer (skipped when it cannot run).
    #[arg(long, default_value = "python3")]
    pub python: PathBuf,
    /// The peer script.
    #[arg(long, default_value = DEFAULT_PEER)]
    pub peer: PathBuf,
    /// Folder for the rendered frames (default: a temporary one, removed afterwards).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Renders the first `n` loop-flight frames (of the whole loop's path) as a TUM folder.
fn render(dir: &Path, n: usize) -> anyhow::Result<()> {
    let sim = Simulator::new(SimConfig::loop_flight())?;
    let bar = ProgressBar::new(n as u64).with_style(
        ProgressStyle::with_template("rendering {bar:30} {pos}/{len}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    gs_sim::write_tum_prefix(&sim, n, dir, |done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    Ok(())
}

/// gs-slam's threaded system (the service's) over the folder in `sync` mode. Lockstep maps
/// each keyframe before the next frame: the caller's thread CPU is the frontend's alone and the
/// backend's time per keyframe comes from its own timing. Free runs the frames as fast as the
/// frontend takes them with the backend beside it, as a live drone's session does: the
/// keyframes it makes show the backpressure.
fn run_ours(dir: &Path, sync: BackendSync) -> anyhow::Result<Value> {
    let seq = read_rgbd_folder(dir)?;
    let (k, _) = crate::harness::eval_people3d::read_intrinsics(dir)?
        .context("the rendered folder has no intrinsics.txt")?;
    let cfg = SlamConfig::default();
    let mut slam = ThreadedSlam::new(&cfg, &k, sync, "gs-map-bench".into())?.record_trajectory();
    let frames: Vec<_> = seq
        .frames
        .iter()
        .enumerate()
        .map(|(i, f)| crate::harness::eval_slam::read_frame(f, i, seq.depth_scale))
        .collect::<anyhow::Result<_>>()?;
    let bar = ProgressBar::new(frames.len() as u64).with_style(
        ProgressStyle::with_template(&format!("gs-slam {sync:?} {{bar:30}} {{pos}}/{{len}}"))
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let (mut wall, mut cpu, mut back, mut kfs, mut lost) = (0.0, 0.0, 0.0, 0usize, 0usize);
    let mut max_waiting = 0;
    let mut raw = Vec::new();
    let start = Instant::now();
    for f in &frames {
        let (t0, c0) = (Instant::now(), thread_cpu_seconds());
        let step = slam.track(f)?;
        let step_back: f64 = step.updates.iter().map(|u| u.timing.total()).sum();
        back += step_back;
        // In lockstep the call waited for the backend: that wall time is the backend's.
        let waited = if sync == BackendSync::Lockstep {
            step_back
        } else {
            0.0
        };
        wall += (t0.elapsed().as_secs_f64() - waited).max(0.0);
        cpu += thread_cpu_seconds().zip(c0).map_or(0.0, |(a, b)| a - b);
        match step.out.pose {
            Some(pose) => raw.push(StampedPose {
                timestamp: f.timestamp_ns as f64 * 1e-9,
                pose,
            }),
            None => lost += 1,
        }
        kfs += usize::from(step.out.new_keyframe.is_some());
        max_waiting = max_waiting.max(slam.waiting());
        bar.inc(1);
    }
    bar.finish_and_clear();
    let poses: Vec<StampedPose> = slam
        .trajectory()
        .into_iter()
        .zip(&seq.frames)
        .filter_map(|((_, p), src)| {
            p.map(|pose| StampedPose {
                timestamp: src.timestamp,
                pose,
            })
        })
        .collect();
    let (drained, _) = slam.finish(None)?;
    back += drained
        .updates
        .iter()
        .map(|u| u.timing.total())
        .sum::<f64>();
    let run_wall = start.elapsed().as_secs_f64();
    let gt: Vec<StampedPose> = seq
        .frames
        .iter()
        .filter_map(|f| {
            f.gt_pose.map(|pose| StampedPose {
                timestamp: f.timestamp,
                pose,
            })
        })
        .collect();
    let ate = |est: &[StampedPose]| {
        evaluate_trajectory(&gt, est, &TrajectoryConfig::default())
            .map(|m| m.ate_rmse)
            .ok()
    };
    let n = frames.len().max(1) as f64;
    Ok(json!({
        "system": format!("gs-slam ThreadedSlam, {sync:?} (dense RGB-D to keyframe)"),
        "frames": frames.len(),
        "lost": lost,
        "keyframes": kfs,
        "max_keyframes_waiting": max_waiting,
        "ms_per_frame": wall * 1e3 / n,
        "cpu_ms_per_frame": cpu * 1e3 / n,
        "cpu_fps": n / cpu.max(f64::MIN_POSITIVE),
        "backend_ms_per_keyframe": back * 1e3 / kfs.max(1) as f64,
        "run_wall_s": run_wall,
        "ate_rmse_frontend": ate(&raw),
        "ate_rmse": ate(&poses),
    }))
}

/// Open3D's odometry on the same folder, one OpenMP thread; `None` (with a note) when it
/// cannot run here.
fn run_peer(a: &BenchSlamArgs, dir: &Path, n: usize) -> Option<Value> {
    let pb = ProgressBar::new_spinner().with_message("open3d peer running");
    pb.enable_steady_tick(std::time::Duration::from_millis(200));
    let out = std::process::Command::new(&a.python)
        .arg(&a.peer)
        .arg(dir)
        .args(["--max-frames", &n.to_string()])
        .env("OMP_NUM_THREADS", "1")
        .output();
    pb.finish_and_clear();
    match out {
        Ok(o) if o.status.success() => serde_json::from_slice(&o.stdout)
            .map_err(|e| eprintln!("note: peer skipped, its output is not JSON ({e})"))
            .ok(),
        Ok(o) => {
            eprintln!(
                "note: open3d peer skipped, it failed (pip install open3d-cpu numpy): {}",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            None
        }
        Err(e) => {
            eprintln!(
                "note: {} not runnable ({e}), peer skipped",
                a.python.display()
            );
            None
        }
    }
}

/// Runs `bench slam`: prints one JSON object with both systems and the speed ratio.
pub fn run(a: BenchSlamArgs) -> anyhow::Result<()> {
    opencv::core::set_num_threads(1)?;
    let tmp = std::env::temp_dir().join(format!("gs-bench-slam-{}", std::process::id()));
    let dir = a.out.clone().unwrap_or_else(|| tmp.clone());
    render(&dir, a.frames)?;
    let ours = run_ours(&dir, BackendSync::Lockstep)?;
    let free = run_ours(&dir, BackendSync::Free)?;
    let peer = run_peer(&a, &dir, a.frames);
    if a.out.is_none() {
        std::fs::remove_dir_all(&tmp).ok();
    }
    let ratio = peer
        .as_ref()
        .and_then(|p| {
            p["cpu_ms_per_frame"]
                .as_f64()
                .or(p["ms_per_frame"].as_f64())
        })
        .zip(ours["cpu_ms_per_frame"].as_f64())
        .map(|(p, o)| p / o.max(f64::MIN_POSITIVE));
    let fps = ours["cpu_fps"].as_f64().unwrap_or(0.0);
    let report = json!({
        "resolution": "640x480",
        "threads": 1,
        "gs_slam": ours,
        "gs_slam_free_running": free,
        "open3d": peer,
        "peer_over_ours_cpu_time": ratio,
        "target_fps": TARGET_FPS,
        "target_met": fps >= TARGET_FPS,
    });
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
