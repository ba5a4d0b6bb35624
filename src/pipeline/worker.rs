//! The session's worker thread: decode, run the stages, hand the record to the writer.

use super::{ack, writer::Processed, Job, Shared};
use crate::ingest::decode::decode_frame;
use crate::pipeline::stage::{Stage, StageContext};
use crate::pipeline::stages::build_stages;
use crate::proto::AckStatus;
use crate::store::FrameRecord;
use std::sync::Arc;
use tokio::sync::mpsc;

/// Starts the thread; it ends when the queue is closed and drained.
pub(super) fn spawn(
    shared: Arc<Shared>,
    queue: Arc<super::DropOldestQueue<Job>>,
    tx: mpsc::Sender<Processed>,
    stages: Option<Vec<Box<dyn Stage>>>,
) -> crate::Result<std::thread::JoinHandle<()>> {
    let name = format!("gs-session-{}", short(&shared.info.id));
    std::thread::Builder::new()
        .name(name)
        .spawn(move || run(shared, queue, tx, stages))
        .map_err(crate::Error::Io)
}

fn short(id: &str) -> &str {
    id.get(..8).unwrap_or(id)
}

fn run(
    shared: Arc<Shared>,
    queue: Arc<super::DropOldestQueue<Job>>,
    tx: mpsc::Sender<Processed>,
    given: Option<Vec<Box<dyn Stage>>>,
) {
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
            .blocking_send(Processed {
                record,
                live: ctx.live,
                events: ctx.events,
            })
            .is_err()
        {
            shared.resolve(
                seq,
                ack(seq, AckStatus::AckDropped, "the store writer stopped"),
            );
        }
    }
}
