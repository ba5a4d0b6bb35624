//! The session's worker thread: decode, run the stages, hand the record to the writer; once the
//! queue is closed and drained, the stages' finish hooks, whose late outputs go to the writer
//! last.

use super::writer::{Late, Processed, ToWriter};
use super::{ack, Job, Shared};
use crate::ingest::decode::decode_frame;
use crate::pipeline::stage::{Stage, StageContext};
use crate::pipeline::stages::build_stages;
use crate::proto::AckStatus;
use crate::store::FrameRecord;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// Starts the thread; it ends when the queue is closed and drained.
pub(super) fn spawn(
    shared: Arc<Shared>,
    queue: Arc<super::DropOldestQueue<Job>>,
    tx: mpsc::Sender<ToWriter>,
    stages: Option<Vec<Box<dyn Stage>>>,
    finish_wait: Duration,
) -> crate::Result<std::thread::JoinHandle<()>> {
    let name = format!("gs-session-{}", short(&shared.info.id));
    std::thread::Builder::new()
        .name(name)
        .spawn(move || {
            let mut stages = run(&shared, &queue, &tx, stages);
            finish(&shared, &tx, &mut stages, finish_wait);
        })
        .map_err(crate::Error::Io)
}

fn short(id: &str) -> &str {
    id.get(..8).unwrap_or(id)
}

/// Processes frames until the queue is closed and drained; returns the stages for `finish`.
fn run(
    shared: &Arc<Shared>,
    queue: &super::DropOldestQueue<Job>,
    tx: &mpsc::Sender<ToWriter>,
    given: Option<Vec<Box<dyn Stage>>>,
) -> Vec<Box<dyn Stage>> {
    let built = given.map(Ok).unwrap_or_else(|| build_stages(&shared.info));
    let mut stages = built.unwrap_or_else(|e| {
        tracing::error!(session = %shared.info.id, "building stages: {e}; frames are stored without perception");
        Vec::new()
    });
    while let Some(job) = queue.pop() {
        crate::metrics::queue_depth(&shared.info.id, queue.len());
        let seq = job.frame.seq;
        let t = std::time::Instant::now();
        let decoded = decode_frame(&job.frame, &shared.spec, &shared.limits);
        crate::metrics::stage_latency("decode", t.elapsed().as_secs_f64());
        let decoded = match decoded {
            Ok(d) => d,
            Err(reason) => {
                shared.resolve(seq, ack(seq, AckStatus::AckRejected, reason));
                continue;
            }
        };
        let mut ctx = StageContext::new(Arc::clone(&shared.info));
        ctx.external = crate::pipeline::stages::mtdt2d::external_detections(&job.frame.detections);
        let has_depth = decoded.frame.depth.is_some();
        for stage in stages.iter_mut() {
            if stage.needs_depth() && !has_depth {
                continue;
            }
            let t = std::time::Instant::now();
            if let Err(e) = stage.process(&decoded.frame, &mut ctx) {
                tracing::warn!(session = %shared.info.id, seq, "{e}");
            }
            crate::metrics::stage_latency(stage.name(), t.elapsed().as_secs_f64());
        }
        let record = FrameRecord {
            session_id: shared.info.id.clone(),
            seq,
            timestamp_ns: decoded.frame.timestamp_ns,
            received_at: job.received_at,
            width: decoded.frame.color.width,
            height: decoded.frame.color.height,
            has_depth,
            color: decoded.color_blob,
            depth: decoded.depth_blob,
            outputs: ctx.outputs,
        };
        if tx
            .blocking_send(ToWriter::Frame(Box::new(Processed {
                record,
                live: ctx.live,
                events: ctx.events,
            })))
            .is_err()
        {
            shared.resolve(
                seq,
                ack(seq, AckStatus::AckDropped, "the store writer stopped"),
            );
        }
    }
    stages
}

/// Runs every stage's finish hook (all of them within `wait` together) and hands what they
/// produced to the writer, which stores it with the session's last stored frame.
fn finish(
    shared: &Shared,
    tx: &mpsc::Sender<ToWriter>,
    stages: &mut [Box<dyn Stage>],
    wait: Duration,
) {
    let id = &shared.info.id;
    let deadline = Instant::now() + wait;
    let mut ctx = StageContext::new(Arc::clone(&shared.info));
    for stage in stages.iter_mut() {
        let left = deadline.saturating_duration_since(Instant::now());
        if let Err(e) = stage.finish_session(&mut ctx, left) {
            // The frames are stored; only the late results are lost.
            tracing::warn!(session = %id, "finishing: {e}");
        }
    }
    if ctx.outputs == Default::default() && ctx.events.is_empty() {
        return;
    }
    let late = Box::new(Late {
        outputs: ctx.outputs,
        events: ctx.events,
    });
    if tx.blocking_send(ToWriter::Late(late)).is_err() {
        tracing::error!(session = %id, "the store writer stopped: late stage results lost");
    }
}
