//! `groundstation replay <DIR> --server URL`: be a drone and stream a recorded folder.

pub mod drone;
pub mod source;
pub mod video;

use crate::pipeline::PipelineKind;
use crate::proto::{self, Encoding};
use anyhow::{bail, Context};
use drone::Pacing;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

/// Flags of `replay`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReplayArgs {
    /// A TUM RGB-D folder (rgb.txt, depth.txt) or a keyframe folder (truth_cam_poses.txt).
    #[arg(required_unless_present = "video")]
    pub dir: Option<PathBuf>,
    /// Stream a video file (colour only, seq 1 = first frame) instead of a folder.
    #[arg(long, conflicts_with = "dir")]
    pub video: Option<PathBuf>,
    /// The groundstation gRPC URL.
    #[arg(long, default_value = "http://127.0.0.1:50051")]
    pub server: String,
    /// The drone's token (`groundstation token create --role drone --drone-id ID`).
    #[arg(long, env = "GS_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
    /// A CA certificate (PEM) to trust for an https:// server (e.g. the station's self-signed one).
    #[arg(long, env = "GS_TLS_CA")]
    pub tls_ca: Option<PathBuf>,
    /// This drone's TLS certificate (PEM), for a server that wants client certificates.
    #[arg(long, requires = "tls_client_key")]
    pub tls_client_cert: Option<PathBuf>,
    /// This drone's TLS key (PEM).
    #[arg(long, requires = "tls_client_cert")]
    pub tls_client_key: Option<PathBuf>,
    /// Send as fast as the server acks.
    #[arg(long, conflicts_with = "fps")]
    pub fast: bool,
    /// Send at this rate (the keyframe layout has no rate of its own; default 30).
    #[arg(long)]
    pub fps: Option<f64>,
    /// fx,fy,cx,cy (default: the data set's, else the Kinect defaults 525,525,319.5,239.5).
    #[arg(long)]
    pub intrinsics: Option<String>,
    /// Depth units per metre (default: the data set's, TUM 5000).
    #[arg(long)]
    pub depth_scale: Option<f32>,
    /// Comma list of mtdt2d, mtdt3d, slam (default: every pipeline the frames allow).
    #[arg(long)]
    pub pipelines: Option<String>,
    /// The drone id to open the session with.
    #[arg(long, default_value = "replay")]
    pub drone_id: String,
    /// Resume this session instead of opening a new one.
    #[arg(long)]
    pub resume: Option<String>,
    /// Ask the server to store every frame's images.
    #[arg(long)]
    pub store_frames: bool,
    /// The session's built-in 2D detector: auto (the server's default: motion_hog while the
    /// camera is still, learned while it moves), motion_hog, classical, upper_body or learned.
    #[arg(long, value_parser = ["motion_hog", "classical", "upper_body", "learned", "auto"])]
    pub detector_2d: Option<String>,
    /// Leave the session open at the end (another replay may resume it).
    #[arg(long)]
    pub no_close: bool,
    /// Every pipeline processes every frame: each ack waits until the stages took the frame
    /// (the default with `--fast`, an evaluation replay). Without it, as a live camera, the
    /// frames are stored at the sender's rate and each pipeline skips what it cannot keep up
    /// with (the default with `--fps` or the recorded rate).
    #[arg(long, conflicts_with = "live")]
    pub every_frame: bool,
    /// The drone's GNSS accuracy (horizontal standard deviation of its fixes, metres) when the
    /// frames carry gps; the server's default is 1.5 (a consumer receiver).
    #[arg(long)]
    pub gps_sigma_m: Option<f64>,
    /// The drone's MAVLink system id: a server listening for MAVLink telemetry positions the
    /// frames from that autopilot.
    #[arg(long)]
    pub mavlink_system_id: Option<u32>,
    /// The camera's fixed pitch under the gimbal, degrees (-90 straight down): with MAVLink
    /// telemetry the server takes the camera's attitude from the vehicle's heading at it.
    #[arg(long, allow_hyphen_values = true)]
    pub camera_pitch_deg: Option<f64>,
    /// Behave as a live camera even with `--fast` (see `--every-frame`).
    #[arg(long)]
    pub live: bool,
}

/// Frame rate of the keyframe layout when neither --fast nor --fps is given.
const DEFAULT_FPS: f64 = 30.0;

impl ReplayArgs {
    /// The server and token to fly to.
    pub fn target(&self) -> drone::Target {
        drone::Target::new(&self.server, self.token.as_deref()).with_tls(drone::ClientTls {
            ca: self.tls_ca.clone(),
            identity: self
                .tls_client_cert
                .clone()
                .zip(self.tls_client_key.clone()),
        })
    }
}

/// The shared data folder: env GS_SHARED_DATA, else ../shared/data from the repository.
pub fn shared_data() -> PathBuf {
    std::env::var_os("GS_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data"))
}

/// Parses "fx,fy,cx,cy".
pub fn parse_intrinsics(s: &str) -> anyhow::Result<[f64; 4]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--intrinsics {s:?}: expected fx,fy,cx,cy"))?;
    match v.as_slice() {
        [fx, fy, cx, cy] => Ok([*fx, *fy, *cx, *cy]),
        _ => bail!("--intrinsics {s:?}: expected 4 numbers fx,fy,cx,cy"),
    }
}

fn encoding_of(p: &Path) -> Encoding {
    match p
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("png") => Encoding::Png,
        _ => Encoding::Jpeg,
    }
}

fn read_image(p: &Path, w: u32, h: u32) -> anyhow::Result<proto::Image> {
    Ok(proto::Image {
        encoding: encoding_of(p) as i32,
        width: w,
        height: h,
        data: std::fs::read(p).with_context(|| format!("reading {}", p.display()))?,
    })
}

/// The OpenSession request of a replay: the camera, rate and scale the source gives, the
/// pipelines asked for (or `default_pipelines`), resume and blob storage from the flags.
fn open_request(
    args: &ReplayArgs,
    [fx, fy, cx, cy]: [f64; 4],
    (width, height): (u32, u32),
    depth_scale: f32,
    frame_rate: f64,
    default_pipelines: Vec<PipelineKind>,
) -> anyhow::Result<proto::OpenSessionRequest> {
    let pipelines = match &args.pipelines {
        Some(s) => PipelineKind::parse_list(s).map_err(anyhow::Error::msg)?,
        None => default_pipelines,
    };
    Ok(proto::OpenSessionRequest {
        drone_id: args.drone_id.clone(),
        intrinsics: Some(proto::CameraIntrinsics {
            fx,
            fy,
            cx,
            cy,
            width,
            height,
            distortion: vec![],
        }),
        depth_scale,
        frame_rate: frame_rate as f32,
        pipelines: pipelines.iter().map(|p| p.to_proto() as i32).collect(),
        resume_session_id: args.resume.clone(),
        store_frames: args.store_frames.then_some(true),
        detector_2d: detector_2d_proto(args.detector_2d.as_deref()) as i32,
        wait_for_perception: Some(args.every_frame || (args.fast && !args.live)),
        gps_sigma_m: args.gps_sigma_m,
        mavlink_system_id: args.mavlink_system_id,
        camera_pitch_deg: args.camera_pitch_deg,
    })
}

/// The proto choice of a `--detector-2d` name (its proto name, upper-cased and prefixed).
pub fn detector_2d_proto(name: Option<&str>) -> proto::PersonDetector {
    name.and_then(|n| {
        proto::PersonDetector::from_str_name(&format!("PERSON_DETECTOR_{}", n.to_uppercase()))
    })
    .unwrap_or(proto::PersonDetector::Unspecified)
}

/// Runs `replay`.
pub fn run(args: ReplayArgs) -> anyhow::Result<()> {
    if let Some(v) = &args.video {
        return video::run(&args, v);
    }
    let dir = args.dir.clone().context("a folder or --video is needed")?;
    let src = source::open(&dir)?;
    let frames = src.frames().to_vec();
    let Some(first) = frames.first() else {
        bail!("{} has no frames", dir.display())
    };
    let (w, h) = image::image_dimensions(&first.color)
        .with_context(|| format!("reading {}", first.color.display()))?;
    let kinect = gs_core::Intrinsics::kinect();
    let [fx, fy, cx, cy] = match &args.intrinsics {
        Some(s) => parse_intrinsics(s)?,
        None => src
            .intrinsics()
            .unwrap_or([kinect.fx, kinect.fy, kinect.cx, kinect.cy]),
    };
    let depth_scale = args
        .depth_scale
        .or(src.depth_scale())
        .unwrap_or(source::TUM_DEPTH_SCALE);
    let frame_rate = args
        .fps
        .unwrap_or(if src.has_rate() { 0.0 } else { DEFAULT_FPS });
    let open = open_request(
        &args,
        [fx, fy, cx, cy],
        (w, h),
        depth_scale,
        frame_rate,
        Vec::new(),
    )?;
    let pacing = if args.fast {
        Pacing::Fast
    } else if let Some(f) = args.fps {
        Pacing::Fps(f)
    } else if src.has_rate() {
        Pacing::Recorded
    } else {
        Pacing::Fps(DEFAULT_FPS)
    };
    let pb = ProgressBar::new(frames.len() as u64);
    pb.set_style(
        ProgressStyle::with_template("{spinner} {bar:40} {pos}/{len} frames {per_sec} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let make = |i: u64| -> anyhow::Result<proto::Frame> {
        let f = frames.get(i as usize).context("frame index out of range")?;
        Ok(proto::Frame {
            timestamp_ns: f.timestamp_ns,
            color: Some(read_image(&f.color, w, h)?),
            depth: f
                .depth
                .as_deref()
                .map(|d| read_image(d, w, h))
                .transpose()?,
            ..Default::default()
        })
    };
    let rt = tokio::runtime::Runtime::new()?;
    rt.block_on(async {
        let (session, tally) =
            drone::fly(&args.target(), open, frames.len() as u64, make, pacing, &pb).await?;
        pb.finish_and_clear();
        println!("session {session}");
        println!(
            "acks: stored {} duplicate {} dropped {} rejected {} (reconnects {})",
            tally.stored, tally.duplicate, tally.dropped, tally.rejected, tally.reconnects
        );
        for r in &tally.reasons {
            println!("  rejected {r}");
        }
        if !args.no_close {
            let c = drone::close(&args.target(), &session).await?;
            println!(
                "session counts: received {} stored {} duplicate {} dropped {} rejected {}",
                c.frames_received,
                c.frames_stored,
                c.frames_duplicate,
                c.frames_dropped,
                c.frames_rejected
            );
        }
        anyhow::Ok(())
    })
}
