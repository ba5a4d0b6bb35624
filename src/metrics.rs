//! Prometheus metrics of the service, served as text at GET /metrics.
//!
//! The drone side calls the small functions here (`frame_status`, `queue_depth`,
//! `stage_latency`, `commit_latency`, `slam_backlog`, ...); they never fail, so instrumentation cannot break
//! ingest.

use prometheus::{
    Encoder, HistogramOpts, HistogramVec, IntCounterVec, IntGaugeVec, Opts, Registry, TextEncoder,
};
use std::sync::LazyLock;

/// Histogram buckets for stage and commit latencies, seconds (0.5 ms to 10 s).
const LATENCY_BUCKETS: &[f64] = &[
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0,
];

/// Metric name: frames by ack status.
pub const FRAMES_TOTAL: &str = "groundstation_frames_total";
/// Metric name: per-session queue depth.
pub const QUEUE_DEPTH: &str = "groundstation_session_queue_depth";
/// Metric name: per-stage latency histogram.
pub const STAGE_LATENCY: &str = "groundstation_stage_latency_seconds";
/// Metric name: store commit latency histogram.
pub const COMMIT_LATENCY: &str = "groundstation_store_commit_seconds";
/// Metric name: open sessions.
pub const SESSIONS_OPEN: &str = "groundstation_sessions_open";
/// Metric name: per-session keyframes handed to the SLAM backend and not yet mapped.
pub const SLAM_BACKLOG: &str = "groundstation_slam_backend_backlog";
/// Metric name: keyframes the SLAM backend never mapped, by reason.
pub const SLAM_KEYFRAMES_LOST: &str = "groundstation_slam_backend_keyframes_lost_total";
/// Metric name: time the SLAM backend spent on one keyframe, by phase.
pub const SLAM_BACKEND_SECONDS: &str = "groundstation_slam_backend_seconds";
/// Metric name: frames a stage skipped because it was still busy with an earlier one.
pub const STAGE_SKIPPED: &str = "groundstation_stage_skipped_total";
/// Metric name: frames whose stage results were lost to a stage error.
pub const STAGE_ERRORS: &str = "groundstation_stage_errors_total";
/// Metric name: stages turned off for a session after a failure (a panic, or no start).
pub const STAGE_FAILURES: &str = "groundstation_stage_failures_total";
/// `SLAM_KEYFRAMES_LOST` reason: the backend worker stopped (an error or a panic).
pub const LOST_BACKEND_STOPPED: &str = "backend_stopped";
/// `SLAM_KEYFRAMES_LOST` reason: the session closed before the backend caught up
/// (`finish_wait_ms`).
pub const LOST_CLOSE_TIMEOUT: &str = "close_timeout";

struct Metrics {
    registry: Registry,
    frames: IntCounterVec,
    queue_depth: IntGaugeVec,
    stage_latency: HistogramVec,
    commit_latency: HistogramVec,
    sessions_open: IntGaugeVec,
    slam_backlog: IntGaugeVec,
    slam_lost: IntCounterVec,
    slam_backend: HistogramVec,
    stage_counts: [IntCounterVec; 3],
}

static METRICS: LazyLock<Metrics> = LazyLock::new(Metrics::new);

impl Metrics {
    fn new() -> Self {
        let registry = Registry::new();
        let frames = IntCounterVec::new(
            Opts::new(
                FRAMES_TOTAL,
                "Frames by ack status (stored, duplicate, dropped, rejected).",
            ),
            &["status"],
        );
        let queue_depth = IntGaugeVec::new(
            Opts::new(QUEUE_DEPTH, "Frames waiting in a session's pipeline queue."),
            &["session"],
        );
        let stage_latency = HistogramVec::new(
            HistogramOpts::new(STAGE_LATENCY, "Time one pipeline stage spent on one frame.")
                .buckets(LATENCY_BUCKETS.to_vec()),
            &["stage"],
        );
        let commit_latency = HistogramVec::new(
            HistogramOpts::new(COMMIT_LATENCY, "Time of one store commit transaction.")
                .buckets(LATENCY_BUCKETS.to_vec()),
            &["backend"],
        );
        let sessions_open =
            IntGaugeVec::new(Opts::new(SESSIONS_OPEN, "Sessions streaming now."), &[]);
        let slam_backlog = IntGaugeVec::new(
            Opts::new(
                SLAM_BACKLOG,
                "Keyframes a session's SLAM stage handed to its backend (loop closure, pose \
                 graph) and the backend has not mapped yet.",
            ),
            &["session"],
        );
        let slam_lost = IntCounterVec::new(
            Opts::new(
                SLAM_KEYFRAMES_LOST,
                "Keyframes the SLAM backend never mapped (backend_stopped, close_timeout).",
            ),
            &["reason"],
        );
        let slam_backend = HistogramVec::new(
            HistogramOpts::new(
                SLAM_BACKEND_SECONDS,
                "Time the SLAM backend spent on one keyframe, by phase (features, odometry, \
                 loop_search, loop_verify, places, optimise).",
            )
            .buckets(LATENCY_BUCKETS.to_vec()),
            &["phase"],
        );
        // The options above are constants: a failure here is a programming error caught by tests.
        let (frames, queue_depth, stage_latency, commit_latency, sessions_open) = match (
            frames,
            queue_depth,
            stage_latency,
            commit_latency,
            sessions_open,
        ) {
            (Ok(a), Ok(b), Ok(c), Ok(d), Ok(e)) => (a, b, c, d, e),
            _ => unreachable!("metric options are valid constants"),
        };
        let (slam_backlog, slam_lost, slam_backend) = match (slam_backlog, slam_lost, slam_backend)
        {
            (Ok(a), Ok(b), Ok(c)) => (a, b, c),
            _ => unreachable!("metric options are valid constants"),
        };
        let stage_counts = [
            (STAGE_SKIPPED, "Frames a stage skipped because it was still busy with an earlier one (the newest frame wins; SLAM skips every second waiting frame when its input is full)."),
            (STAGE_ERRORS, "Frames whose stage results were lost to an error of that stage (the frame is stored)."),
            (STAGE_FAILURES, "Stages turned off for a session after a panic or a failed start (the session goes on)."),
        ]
        .map(|(name, help)| {
            IntCounterVec::new(Opts::new(name, help), &["stage"])
                .unwrap_or_else(|_| unreachable!("metric options are valid constants"))
        });
        // Shown as 0 from the start, so an alert on its rate needs no first loss.
        for c in &stage_counts {
            for k in crate::pipeline::PipelineKind::ALL {
                c.with_label_values(&[k.as_str()]).inc_by(0);
            }
        }
        for reason in [LOST_BACKEND_STOPPED, LOST_CLOSE_TIMEOUT] {
            slam_lost.with_label_values(&[reason]).inc_by(0);
        }
        for c in [
            Box::new(frames.clone()) as Box<dyn prometheus::core::Collector>,
            Box::new(queue_depth.clone()),
            Box::new(stage_latency.clone()),
            Box::new(commit_latency.clone()),
            Box::new(sessions_open.clone()),
            Box::new(slam_backlog.clone()),
            Box::new(slam_lost.clone()),
            Box::new(slam_backend.clone()),
            Box::new(stage_counts[0].clone()),
            Box::new(stage_counts[1].clone()),
            Box::new(stage_counts[2].clone()),
        ] {
            if let Err(e) = registry.register(c) {
                tracing::error!(error = %e, "registering a metric failed");
            }
        }
        Self {
            registry,
            frames,
            queue_depth,
            stage_latency,
            commit_latency,
            sessions_open,
            slam_backlog,
            slam_lost,
            slam_backend,
            stage_counts,
        }
    }
}

/// Counts one frame by its ack status ("stored", "duplicate", "dropped", "rejected").
pub fn frame_status(status: &str) {
    METRICS.frames.with_label_values(&[status]).inc();
}

/// Counts `n` frames with the same ack status.
pub fn frames_status(status: &str, n: u64) {
    METRICS.frames.with_label_values(&[status]).inc_by(n);
}

/// Sets the queue depth of a session.
pub fn queue_depth(session: &str, n: usize) {
    let n = i64::try_from(n).unwrap_or(i64::MAX);
    METRICS.queue_depth.with_label_values(&[session]).set(n);
}

/// Forgets a session's queue gauge (when it ends), so finished sessions do not pile up.
pub fn forget_session(session: &str) {
    // An absent label set is not an error worth reporting.
    let _ = METRICS.queue_depth.remove_label_values(&[session]);
    let _ = METRICS.slam_backlog.remove_label_values(&[session]);
}

/// Sets how many keyframes wait for a session's SLAM backend.
pub fn slam_backlog(session: &str, n: u64) {
    let n = i64::try_from(n).unwrap_or(i64::MAX);
    METRICS.slam_backlog.with_label_values(&[session]).set(n);
}

/// Counts `n` keyframes the SLAM backend never mapped, for `reason` (a `LOST_*` constant).
pub fn slam_keyframes_lost(reason: &str, n: u64) {
    METRICS.slam_lost.with_label_values(&[reason]).inc_by(n);
}

/// Records where the SLAM backend's time on one keyframe went.
pub fn slam_backend_timing(t: &gs_slam::backend::BackendTiming) {
    for (phase, secs) in [
        ("features", t.features),
        ("odometry", t.odometry),
        ("loop_search", t.loop_search),
        ("loop_verify", t.loop_verify),
        ("places", t.places),
        ("optimise", t.optimise),
    ] {
        METRICS
            .slam_backend
            .with_label_values(&[phase])
            .observe(secs);
    }
}

/// Records the time a stage ("decode", "mtdt2d", "mtdt3d", "slam", ...) took on one frame.
pub fn stage_latency(stage: &str, secs: f64) {
    METRICS
        .stage_latency
        .with_label_values(&[stage])
        .observe(secs);
}

/// Counts `n` frames `stage` skipped.
pub fn stage_skipped(stage: &str, n: u64) {
    METRICS.stage_counts[0]
        .with_label_values(&[stage])
        .inc_by(n);
}

/// Counts one frame whose `stage` results were lost to an error.
pub fn stage_error(stage: &str) {
    METRICS.stage_counts[1].with_label_values(&[stage]).inc();
}

/// Counts one stage turned off for a session.
pub fn stage_failed(stage: &str) {
    METRICS.stage_counts[2].with_label_values(&[stage]).inc();
}

/// Records the time of one store commit on `backend` ("sqlite" or "postgres").
pub fn commit_latency(backend: &str, secs: f64) {
    METRICS
        .commit_latency
        .with_label_values(&[backend])
        .observe(secs);
}

/// Sets how many sessions are streaming now.
pub fn sessions_open(n: usize) {
    let n = i64::try_from(n).unwrap_or(i64::MAX);
    METRICS
        .sessions_open
        .with_label_values(&[] as &[&str])
        .set(n);
}

/// The Prometheus text exposition of every metric.
pub fn render() -> String {
    let families = METRICS.registry.gather();
    let mut buf = Vec::new();
    if let Err(e) = TextEncoder::new().encode(&families, &mut buf) {
        tracing::error!(error = %e, "encoding metrics failed");
    }
    String::from_utf8(buf).unwrap_or_default()
}

/// The content type of `render`'s text.
pub const CONTENT_TYPE: &str = "text/plain; version=0.0.4; charset=utf-8";
