//! `groundstation demo`: start the service on SQLite, fly the simulated RGB-D drone (gs-sim)
//! into it over real gRPC, then a colour-only drone over an aerial search field beside it
//! (demo_aerial.rs), print what was stored and where to look; keep serving until Ctrl-C unless
//! `--exit`.

use super::replay::drone::{self, Pacing};
use super::serve;
use crate::config::Config;
use crate::proto;
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

/// Where the demo flight is on Earth: a field by Interlaken, Switzerland (WGS84, metres above
/// the ellipsoid).
const DEMO_ORIGIN: gs_core::GeoFix = gs_core::GeoFix {
    lat: 46.6863,
    lon: 7.8632,
    alt: 620.0,
};

/// Flags of `demo`.
#[derive(Debug, Clone, clap::Args)]
pub struct DemoArgs {
    /// Stop after the flight instead of serving until Ctrl-C.
    #[arg(long)]
    pub exit: bool,
    /// The database (default: the embedded SQLite file).
    #[arg(long, default_value = crate::config::DEFAULT_DATABASE_URL)]
    pub database_url: String,
    /// gRPC address.
    #[arg(long, default_value = "127.0.0.1:50051")]
    pub grpc_addr: String,
    /// HTTP address (REST, dashboard).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub http_addr: String,
    /// Frames to fly (default: the demo preset's).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Image scale of the simulated camera (1 = VGA; 0.5 renders 4x faster).
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
    /// Frames the second, colour-only drone flies over the aerial field (0: none).
    #[arg(long, default_value_t = super::demo_aerial::DEFAULT_FRAMES)]
    pub aerial_frames: usize,
}

/// Runs the demo.
pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    serve::init_tracing();
    let mut cfg = Config::load(None)?;
    cfg.database_url = args.database_url.clone();
    cfg.grpc_addr = args.grpc_addr.clone();
    cfg.http_addr = args.http_addr.clone();
    // The demo is a look around on this machine (loopback by default): no tokens, so the
    // printed links open in a browser as they are. `serve` requires them.
    cfg.auth.enabled = false;
    let mut sim_cfg = gs_sim::SimConfig::demo_flight().scaled(args.scale);
    // The flight is placed on Earth (a consumer GNSS fix every 3rd frame, odometry as the pose
    // hint) so its people reach the SAR map.
    sim_cfg.geo = Some(gs_sim::GeoSpec::at(DEMO_ORIGIN));
    if let Some(n) = args.frames {
        sim_cfg.frames = n;
    }
    let sim = gs_sim::Simulator::new(sim_cfg.clone()).context("building the simulated flight")?;
    let rt = tokio::runtime::Runtime::new()?;
    rt.block_on(async {
        let server = serve::start(cfg).await?;
        serve::print_addresses(&server);
        let url = drone::Target::new(
            &format!("http://127.0.0.1:{}", server.grpc_addr.port()),
            None,
        );
        let http = format!("http://127.0.0.1:{}", server.http_addr.port());
        let open = proto::OpenSessionRequest {
            drone_id: "sim-drone".into(),
            intrinsics: Some(crate::ingest::synth::proto_intrinsics(&sim_cfg.intrinsics)),
            depth_scale: sim_cfg.depth_scale,
            frame_rate: sim_cfg.fps as f32,
            store_frames: Some(true),
            // A simulator flown as fast as it renders: every pipeline sees every frame.
            wait_for_perception: Some(true),
            ..Default::default()
        };
        let pb = ProgressBar::new(sim.len() as u64);
        pb.set_style(
            ProgressStyle::with_template("flying {bar:40} {pos}/{len} frames {per_sec}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        let make = |i: u64| -> anyhow::Result<proto::Frame> {
            let f = sim
                .render(i as usize)
                .map_err(|e| anyhow::anyhow!("rendering frame {i}: {e}"))?;
            Ok(crate::ingest::synth::encode_rgbd(&f.frame))
        };
        let flown = drone::fly(&url, open, sim.len() as u64, make, Pacing::Fast, &pb).await;
        pb.finish_and_clear();
        let (session, tally) = match flown {
            Ok(v) => v,
            Err(e) => {
                server.shutdown().await;
                return Err(e);
            }
        };
        let c = drone::close(&url, &session).await?;
        println!("simulated flight done: session {session}");
        let aerial = if args.aerial_frames > 0 {
            match super::demo_aerial::fly(&url, DEMO_ORIGIN, args.aerial_frames, args.scale).await {
                Ok(s) => Some(s),
                Err(e) => {
                    server.shutdown().await;
                    return Err(e);
                }
            }
        } else {
            None
        };
        println!(
            "stored {} of {} frames (duplicate {}, dropped {}, rejected {})",
            c.frames_stored,
            c.frames_received,
            tally.duplicate,
            c.frames_dropped,
            c.frames_rejected
        );
        if let Some(a) = &aerial {
            println!(
                "aerial colour-only drone done: session {a} (its people are on the SAR map, \
                 placed on the ground from 25 m up)"
            );
        }
        println!("look at:");
        println!("  dashboard   {http}/");
        println!("  SAR map     {http}/map");
        println!("  finds       {http}/api/v1/finds.geojson");
        println!("  sessions    {http}/api/v1/sessions");
        println!("  session     {http}/api/v1/sessions/{session}");
        println!("  frames      {http}/api/v1/sessions/{session}/frames");
        println!("  tracks      {http}/api/v1/sessions/{session}/tracks");
        println!("  tracks.csv  {http}/api/v1/sessions/{session}/tracks.csv");
        println!("  events      {http}/api/v1/sessions/{session}/events");
        println!("  trajectory  {http}/api/v1/sessions/{session}/trajectory?format=tum");
        println!("  keyframes   {http}/api/v1/sessions/{session}/keyframes");
        println!("  map         {http}/api/v1/sessions/{session}/map.ply");
        println!("  occupancy   {http}/api/v1/sessions/{session}/map/occupancy.png");
        println!("  API docs    {http}/docs");
        println!(
            "(the demo runs without tokens; `groundstation serve` requires them: \
             groundstation token create --role operator)"
        );
        if !args.exit {
            println!("serving until Ctrl-C");
            serve::shutdown_signal().await;
        }
        server.shutdown().await;
        anyhow::Ok(())
    })
}
