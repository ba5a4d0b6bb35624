//! The session's ingest thread: decodes each queued frame and hands it to the store writer.
//! Perception is not here: the stages read the committed stream (see `runner`), so nothing
//! they do slows storage down.

use super::writer::{Stored, ToWriter};
use super::{ack, Job, Shared};
use crate::ingest::decode::decode_frame;
use crate::proto::AckStatus;
use crate::store::{FrameRecord, StageOutputs};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;
use tokio::sync::mpsc;

/// Starts the thread; it ends when the queue is closed and drained, after telling the writer.
pub(super) fn spawn(
    shared: Arc<Shared>,
    queue: Arc<super::DropOldestQueue<Job>>,
    tx: mpsc::Sender<ToWriter>,
) -> crate::Result<std::thread::JoinHandle<()>> {
    let name = format!("gs-ingest-{}", short(&shared.info.id));
    std::thread::Builder::new()
        .name(name)
        .spawn(move || {
            run(&shared, &queue, &tx);
            // A closed writer has already failed every frame; nothing is left to tell.
            let _ = tx.blocking_send(ToWriter::IngestDone);
        })
        .map_err(crate::Error::Io)
}

fn short(id: &str) -> &str {
    id.get(..8).unwrap_or(id)
}

/// Decodes frames until the queue is closed and drained.
fn run(shared: &Shared, queue: &super::DropOldestQueue<Job>, tx: &mpsc::Sender<ToWriter>) {
    while let Some(job) = queue.pop() {
        crate::metrics::queue_depth(&shared.info.id, queue.len());
        let seq = job.frame.seq;
        let t = std::time::Instant::now();
        let decoded = catch_unwind(AssertUnwindSafe(|| {
            decode_frame(&job.frame, &shared.spec, &shared.limits)
        }))
        .unwrap_or_else(|p| {
            Err(format!(
                "the decoder failed on this frame: {}",
                super::runner::panic_message(&*p)
            ))
        });
        crate::metrics::stage_latency("decode", t.elapsed().as_secs_f64());
        let decoded = match decoded {
            Ok(d) => d,
            Err(reason) => {
                shared.resolve(seq, ack(seq, AckStatus::AckRejected, reason));
                continue;
            }
        };
        if let Some(note) = decoded.note {
            shared.note(seq, note);
        }
        let external = crate::pipeline::stages::mtdt2d::external_detections(&job.frame.detections);
        let record = FrameRecord {
            session_id: shared.info.id.clone(),
            seq,
            timestamp_ns: decoded.frame.timestamp_ns,
            received_at: job.received_at,
            width: decoded.frame.color.width,
            height: decoded.frame.color.height,
            has_depth: decoded.frame.depth.is_some(),
            gps: decoded.frame.gps,
            color: decoded.color_blob,
            depth: decoded.depth_blob,
            outputs: StageOutputs::default(),
        };
        let stored = Stored {
            record,
            frame: Arc::new(decoded.frame),
            external: Arc::new(external),
        };
        if tx.blocking_send(ToWriter::Frame(Box::new(stored))).is_err() {
            shared.resolve(
                seq,
                ack(seq, AckStatus::AckDropped, "the store writer stopped"),
            );
        }
    }
}
