//! The service configuration: one struct with defaults, overridden by a TOML file, then by
//! `GS_*` environment variables, then by command-line flags (in that order).

use serde::Deserialize;
use std::path::Path;

/// Default gRPC listen address.
pub const DEFAULT_GRPC_ADDR: &str = "0.0.0.0:50051";
/// Default HTTP listen address.
pub const DEFAULT_HTTP_ADDR: &str = "0.0.0.0:8080";
/// Default [`IngestConfig::max_drone_boxes`]: far above the people in one view.
pub const DEFAULT_MAX_DRONE_BOXES: usize = 1000;
/// Default database: the embedded SQLite file next to the working directory.
pub const DEFAULT_DATABASE_URL: &str = "sqlite://./groundstation.db";

/// Everything `serve` needs.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// gRPC listen address (drones).
    pub grpc_addr: String,
    /// HTTP listen address (REST, dashboard, metrics).
    pub http_addr: String,
    /// `sqlite://...` or `postgres://...`.
    pub database_url: String,
    /// Ingest limits and session defaults.
    pub ingest: IngestConfig,
    /// Per-session pipeline sizing.
    pub pipeline: PipelineConfig,
    /// The batch job runner (re-optimisation, map rebuilds).
    pub jobs: JobsConfig,
    /// Who may call (tokens and roles).
    pub auth: AuthConfig,
    /// Browser-facing settings of the HTTP API.
    pub http: HttpConfig,
    /// TLS on both listeners.
    pub tls: TlsConfig,
    /// Listen for MAVLink telemetry (GLOBAL_POSITION_INT, ATTITUDE) on this UDP address
    /// (`--mavlink-udp` / `GS_MAVLINK_UDP`, e.g. `0.0.0.0:14550`); none (the default) = off.
    pub mavlink_udp: Option<String>,
}

/// TLS (rustls) on the gRPC and HTTP listeners: both when a certificate and key are given,
/// plaintext refused then.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TlsConfig {
    /// The server's certificate chain, PEM.
    pub cert: Option<std::path::PathBuf>,
    /// Its private key, PEM.
    pub key: Option<std::path::PathBuf>,
    /// CA whose certificates drones must present on gRPC (mutual TLS), PEM.
    pub client_ca: Option<std::path::PathBuf>,
}

/// Tokens and roles.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AuthConfig {
    /// Require a token on every call but health and readiness (on for `serve`; off only with
    /// `--insecure-no-auth` / `GS_INSECURE_NO_AUTH=true`, for local use).
    pub enabled: bool,
    /// Serve /metrics without a token (for a Prometheus that cannot send one).
    pub public_metrics: bool,
    /// Serve /docs and the OpenAPI spec without a token (they describe the API, not the data).
    pub public_docs: bool,
    /// How often a running server re-reads the revoked tokens, milliseconds.
    pub revocation_poll_ms: u64,
}

impl Default for AuthConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            public_metrics: false,
            public_docs: true,
            // "Takes effect within a second" with room for the poll's own query.
            revocation_poll_ms: 500,
        }
    }
}

/// Browser-facing settings of the HTTP API.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HttpConfig {
    /// Origins (`https://host:port`) other than the dashboard's own that may call the API from
    /// a browser; empty (the default) = no cross-origin calls, the dashboard is same-origin.
    pub cors_origins: Vec<String>,
    /// A tile server for the SAR map (`https://tiles.example/{z}/{x}/{y}.png`, often a local
    /// one: offline tiles are common in the field); none (the default) = a local metric grid.
    pub map_tiles: Option<String>,
    /// The tiles' attribution shown on the map.
    pub map_attribution: Option<String>,
}

/// The bounded runner of batch jobs.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JobsConfig {
    /// Jobs running at once; the others wait as `queued`.
    pub concurrency: usize,
    /// How long shutdown waits for running and queued jobs, milliseconds; those still
    /// unfinished then are marked failed with the reason.
    pub shutdown_grace_ms: u64,
}

impl Default for JobsConfig {
    fn default() -> Self {
        Self {
            // A job is CPU work (a pose-graph solve, a map build) beside live sessions on a
            // small ground station: one at a time leaves the cores to the drones.
            concurrency: 1,
            shutdown_grace_ms: 10_000,
        }
    }
}

/// Limits checked on every frame and defaults for new sessions.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IngestConfig {
    /// Largest accepted image, pixels (width * height), colour and depth alike.
    pub max_pixels: u64,
    /// Largest accepted frame, bytes of colour + depth data.
    pub max_frame_bytes: u64,
    /// Depth units per metre when a session does not say (0 in OpenSession): the TUM RGB-D
    /// convention, which is what recorded Kinect data in the field mostly uses.
    pub default_depth_scale: f32,
    /// Store colour/depth blobs of every frame when OpenSession does not say.
    pub store_frames: bool,
    /// Most drone-supplied boxes (`Frame.detections`) in one frame; a frame with more is
    /// refused (the tracker's assignment grows with the square of the boxes).
    pub max_drone_boxes: usize,
    /// Sessions with a running pipeline (threads, queues) at once; beyond it OpenSession and a
    /// stream into a dormant session get RESOURCE_EXHAUSTED.
    pub max_open_sessions: usize,
    /// Concurrent gRPC streams (calls) on one HTTP/2 connection.
    pub max_streams_per_connection: u32,
    /// A session whose pipeline took no frame for this long is closed and its threads freed,
    /// seconds; 0 = never.
    pub session_idle_timeout_s: u64,
}

/// Bytes of a raw RGB8 plus a raw u16 depth pixel: the largest legitimate frame per pixel.
const RAW_RGBD_BYTES_PER_PIXEL: u64 = 3 + 2;
/// Extra room on the largest legitimate frame for encodings that come out bigger than raw
/// (a PNG of noise), as a fraction of it: 1/8.
const MESSAGE_MARGIN_DIVISOR: u64 = 8;
/// Room for a frame message's non-image fields (hints, boxes), bytes.
const MESSAGE_HEADROOM: u64 = 1 << 20;

impl IngestConfig {
    /// The gRPC decoding limit: the largest legitimate frame (raw colour and depth of
    /// `max_pixels`, but never over `max_frame_bytes`) with a margin, so that a frame a
    /// little over the byte limit still gets its `ACK_REJECTED` with the reason and a huge
    /// message is refused by the transport before it is buffered.
    pub fn max_message_bytes(&self) -> usize {
        let legit = self
            .max_pixels
            .saturating_mul(RAW_RGBD_BYTES_PER_PIXEL)
            .min(self.max_frame_bytes);
        let bytes = legit
            .saturating_add(legit / MESSAGE_MARGIN_DIVISOR)
            .saturating_add(MESSAGE_HEADROOM);
        usize::try_from(bytes).unwrap_or(usize::MAX)
    }
}

/// Sizing of the per-session queue and the store writer.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PipelineConfig {
    /// Frames waiting to be decoded and stored; beyond this (the store itself overloaded) the
    /// oldest queued frame is dropped. Perception never holds this queue up.
    pub queue_len: usize,
    /// Frames the SLAM stage's input holds: SLAM takes every frame while it keeps up; when
    /// this many wait, every second one is skipped (small gaps, in order). The 2D and 3D
    /// stages hold one (the newest frame wins).
    pub slam_queue_len: usize,
    /// SLAM tracking leaves out the people the drone's boxes and the 2D stage's tracks show
    /// (gs-slam `mask`). Off by default: on the SLAM hold-out scene the learned detector's
    /// boxes made tracking worse (docs/BENCHMARKS.md), although true boxes make it exact.
    pub slam_leave_out_people: bool,
    /// Most frames committed in one transaction.
    pub batch_size: usize,
    /// How long the writer waits to fill a batch once it holds a frame, milliseconds.
    pub batch_latency_ms: u64,
    /// How long a closing session waits for its stages' late results (the SLAM backend's last
    /// keyframes), milliseconds; what is still in flight after it is logged and lost.
    pub finish_wait_ms: u64,
    /// Nice level of the 2D and 3D stages' threads (Linux): they take the newest frame and
    /// may skip, while SLAM tracking wants every frame; under contention they yield to it.
    /// (SLAM's backend runs at gs-slam's `threading.backend_nice`, the same level by default:
    /// with the 3D stage at 0 the backend starved, the frontend waited on its full keyframe
    /// queue and two drones' SLAM fell from 99 % to 38-55 % of their frames.)
    pub detector_nice: i32,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            grpc_addr: DEFAULT_GRPC_ADDR.into(),
            http_addr: DEFAULT_HTTP_ADDR.into(),
            database_url: DEFAULT_DATABASE_URL.into(),
            ingest: IngestConfig::default(),
            pipeline: PipelineConfig::default(),
            jobs: JobsConfig::default(),
            auth: AuthConfig::default(),
            http: HttpConfig::default(),
            tls: TlsConfig::default(),
            mavlink_udp: None,
        }
    }
}

impl Default for IngestConfig {
    fn default() -> Self {
        Self {
            // 4K UHD: far above Kinect-class VGA, small enough to refuse absurd frames.
            max_pixels: 3840 * 2160,
            max_frame_bytes: 32 * 1024 * 1024,
            default_depth_scale: 5000.0,
            store_frames: false,
            max_drone_boxes: DEFAULT_MAX_DRONE_BOXES,
            // Each live session holds an ingest thread and a thread per stage: a few dozen
            // drones are far beyond one ground station's search; hundreds of idle sessions
            // (a misbehaving client) would exhaust it.
            max_open_sessions: 64,
            // A drone needs one stream at a time (two while it reconnects).
            max_streams_per_connection: 16,
            // Ten minutes without a frame: the drone has landed or is gone.
            session_idle_timeout_s: 600,
        }
    }
}

impl Default for PipelineConfig {
    fn default() -> Self {
        Self {
            // About one second of a 30 Hz camera.
            queue_len: 32,
            // A quarter second at 30 Hz: a keyframe's encoding or a backend catch-up passes
            // without a skip, a stage that is really slower than the camera jumps ahead.
            slam_queue_len: 8,
            slam_leave_out_people: false,
            batch_size: 32,
            batch_latency_ms: 2,
            // Several pose-graph optimisations of a release build; a drain never hangs longer.
            // The cabinet replayed as fast as acks come (every frame a keyframe) leaves the
            // backend ~6 s behind at close: 5 s lost 3 of 56 keyframes and the ATE went from
            // 0.022 to 0.086 m. A landed drone can wait for its map.
            finish_wait_ms: 30_000,
            // CFS gives nice 5 about a third of nice 0's share.
            detector_nice: 5,
        }
    }
}

/// A configuration problem, with the setting that caused it.
#[derive(Debug, thiserror::Error)]
#[error("config: {0}")]
pub struct ConfigError(pub String);

impl Config {
    /// Defaults, then the TOML file (if any), then the process environment.
    pub fn load(file: Option<&Path>) -> Result<Self, ConfigError> {
        let mut c = match file {
            Some(p) => Self::from_toml(
                &std::fs::read_to_string(p)
                    .map_err(|e| ConfigError(format!("cannot read {}: {e}", p.display())))?,
            )?,
            None => Self::default(),
        };
        c.apply_env(|k| std::env::var(k).ok())?;
        Ok(c)
    }

    /// Parses a TOML document; missing keys keep their defaults.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        toml::from_str(text).map_err(|e| ConfigError(e.to_string()))
    }

    /// Applies `GS_*` variables read through `get` (injectable for tests).
    pub fn apply_env(&mut self, get: impl Fn(&str) -> Option<String>) -> Result<(), ConfigError> {
        if let Some(v) = get("GS_GRPC_ADDR") {
            self.grpc_addr = v;
        }
        if let Some(v) = get("GS_HTTP_ADDR") {
            self.http_addr = v;
        }
        if let Some(v) = get("GS_DATABASE_URL") {
            self.database_url = v;
        }
        parse_env(&get, "GS_MAX_PIXELS", &mut self.ingest.max_pixels)?;
        parse_env(&get, "GS_MAX_FRAME_BYTES", &mut self.ingest.max_frame_bytes)?;
        parse_env(
            &get,
            "GS_DEFAULT_DEPTH_SCALE",
            &mut self.ingest.default_depth_scale,
        )?;
        parse_env(&get, "GS_STORE_FRAMES", &mut self.ingest.store_frames)?;
        parse_env(&get, "GS_MAX_DRONE_BOXES", &mut self.ingest.max_drone_boxes)?;
        parse_env(
            &get,
            "GS_MAX_OPEN_SESSIONS",
            &mut self.ingest.max_open_sessions,
        )?;
        parse_env(
            &get,
            "GS_MAX_STREAMS_PER_CONNECTION",
            &mut self.ingest.max_streams_per_connection,
        )?;
        parse_env(
            &get,
            "GS_SESSION_IDLE_TIMEOUT_S",
            &mut self.ingest.session_idle_timeout_s,
        )?;
        parse_env(&get, "GS_QUEUE_LEN", &mut self.pipeline.queue_len)?;
        parse_env(&get, "GS_BATCH_SIZE", &mut self.pipeline.batch_size)?;
        parse_env(
            &get,
            "GS_BATCH_LATENCY_MS",
            &mut self.pipeline.batch_latency_ms,
        )?;
        parse_env(&get, "GS_FINISH_WAIT_MS", &mut self.pipeline.finish_wait_ms)?;
        parse_env(&get, "GS_SLAM_QUEUE_LEN", &mut self.pipeline.slam_queue_len)?;
        parse_env(&get, "GS_DETECTOR_NICE", &mut self.pipeline.detector_nice)?;
        parse_env(
            &get,
            "GS_SLAM_LEAVE_OUT_PEOPLE",
            &mut self.pipeline.slam_leave_out_people,
        )?;
        parse_env(&get, "GS_JOB_CONCURRENCY", &mut self.jobs.concurrency)?;
        let mut insecure = !self.auth.enabled;
        parse_env(&get, "GS_INSECURE_NO_AUTH", &mut insecure)?;
        self.auth.enabled = !insecure;
        parse_env(&get, "GS_PUBLIC_METRICS", &mut self.auth.public_metrics)?;
        for (key, slot) in [
            ("GS_TLS_CERT", &mut self.tls.cert),
            ("GS_TLS_KEY", &mut self.tls.key),
            ("GS_TLS_CLIENT_CA", &mut self.tls.client_ca),
        ] {
            if let Some(v) = get(key).filter(|v| !v.is_empty()) {
                *slot = Some(v.into());
            }
        }
        if let Some(v) = get("GS_MAVLINK_UDP").filter(|v| !v.trim().is_empty()) {
            self.mavlink_udp = Some(v.trim().to_owned());
        }
        if let Some(v) = get("GS_MAP_TILES").filter(|v| !v.trim().is_empty()) {
            self.http.map_tiles = Some(v.trim().to_owned());
        }
        if let Some(v) = get("GS_CORS_ORIGINS") {
            self.http.cors_origins = v
                .split(',')
                .map(str::trim)
                .filter(|o| !o.is_empty())
                .map(str::to_string)
                .collect();
        }
        self.validate()
    }

    /// Refuses values the service cannot run with.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.pipeline.queue_len == 0
            || self.pipeline.batch_size == 0
            || self.pipeline.slam_queue_len == 0
            || self.jobs.concurrency == 0
            || self.ingest.max_open_sessions == 0
            || self.ingest.max_streams_per_connection == 0
        {
            return Err(ConfigError(
                "queue_len, batch_size, slam_queue_len, jobs.concurrency, max_open_sessions and \
                 max_streams_per_connection must be at least 1"
                    .into(),
            ));
        }
        let t = &self.tls;
        if t.cert.is_some() != t.key.is_some() {
            return Err(ConfigError(
                "tls: give both the certificate and the key (--tls-cert, --tls-key)".into(),
            ));
        }
        if t.client_ca.is_some() && t.cert.is_none() {
            return Err(ConfigError(
                "tls: --tls-client-ca needs --tls-cert and --tls-key".into(),
            ));
        }
        for o in &self.http.cors_origins {
            if !(o.starts_with("http://") || o.starts_with("https://")) || o.ends_with('/') {
                return Err(ConfigError(format!(
                    "cors_origins: {o:?} is not an origin like https://host:port"
                )));
            }
        }
        let s = self.ingest.default_depth_scale;
        if !(s.is_finite() && s > 0.0) {
            return Err(ConfigError(format!(
                "default_depth_scale must be positive, got {s}"
            )));
        }
        Ok(())
    }
}

fn parse_env<T: std::str::FromStr>(
    get: &impl Fn(&str) -> Option<String>,
    key: &str,
    slot: &mut T,
) -> Result<(), ConfigError>
where
    T::Err: std::fmt::Display,
{
    if let Some(v) = get(key) {
        *slot = v
            .trim()
            .parse()
            .map_err(|e| ConfigError(format!("{key}={v:?}: {e}")))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_overrides_defaults_and_env_overrides_file() {
        let mut c = Config::from_toml(
            "grpc_addr = \"127.0.0.1:1\"\n[pipeline]\nqueue_len = 4\n[ingest]\nstore_frames = true\n",
        )
        .expect("toml");
        assert_eq!(c.grpc_addr, "127.0.0.1:1");
        assert_eq!(c.pipeline.queue_len, 4);
        assert!(c.ingest.store_frames);
        assert_eq!(c.http_addr, DEFAULT_HTTP_ADDR);
        c.apply_env(|k| match k {
            "GS_GRPC_ADDR" => Some("127.0.0.1:2".into()),
            "GS_QUEUE_LEN" => Some("9".into()),
            "GS_FINISH_WAIT_MS" => Some("60000".into()),
            _ => None,
        })
        .expect("env");
        assert_eq!(c.grpc_addr, "127.0.0.1:2");
        assert_eq!(c.pipeline.queue_len, 9);
        assert_eq!(c.pipeline.finish_wait_ms, 60000);
        assert_eq!(c.pipeline.batch_size, PipelineConfig::default().batch_size);
    }

    #[test]
    fn bad_values_are_refused_with_the_setting_named() {
        let mut c = Config::default();
        let e = c
            .apply_env(|k| (k == "GS_QUEUE_LEN").then(|| "lots".into()))
            .unwrap_err();
        assert!(e.to_string().contains("GS_QUEUE_LEN"), "{e}");
        let e = Config::default()
            .apply_env(|k| (k == "GS_FINISH_WAIT_MS").then(|| "-1".into()))
            .unwrap_err();
        assert!(e.to_string().contains("GS_FINISH_WAIT_MS"), "{e}");
        assert!(Config::from_toml("nonsense_key = 1").is_err());
        let mut c = Config::default();
        assert!(c
            .apply_env(|k| (k == "GS_QUEUE_LEN").then(|| "0".into()))
            .is_err());
    }

    #[test]
    fn the_grpc_message_limit_follows_the_largest_legitimate_frame() {
        let raw_vga = IngestConfig {
            max_pixels: 640 * 480,
            ..IngestConfig::default()
        };
        // Raw RGB8 + u16 depth of VGA is 1.5 MB: an eighth more and 1 MiB of headroom.
        let legit = 640 * 480 * 5;
        assert_eq!(raw_vga.max_message_bytes(), legit + legit / 8 + (1 << 20));
        // The byte limit caps it: the defaults' 4K raw would be over 32 MiB anyway.
        let d = IngestConfig::default();
        let cap = 32 * 1024 * 1024;
        assert_eq!(d.max_message_bytes(), cap + cap / 8 + (1 << 20));
        assert!(d.max_message_bytes() < 65 * 1024 * 1024);
        let huge = IngestConfig {
            max_pixels: u64::MAX,
            max_frame_bytes: u64::MAX,
            ..IngestConfig::default()
        };
        assert_eq!(huge.max_message_bytes(), usize::MAX);
    }

    #[test]
    fn auth_is_on_unless_turned_off_and_cors_takes_origins_only() {
        let mut c = Config::default();
        assert!(c.auth.enabled);
        c.apply_env(|k| match k {
            "GS_INSECURE_NO_AUTH" => Some("true".into()),
            "GS_CORS_ORIGINS" => Some("https://a.example:8443, http://b".into()),
            _ => None,
        })
        .expect("env");
        assert!(!c.auth.enabled);
        assert_eq!(c.http.cors_origins, ["https://a.example:8443", "http://b"]);
        assert!(Config::default()
            .apply_env(|k| (k == "GS_CORS_ORIGINS").then(|| "*".into()))
            .is_err());
    }

    #[test]
    fn the_drone_box_limit_comes_from_the_environment() {
        let mut c = Config::default();
        assert_eq!(c.ingest.max_drone_boxes, DEFAULT_MAX_DRONE_BOXES);
        c.apply_env(|k| (k == "GS_MAX_DRONE_BOXES").then(|| "12".into()))
            .expect("env");
        assert_eq!(c.ingest.max_drone_boxes, 12);
    }

    #[test]
    fn slam_leaves_out_people_only_when_asked() {
        let mut c = Config::default();
        assert!(!c.pipeline.slam_leave_out_people);
        c.apply_env(|k| (k == "GS_SLAM_LEAVE_OUT_PEOPLE").then(|| "true".into()))
            .expect("env");
        assert!(c.pipeline.slam_leave_out_people);
        let f: Config = toml::from_str("[pipeline]\nslam_leave_out_people = true\n").expect("toml");
        assert!(f.pipeline.slam_leave_out_people);
    }
}
