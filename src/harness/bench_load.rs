//! `groundstation bench load`: N simulated drones streaming VGA RGB-D by the clock (a camera
//! does not wait for acks) over real gRPC into the service, in-process or at `--server`.
//! Reports per drone frames sent / stored / dropped and frame-to-ack p50 / p99, per stage the
//! frames processed and skipped and the latency quantiles, and the server's CPU and RSS
//! sampled every second; JSON on stdout.

use anyhow::Context;
use groundstation::cli::serve;
use groundstation::config::Config;
use groundstation::pipeline::PipelineKind;
use groundstation::proto::{self, AckStatus};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Flags of `bench load`.
#[derive(Debug, Clone, clap::Args)]
pub struct LoadBench {
    /// Concurrent drones.
    #[arg(long, default_value_t = 1)]
    pub drones: usize,
    /// Frames per second each drone sends, by the clock.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Seconds each drone flies.
    #[arg(long, default_value_t = 60.0)]
    pub seconds: f64,
    /// Pipelines (comma list of mtdt2d, mtdt3d, slam; `none` = storage only).
    #[arg(long, default_value = "mtdt2d,mtdt3d,slam")]
    pub pipelines: String,
    /// Database of the in-process server (default: a fresh SQLite file in a temporary folder).
    #[arg(long)]
    pub database_url: Option<String>,
    /// An already running server's gRPC URL instead of the in-process one (its CPU and RSS
    /// are then not sampled).
    #[arg(long)]
    pub server: Option<String>,
    /// The drones' token for `--server`: an admin's (the drones fly `bench-load-0`, `-1`, ...).
    #[arg(long, env = "GS_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
    /// Run the in-process server without authentication (to measure what auth costs).
    #[arg(long)]
    pub insecure_no_auth: bool,
    /// Distinct frames rendered from the simulator's loop flight (VGA, moving camera, a
    /// walking person), flown forth and back so the camera path stays continuous.
    #[arg(long, default_value_t = 150)]
    pub distinct: usize,
    /// Frames one lap of the flight takes (450 = the loop flight's own 15 s lap at 30 fps,
    /// 24 deg/s; sessions 5-10 measured with 150: the same lap three times as fast).
    #[arg(long, default_value_t = 450)]
    pub lap_frames: usize,
    /// The sessions' 2D detector (as `replay --detector-2d`); the server's default otherwise.
    #[arg(long, value_parser = ["motion_hog", "classical", "upper_body", "learned", "auto"])]
    pub detector_2d: Option<String>,
    /// Image scale of the simulated camera (1 = VGA).
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
}

/// The drones' id (one token for all of them).
const DRONE_ID: &str = "bench-load";
/// Thread-name prefix of the drones' runtime, so their CPU is not counted as the server's.
const DRONE_THREADS: &str = "bench-drone";
/// Worker threads of the drones' runtime.
const DRONE_WORKERS: usize = 1;
/// How long a drone waits for its last acks after its last frame.
const ACK_GRACE: Duration = Duration::from_secs(30);

/// What one drone saw.
#[derive(Debug, Default)]
struct DroneStats {
    session: String,
    sent: u64,
    stored: u64,
    dropped: u64,
    rejected: u64,
    other: u64,
    latencies_ms: Vec<f64>,
}

/// One sample of the server process.
#[derive(Debug, Clone, Copy)]
struct Sample {
    t: f64,
    cpu_s: f64,
    rss_mb: f64,
}

/// utime + stime, in clock ticks, of a `/proc/.../stat` text (the 12th and 13th fields after
/// the parenthesised name).
fn stat_ticks(stat: &str) -> u64 {
    let rest = stat.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let field = |i: usize| f.get(i).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0);
    field(11) + field(12)
}

/// CPU seconds of this process less its drones' threads, and RSS. The process's own total
/// counts threads that have ended (a closed session's stage threads); the drones' threads live
/// for the whole run.
pub(crate) fn sample_self(tick: f64) -> Option<(f64, f64)> {
    let total = stat_ticks(&std::fs::read_to_string("/proc/self/stat").ok()?);
    let mut drone_ticks = 0u64;
    for task in std::fs::read_dir("/proc/self/task").ok()?.flatten() {
        let p = task.path();
        let comm = std::fs::read_to_string(p.join("comm")).unwrap_or_default();
        if comm.starts_with(DRONE_THREADS) {
            drone_ticks += stat_ticks(&std::fs::read_to_string(p.join("stat")).unwrap_or_default());
        }
    }
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let rss_kb: f64 = status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())?;
    Some((
        total.saturating_sub(drone_ticks) as f64 / tick,
        rss_kb / 1024.0,
    ))
}

/// The index of the `i`-th frame sent when `n` frames are flown forth and back.
fn ping_pong(i: u64, n: usize) -> usize {
    if n < 2 {
        return 0;
    }
    let period = 2 * n as u64 - 2;
    let k = (i % period) as usize;
    if k < n {
        k
    } else {
        period as usize - k
    }
}

/// The q-quantile (0..1) of `v`, nearest rank; 0 when empty.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let i = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[i]
}

/// p50 and p99 of a Prometheus histogram (`name`, label `stage`) by linear interpolation in
/// its buckets, as histogram_quantile does; with the count.
fn histogram_quantiles(metrics: &str, name: &str, stage: &str) -> (u64, f64, f64) {
    let mut buckets: Vec<(f64, f64)> = Vec::new();
    let prefix = format!("{name}_bucket{{");
    for line in metrics.lines().filter(|l| l.starts_with(&prefix)) {
        if !line.contains(&format!("stage=\"{stage}\"")) {
            continue;
        }
        let le = line
            .split("le=\"")
            .nth(1)
            .and_then(|r| r.split('"').next())
            .map(|s| {
                if s == "+Inf" {
                    f64::INFINITY
                } else {
                    s.parse().unwrap_or(f64::NAN)
                }
            });
        let count = line.rsplit(' ').next().and_then(|c| c.parse::<f64>().ok());
        if let (Some(le), Some(c)) = (le, count) {
            buckets.push((le, c));
        }
    }
    buckets.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total = buckets.last().map_or(0.0, |b| b.1);
    let q = |q: f64| -> f64 {
        let rank = q * total;
        let mut prev = (0.0, 0.0);
        for &(le, c) in &buckets {
            if c >= rank {
                if le.is_infinite() {
                    return prev.0;
                }
                let frac = if c > prev.1 {
                    (rank - prev.1) / (c - prev.1)
                } else {
                    0.0
                };
                return prev.0 + (le - prev.0) * frac;
            }
            prev = (le, c);
        }
        prev.0
    };
    (total as u64, q(0.5) * 1e3, q(0.99) * 1e3)
}

/// Renders the frames the drones cycle through.
fn render(a: &LoadBench) -> anyhow::Result<(Vec<proto::Frame>, gs_sim::SimConfig)> {
    let mut cfg = gs_sim::SimConfig::loop_flight().scaled(a.scale);
    cfg.frames = a.lap_frames.max(1);
    let sim = gs_sim::Simulator::new(cfg.clone()).context("building the simulated flight")?;
    let n = a.distinct.clamp(1, sim.len());
    let pb = ProgressBar::new(n as u64);
    pb.set_style(
        ProgressStyle::with_template("rendering {bar:40} {pos}/{len} frames")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut frames = Vec::with_capacity(n);
    for i in 0..n {
        let f = sim
            .render(i)
            .map_err(|e| anyhow::anyhow!("rendering frame {i}: {e}"))?;
        frames.push(groundstation::ingest::synth::encode_rgbd(&f.frame));
        pb.inc(1);
    }
    pb.finish_and_clear();
    Ok((frames, cfg))
}

/// One drone: opens a session, sends `n` frames at `fps` by the clock, collects the acks.
async fn drone(
    url: groundstation::cli::replay::drone::Target,
    open: proto::OpenSessionRequest,
    frames: Arc<Vec<proto::Frame>>,
    n: u64,
    fps: f64,
) -> anyhow::Result<DroneStats> {
    let mut c = groundstation::cli::replay::drone::connect(&url).await?;
    let session = c
        .open_session(open)
        .await
        .context("OpenSession")?
        .into_inner()
        .session_id;
    let (tx, rx) = tokio::sync::mpsc::channel::<proto::Frame>(1024);
    let sent_at: Arc<Mutex<HashMap<u64, Instant>>> = Arc::default();
    let (sess, times) = (session.clone(), Arc::clone(&sent_at));
    let sender = tokio::spawn(async move {
        let t0 = tokio::time::Instant::now();
        let period = Duration::from_secs_f64(1.0 / fps.max(0.001));
        for i in 0..n {
            tokio::time::sleep_until(t0 + period * i as u32).await;
            let mut f = frames[ping_pong(i, frames.len())].clone();
            f.session_id = sess.clone();
            f.seq = i + 1;
            f.timestamp_ns = (i as f64 * 1e9 / fps) as i64;
            times
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .insert(f.seq, Instant::now());
            if tx.send(f).await.is_err() {
                break;
            }
        }
        // Dropping the sender ends the stream once the acks are in.
    });
    // The sender runs first: the server answers the call once the first frame is in.
    let mut acks = c
        .stream_frames(tokio_stream::wrappers::ReceiverStream::new(rx))
        .await
        .context("StreamFrames")?
        .into_inner();
    let mut st = DroneStats {
        session: session.clone(),
        sent: n,
        ..Default::default()
    };
    let deadline = Duration::from_secs_f64(n as f64 / fps.max(0.001)) + ACK_GRACE;
    let collect = async {
        while let Some(a) = acks.message().await? {
            let at = sent_at
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .remove(&a.seq);
            if let Some(t) = at {
                st.latencies_ms.push(t.elapsed().as_secs_f64() * 1e3);
            }
            match AckStatus::try_from(a.status) {
                Ok(AckStatus::AckStored) => st.stored += 1,
                Ok(AckStatus::AckDropped) => st.dropped += 1,
                Ok(AckStatus::AckRejected) => st.rejected += 1,
                _ => st.other += 1,
            }
        }
        anyhow::Ok(())
    };
    match tokio::time::timeout(deadline, collect).await {
        Ok(r) => r?,
        Err(_) => tracing::warn!(session = %session, "acks still missing after the grace period"),
    }
    sender.abort();
    c.close_session(proto::CloseSessionRequest {
        session_id: session.clone(),
    })
    .await
    .context("CloseSession")?;
    Ok(st)
}

/// Runs `bench load`.
pub fn run(a: LoadBench) -> anyhow::Result<()> {
    serve::init_tracing();
    let pipelines = if a.pipelines.trim() == "none" {
        Vec::new()
    } else {
        PipelineKind::parse_list(&a.pipelines).map_err(anyhow::Error::msg)?
    };
    let (frames, sim) = render(&a)?;
    let frames = Arc::new(frames);
    let tmp = std::env::temp_dir().join(format!("gs-load-{}", uuid::Uuid::new_v4().simple()));
    std::fs::create_dir_all(&tmp)?;
    let mut cfg = Config::load(None)?;
    cfg.grpc_addr = "127.0.0.1:0".into();
    cfg.auth.enabled = !a.insecure_no_auth;
    cfg.http_addr = "127.0.0.1:0".into();
    cfg.database_url = a
        .database_url
        .clone()
        .unwrap_or_else(|| format!("sqlite://{}/load.db", tmp.display()));
    let server_rt = tokio::runtime::Runtime::new()?;
    let drone_rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(DRONE_WORKERS)
        .thread_name(DRONE_THREADS)
        .enable_all()
        .build()?;
    let server = match &a.server {
        Some(_) => None,
        None => Some(server_rt.block_on(serve::start(cfg.clone()))?),
    };
    let url = match (&a.server, &server) {
        (Some(u), _) => groundstation::cli::replay::drone::Target::new(u, a.token.as_deref()),
        (None, Some(s)) => {
            // The in-process server runs as `serve` does, tokens on: the drones get one.
            let token = match s.sessions.auth().enabled() {
                // One admin token for all drones (each flies its own drone id).
                true => Some(server_rt.block_on(groundstation::service::auth::issue(
                    s.sessions.store(),
                    groundstation::service::auth::Role::Admin,
                    None,
                    "bench load",
                ))?),
                false => None,
            };
            groundstation::cli::replay::drone::Target::new(
                &format!("http://{}", s.grpc_addr),
                token.as_deref(),
            )
        }
        (None, None) => anyhow::bail!("no server"),
    };
    let open = proto::OpenSessionRequest {
        drone_id: DRONE_ID.into(),
        intrinsics: Some(groundstation::ingest::synth::proto_intrinsics(
            &sim.intrinsics,
        )),
        depth_scale: sim.depth_scale,
        frame_rate: a.fps as f32,
        pipelines: pipelines.iter().map(|p| p.to_proto() as i32).collect(),
        store_frames: Some(false),
        detector_2d: groundstation::cli::replay::detector_2d_proto(a.detector_2d.as_deref()) as i32,
        ..Default::default()
    };
    // Storage only: an empty list would mean "every pipeline the frames allow".
    let storage_only = pipelines.is_empty();
    let n = (a.seconds * a.fps).round() as u64;
    let tick = 100.0; // USER_HZ on Linux
    let samples: Arc<Mutex<Vec<Sample>>> = Arc::default();
    let sampling = Arc::new(std::sync::atomic::AtomicBool::new(true));
    let sampler = {
        let (samples, on) = (Arc::clone(&samples), Arc::clone(&sampling));
        let in_process = server.is_some();
        std::thread::spawn(move || {
            let t0 = Instant::now();
            while in_process && on.load(std::sync::atomic::Ordering::Relaxed) {
                if let Some((cpu_s, rss_mb)) = sample_self(tick) {
                    let s = Sample {
                        t: t0.elapsed().as_secs_f64(),
                        cpu_s,
                        rss_mb,
                    };
                    samples.lock().unwrap_or_else(|p| p.into_inner()).push(s);
                }
                std::thread::sleep(Duration::from_secs(1));
            }
        })
    };
    let t = Instant::now();
    let results = drone_rt.block_on(async {
        let flights = (0..a.drones).map(|i| {
            let mut open = open.clone();
            open.drone_id = format!("bench-load-{i}");
            if storage_only {
                open.pipelines = vec![proto::Pipeline::None as i32];
            }
            tokio::spawn(drone(url.clone(), open, Arc::clone(&frames), n, a.fps))
        });
        futures::future::join_all(flights).await
    });
    let wall = t.elapsed().as_secs_f64();
    sampling.store(false, std::sync::atomic::Ordering::Relaxed);
    let _ = sampler.join();
    let mut drones = Vec::new();
    for r in results {
        drones.push(r.context("drone task")??);
    }
    let store = server.as_ref().map(|s| s.sessions.store().clone());
    let report = server_rt.block_on(summarise(&a, &drones, store.as_ref(), &samples, wall))?;
    if let Some(s) = server {
        server_rt.block_on(s.shutdown());
    }
    let _ = std::fs::remove_dir_all(&tmp);
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}

async fn summarise(
    a: &LoadBench,
    drones: &[DroneStats],
    store: Option<&groundstation::store::Store>,
    samples: &Mutex<Vec<Sample>>,
    wall: f64,
) -> anyhow::Result<Value> {
    let mut per_drone = Vec::new();
    for d in drones {
        let mut lat = d.latencies_ms.clone();
        let session = match store {
            Some(st) => serde_json::to_value(st.get_session(&d.session).await?)?,
            None => Value::Null,
        };
        let stage = |k: &str| session[k].clone();
        per_drone.push(json!({
            "session": d.session,
            "sent": d.sent,
            "stored": d.stored,
            "dropped": d.dropped,
            "rejected": d.rejected,
            "other": d.other,
            "stored_pct": 100.0 * d.stored as f64 / d.sent.max(1) as f64,
            "ack_p50_ms": quantile(&mut lat, 0.5),
            "ack_p99_ms": quantile(&mut lat, 0.99),
            "frames_processed": stage("frames_processed"),
            "frames_skipped": stage("frames_skipped"),
            "failed_stages": stage("failed_stages"),
        }));
    }
    let mut stages = serde_json::Map::new();
    if store.is_some() {
        let metrics = groundstation::metrics::render();
        for k in PipelineKind::ALL {
            let (count, p50, p99) =
                histogram_quantiles(&metrics, groundstation::metrics::STAGE_LATENCY, k.as_str());
            stages.insert(
                k.as_str().into(),
                json!({"frames": count, "latency_p50_ms": p50, "latency_p99_ms": p99,
                       "frames_per_s": count as f64 / wall / a.drones.max(1) as f64}),
            );
        }
    }
    let samples = samples.lock().unwrap_or_else(|p| p.into_inner()).clone();
    let cpu = match (samples.first(), samples.last()) {
        (Some(f), Some(l)) if l.t > f.t => (l.cpu_s - f.cpu_s) / (l.t - f.t),
        _ => 0.0,
    };
    let rss_at = |secs: f64| {
        samples
            .iter()
            .find(|s| s.t >= secs)
            .or(samples.last())
            .map_or(0.0, |s| s.rss_mb)
    };
    let rss_max = samples.iter().map(|s| s.rss_mb).fold(0.0, f64::max);
    Ok(json!({
        "drones": a.drones,
        "fps": a.fps,
        "seconds": a.seconds,
        "pipelines": a.pipelines,
        "wall_s": wall,
        "per_drone": per_drone,
        "stages": stages,
        "server_cpu_cores": cpu,
        "server_cpu_s": samples.last().map_or(0.0, |s| s.cpu_s),
        "rss_mb_at_10s": rss_at(10.0),
        // The 4-drone target's growth is from minute 1 on.
        "rss_mb_at_60s": rss_at(60.0),
        "rss_mb_end": samples.last().map_or(0.0, |s| s.rss_mb),
        "rss_mb_max": rss_max,
        "samples": samples.iter().map(|s| json!([s.t, s.cpu_s, s.rss_mb])).collect::<Vec<_>>(),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ping_pong_turns_at_both_ends() {
        let seq: Vec<usize> = (0..9).map(|i| ping_pong(i, 4)).collect();
        assert_eq!(seq, vec![0, 1, 2, 3, 2, 1, 0, 1, 2]);
        assert_eq!(ping_pong(5, 1), 0);
    }

    #[test]
    fn quantiles_of_a_histogram_interpolate_in_the_bucket() {
        let m = "x_bucket{stage=\"slam\",le=\"0.01\"} 50\nx_bucket{stage=\"slam\",le=\"0.1\"} 100\n\
                 x_bucket{stage=\"slam\",le=\"+Inf\"} 100\nx_bucket{stage=\"other\",le=\"0.01\"} 7\n";
        let (n, p50, p99) = histogram_quantiles(m, "x", "slam");
        assert_eq!(n, 100);
        assert!((p50 - 10.0).abs() < 1e-9, "{p50}");
        assert!((p99 - 98.2).abs() < 1e-6, "{p99}");
        let mut v = vec![3.0, 1.0, 2.0];
        assert_eq!(quantile(&mut v, 0.5), 2.0);
    }
}
