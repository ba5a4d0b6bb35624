//! `groundstation bench ingest`: frames per second stored end to end (VGA JPEG + 16-bit PNG
//! depth over real gRPC into SQLite or PostgreSQL). The `bench` enum lives in
//! bench_people3d.rs; this is its `Ingest` variant.

use groundstation::cli::replay::drone::{self, Pacing};
use groundstation::cli::serve;
use groundstation::config::Config;
use groundstation::ingest::synth;
use groundstation::proto;
use indicatif::ProgressBar;
use std::time::Instant;

/// Flags of `bench ingest`.
#[derive(Debug, Clone, clap::Args)]
pub struct IngestBench {
    /// Database (default: a fresh SQLite file in a temporary folder).
    #[arg(long)]
    pub database_url: Option<String>,
    /// Frames per session.
    #[arg(long, default_value_t = 300)]
    pub frames: u64,
    /// Concurrent sessions (drones).
    #[arg(long, default_value_t = 1)]
    pub sessions: usize,
    /// Image width.
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    /// Image height.
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// Also store colour/depth blobs of every frame.
    #[arg(long)]
    pub store_frames: bool,
    /// Pipelines to run (comma list); the default measures ingest + storage with the 2D
    /// stage only, so perception cost does not hide the ingest path.
    #[arg(long, default_value = "mtdt2d")]
    pub pipelines: String,
}

/// Distinct pre-encoded frames cycled through (encoding is not what is measured).
const DISTINCT_FRAMES: u64 = 10;

/// Runs `bench ingest`.
pub fn ingest(a: IngestBench) -> anyhow::Result<()> {
    let tmp = std::env::temp_dir().join(format!("gs-bench-{}", uuid::Uuid::new_v4().simple()));
    std::fs::create_dir_all(&tmp)?;
    let mut cfg = Config::load(None)?;
    cfg.grpc_addr = "127.0.0.1:0".into();
    cfg.http_addr = "127.0.0.1:0".into();
    cfg.database_url = a
        .database_url
        .clone()
        .unwrap_or_else(|| format!("sqlite://{}/bench.db", tmp.display()));
    let pool: Vec<proto::Frame> = (0..DISTINCT_FRAMES)
        .map(|i| synth::rgbd_frame("", i + 1, a.width, a.height))
        .collect();
    let bytes: usize = pool
        .iter()
        .map(|f| {
            f.color.as_ref().map_or(0, |c| c.data.len())
                + f.depth.as_ref().map_or(0, |d| d.data.len())
        })
        .sum::<usize>()
        / pool.len();
    let rt = tokio::runtime::Runtime::new()?;
    rt.block_on(async {
        let server = serve::start(cfg.clone()).await?;
        // As `serve` runs: tokens on, the drones hold an admin's (several drone ids' sessions).
        let token = groundstation::service::auth::issue(
            server.sessions.store(),
            groundstation::service::auth::Role::Admin,
            None,
            "bench ingest",
        )
        .await?;
        let url = drone::Target::new(&format!("http://{}", server.grpc_addr), Some(&token));
        let open = proto::OpenSessionRequest {
            drone_id: "bench".into(),
            intrinsics: Some(synth::intrinsics(a.width, a.height)),
            depth_scale: synth::SYNTH_DEPTH_SCALE,
            frame_rate: 30.0,
            store_frames: Some(a.store_frames),
            pipelines: groundstation::pipeline::PipelineKind::parse_list(&a.pipelines)
                .map_err(anyhow::Error::msg)?
                .iter()
                .map(|p| p.to_proto() as i32)
                .collect(),
            ..Default::default()
        };
        let t = Instant::now();
        let flights = (0..a.sessions).map(|_| {
            let (url, open, pool) = (url.clone(), open.clone(), &pool);
            async move {
                let pb = ProgressBar::hidden();
                let make = |i: u64| Ok(pool[(i % DISTINCT_FRAMES) as usize].clone());
                drone::fly(&url, open, a.frames, make, Pacing::Fast, &pb).await
            }
        });
        let results = futures::future::join_all(flights).await;
        let secs = t.elapsed().as_secs_f64();
        let mut stored = 0;
        for r in results {
            let (_, tally) = r?;
            stored += tally.stored;
        }
        server.shutdown().await;
        let _ = std::fs::remove_dir_all(&tmp);
        println!(
            "bench ingest: backend {} sessions {} frames {} ({}x{} JPEG + 16-bit PNG, {} KiB/frame, store_frames {}, \
             pipelines {}): stored {stored} in {secs:.2} s = {:.1} frames/s",
            if cfg.database_url.starts_with("postgres") { "postgres" } else { "sqlite" },
            a.sessions,
            a.frames * a.sessions as u64,
            a.width,
            a.height,
            bytes / 1024,
            a.store_frames,
            a.pipelines,
            stored as f64 / secs
        );
        anyhow::Ok(())
    })
}
