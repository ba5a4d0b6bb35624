//! `groundstation bench people3d`: whole 3D detection + tracking per 640x480 frame on one
//! thread, and PCL's GroundBasedPeopleDetectionApp (bench/peers/pcl_people) on the same
//! frames in the same run.
//!
//! `bench` takes a subcommand; other benchmarks add their variant to [`BenchCommand`].

use anyhow::Context;
use clap::{Args, Subcommand};
use gs_core::{ColorImage, DepthImage, Intrinsics};
use gs_mtdt::people3d::{People3d, People3dConfig};
use gs_sim::{SimConfig, Simulator};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The PCL peer's default location after `cmake -B build && cmake --build build`.
const DEFAULT_PEER: &str = "bench/peers/pcl_people/build/pcl_people_bench";
/// The PCL person classifier peer (`--hog-compare`), built by the same cmake flow.
const DEFAULT_CLASSIFIER: &str = "bench/peers/pcl_people/build/pcl_person_classifier";
/// PCL's HOG + linear SVM person classifier.
pub(crate) const PCL_SVM: &str = "models/trainedLinearSVMForPeopleDetectionWithHOG.yaml";
/// Frames run before timing starts (caches, lazy OpenCV init).
const WARMUP: usize = 5;

/// Arguments of `groundstation bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// The benchmark.
    #[command(subcommand)]
    pub command: BenchCommand,
}

/// The benchmarks.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// 3D people detection + tracking per frame, against PCL's people detector.
    People3d(BenchPeople3dArgs),
    /// Ingest throughput over real gRPC into SQLite or PostgreSQL (src/harness/bench.rs).
    Ingest(super::bench::IngestBench),
    /// 2D MTDT speed: motion path vs an OpenCV-Python peer, the whole stage, tracking alone
    /// (src/harness/bench_mtdt2d.rs).
    Mtdt2d(super::bench_mtdt2d::BenchMtdt2dArgs),
    /// The whole service under load: N drones streaming VGA RGB-D by the clock over real
    /// gRPC (src/harness/bench_load.rs).
    Load(super::bench_load::LoadBench),
    /// What a token check costs: first use (Argon2id) and cached (src/harness/bench_auth.rs).
    Auth(super::bench_auth::AuthBench),
    /// SLAM frontend speed at 640x480 against Open3D's RGB-D odometry on the same frames
    /// (src/harness/bench_slam.rs).
    Slam(super::bench_slam::BenchSlamArgs),
    /// The SAR map's finds against the simulator's people: one or two drones with GNSS
    /// through the real service (src/harness/bench_finds.rs).
    Finds(super::bench_finds::FindsBench),
}

/// Arguments of `bench people3d`.
#[derive(Debug, Args)]
pub struct BenchPeople3dArgs {
    /// Frames of the simulator's people_crossing sequence (640x480) to time.
    #[arg(long, default_value_t = 100)]
    pub frames: usize,
    /// The PCL peer binary (skipped when absent).
    #[arg(long, default_value = DEFAULT_PEER)]
    pub pcl_peer: PathBuf,
    /// Where the frames are written as PCD for the peer (default: a temporary folder).
    #[arg(long)]
    pub pcd_dir: Option<PathBuf>,
    /// Instead of timing: compare the HOG cue's classifiers (OpenCV's people SVM, PCL's
    /// HOG + SVM) on every 3D proposal of `--frames` frames of two simulated sequences
    /// (src/harness/bench_people3d_hog.rs).
    #[arg(long)]
    pub hog_compare: bool,
    /// The PCL person classifier binary for `--hog-compare` (skipped when absent).
    #[arg(long, default_value = DEFAULT_CLASSIFIER)]
    pub pcl_classifier: PathBuf,
}

/// Runs one benchmark.
pub fn run(a: BenchArgs) -> anyhow::Result<()> {
    match a.command {
        BenchCommand::People3d(b) => run_people3d(b),
        BenchCommand::Ingest(b) => super::bench::ingest(b),
        BenchCommand::Load(b) => super::bench_load::run(b),
        BenchCommand::Auth(b) => super::bench_auth::run(b),
        BenchCommand::Mtdt2d(b) => super::bench_mtdt2d::run(b),
        BenchCommand::Slam(b) => super::bench_slam::run(b),
        BenchCommand::Finds(b) => super::bench_finds::run(b),
    }
}

fn summary(mut ms: Vec<f64>) -> Value {
    ms.sort_by(f64::total_cmp);
    let pct = |q: f64| {
        ms.get(((ms.len() as f64 - 1.0) * q).round() as usize)
            .copied()
    };
    json!({
        "mean": ms.iter().sum::<f64>() / ms.len().max(1) as f64,
        "p50": pct(0.5),
        "p95": pct(0.95),
        "frames": ms.len(),
    })
}

fn run_people3d(a: BenchPeople3dArgs) -> anyhow::Result<()> {
    if a.hog_compare {
        return super::bench_people3d_hog::run(a.frames, &a.pcl_classifier);
    }
    // One thread, as the target says: OpenCV must not fan out either.
    opencv::core::set_num_threads(1)?;
    let mut cfg = SimConfig::people_crossing();
    cfg.frames = cfg.frames.max(a.frames + WARMUP);
    let sim = Simulator::new(cfg)?;
    let k = sim.config().intrinsics.clone();
    let bar = ProgressBar::new((a.frames + WARMUP) as u64);
    bar.set_style(ProgressStyle::with_template(
        "rendering {bar:40} {pos}/{len}",
    )?);
    let mut frames: Vec<(ColorImage, DepthImage, [f64; 4])> = Vec::new();
    for i in 0..a.frames + WARMUP {
        let f = sim.render(i)?;
        let depth = f.frame.depth.context("simulator frame without depth")?;
        frames.push((f.frame.color, depth, f.ground_plane_cam));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let (ours, people) = time_chain(People3dConfig::default(), &frames, &k)?;
    // The same chain evaluating every cue on every proposal (no early decision).
    let mut all_cues = People3dConfig::default();
    all_cues.fusion.lazy = false;
    let (all, all_people) = time_chain(all_cues, &frames, &k)?;
    let timed = &frames[WARMUP..];
    let peer = if a.pcl_peer.is_file() {
        Some(run_peer(&a, timed, &k)?)
    } else {
        eprintln!(
            "note: PCL peer {} not built; see bench/peers/pcl_people/README.md",
            a.pcl_peer.display()
        );
        None
    };
    let speedup = peer.as_ref().and_then(|p| {
        Some(p.get("ms_per_frame")?.get("mean")?.as_f64()? / ours.get("mean")?.as_f64()?)
    });
    let out = json!({
        "frames": timed.len(),
        "resolution": [k.width, k.height],
        "threads": 1,
        "groundstation": { "ms_per_frame": ours, "people_per_frame": people as f64 / timed.len().max(1) as f64 },
        "groundstation_all_cues": { "ms_per_frame": all, "people_per_frame": all_people as f64 / timed.len().max(1) as f64 },
        "pcl_people": peer,
        "speedup_vs_pcl": speedup,
    });
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

/// Milliseconds per frame of the whole chain with `cfg` (after the warm-up frames), and
/// the people it reported.
fn time_chain(
    cfg: People3dConfig,
    frames: &[(ColorImage, DepthImage, [f64; 4])],
    k: &Intrinsics,
) -> anyhow::Result<(Value, usize)> {
    let mut mtdt = People3d::new(cfg)?;
    let mut ms = Vec::new();
    let mut people = 0usize;
    for (i, (c, d, _)) in frames.iter().enumerate() {
        let t0 = Instant::now();
        let (det, _) = mtdt.process(d, Some(c), k)?;
        if i >= WARMUP {
            ms.push(t0.elapsed().as_secs_f64() * 1e3);
            people += det.people.len();
        }
    }
    Ok((summary(ms), people))
}

fn run_peer(
    a: &BenchPeople3dArgs,
    frames: &[(ColorImage, DepthImage, [f64; 4])],
    k: &Intrinsics,
) -> anyhow::Result<Value> {
    let dir = a.pcd_dir.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("gs-bench-people3d-{}", std::process::id()))
    });
    std::fs::create_dir_all(&dir)?;
    for (i, (c, d, _)) in frames.iter().enumerate() {
        write_pcd(&dir.join(format!("{i:05}.pcd")), c, d, k)?;
    }
    let g = frames[0].2;
    let svm = groundstation::cli::replay::shared_data().join(PCL_SVM);
    let out = std::process::Command::new(&a.pcl_peer)
        .arg(&dir)
        .arg(format!("{},{},{},{}", g[0], g[1], g[2], g[3]))
        .arg(format!("{},{},{},{}", k.fx, k.fy, k.cx, k.cy))
        .arg(&svm)
        .output()
        .with_context(|| format!("running {}", a.pcl_peer.display()))?;
    if a.pcd_dir.is_none() {
        std::fs::remove_dir_all(&dir).ok();
    }
    anyhow::ensure!(
        out.status.success(),
        "PCL peer failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).context("PCL peer output is not JSON")
}

/// An organised binary PCD (x y z rgba, NaN where depth is missing), as a Kinect grabber
/// hands it to PCL.
fn write_pcd(path: &Path, c: &ColorImage, d: &DepthImage, k: &Intrinsics) -> anyhow::Result<()> {
    let (w, h) = (d.width, d.height);
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    write!(
        f,
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgba\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH {w}\nHEIGHT {h}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {}\nDATA binary\n",
        w * h
    )?;
    for v in 0..h {
        for u in 0..w {
            let i = (v * w + u) as usize;
            let z = d.data[i] as f32 / d.scale;
            let (x, y, z) = if d.data[i] == 0 {
                (f32::NAN, f32::NAN, f32::NAN)
            } else {
                let p = k.back_project(u as f64, v as f64, z as f64);
                (p.x as f32, p.y as f32, p.z as f32)
            };
            let rgb = (0xff << 24)
                | ((c.data[i * 3] as u32) << 16)
                | ((c.data[i * 3 + 1] as u32) << 8)
                | c.data[i * 3 + 2] as u32;
            for v in [
                x.to_le_bytes(),
                y.to_le_bytes(),
                z.to_le_bytes(),
                rgb.to_le_bytes(),
            ] {
                f.write_all(&v)?;
            }
        }
    }
    f.flush()?;
    Ok(())
}
