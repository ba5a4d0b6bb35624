//! The session's store writer: group commit (everything waiting, up to the batch size, in
//! one transaction), then the acks (and a "map" event when a new map version was stored), then
//! the counters; at close, the stages' late outputs with the last stored frame.

use super::events::{payload, FrameEvent, StageEvent, KIND_FRAME};
use super::map_events::{publish_map, SOURCE_BACKEND};
use super::{ack, LiveResults, Shared};
use crate::config::PipelineConfig;
use crate::proto::{AckStatus, FrameAck};
use crate::store::{CommitOutcome, FrameRecord, StageOutputs, Store};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::mpsc;

/// How often counters of rejected/duplicate frames reach the store when no frame is stored.
const COUNT_FLUSH_EVERY: Duration = Duration::from_millis(250);

/// A frame ready to commit, with its live results for the ack and its events.
pub(super) struct Processed {
    pub record: FrameRecord,
    pub live: LiveResults,
    pub events: Vec<StageEvent>,
}

/// What the stages produced after the session's last frame (their finish hooks).
pub(super) struct Late {
    pub outputs: StageOutputs,
    pub events: Vec<StageEvent>,
}

/// What the worker hands the writer: frames, then at most one `Late` as the last message.
pub(super) enum ToWriter {
    /// Boxed (both): the records are large, and the channel holds a batch of them.
    Frame(Box<Processed>),
    Late(Box<Late>),
}

fn stored_ack(seq: u64, live: LiveResults) -> FrameAck {
    FrameAck {
        seq,
        status: AckStatus::AckStored as i32,
        reason: String::new(),
        tracks: live.tracks,
        people: live.people,
        pose: live.pose,
        tracking: live.tracking as i32,
        keyframe: live.keyframe,
    }
}

/// Runs until the worker drops its sender, then writes the last counters.
pub(super) async fn run(
    shared: Arc<Shared>,
    store: Store,
    mut rx: mpsc::Receiver<ToWriter>,
    cfg: PipelineConfig,
) {
    let latency = Duration::from_millis(cfg.batch_latency_ms);
    loop {
        let first = match tokio::time::timeout(COUNT_FLUSH_EVERY, rx.recv()).await {
            Ok(Some(ToWriter::Frame(p))) => *p,
            Ok(Some(ToWriter::Late(l))) => {
                commit_late(&shared, &store, *l).await;
                continue;
            }
            Ok(None) => break,
            Err(_) => {
                flush_counts(&shared, &store).await;
                continue;
            }
        };
        let mut batch = vec![first];
        let mut late = None;
        let deadline = tokio::time::Instant::now() + latency;
        while batch.len() < cfg.batch_size {
            let next = match rx.try_recv() {
                Ok(m) => m,
                Err(mpsc::error::TryRecvError::Disconnected) => break,
                Err(mpsc::error::TryRecvError::Empty) => {
                    match tokio::time::timeout_at(deadline, rx.recv()).await {
                        Ok(Some(m)) => m,
                        _ => break,
                    }
                }
            };
            match next {
                ToWriter::Frame(p) => batch.push(*p),
                ToWriter::Late(l) => {
                    // Late outputs attach to the last stored frame: the batch goes first.
                    late = Some(*l);
                    break;
                }
            }
        }
        commit(&shared, &store, batch).await;
        if let Some(l) = late {
            commit_late(&shared, &store, l).await;
        }
        flush_counts(&shared, &store).await;
    }
    flush_counts(&shared, &store).await;
}

async fn commit(shared: &Shared, store: &Store, batch: Vec<Processed>) {
    let mut events = Vec::with_capacity(batch.len());
    let (records, lives): (Vec<FrameRecord>, Vec<LiveResults>) = batch
        .into_iter()
        .map(|p| {
            events.push(p.events);
            (p.record, p.live)
        })
        .unzip();
    let t = std::time::Instant::now();
    let res = store.commit_frames(&records).await;
    crate::metrics::commit_latency(store.backend(), t.elapsed().as_secs_f64());
    match res {
        Ok(outcomes) if outcomes.len() == records.len() => {
            let mut new_map = false;
            for (((r, live), o), evs) in records.iter().zip(lives).zip(outcomes).zip(events) {
                let a = match o {
                    CommitOutcome::Inserted => {
                        new_map |= !r.outputs.slam.map_update.is_empty();
                        publish(shared, r, &live, evs);
                        stored_ack(r.seq, live)
                    }
                    CommitOutcome::Duplicate => {
                        ack(r.seq, AckStatus::AckDuplicate, "seq already stored")
                    }
                };
                shared.resolve(r.seq, a);
            }
            if new_map {
                publish_map(&shared.events, store, &shared.info.id, SOURCE_BACKEND).await;
            }
        }
        Ok(outcomes) => {
            let e = format!(
                "store returned {} outcomes for {} frames",
                outcomes.len(),
                records.len()
            );
            fail_all(shared, &records, &e);
        }
        Err(e) => fail_all(shared, &records, &e.to_string()),
    }
}

/// Stores late outputs with the session's last stored frame, then publishes their events;
/// a failure is logged (the frames and their acks are not affected).
async fn commit_late(shared: &Shared, store: &Store, late: Late) {
    let id = &shared.info.id;
    let seq = match store.max_stored_seq(id).await {
        Ok(Some(seq)) => seq,
        Ok(None) => {
            tracing::warn!(session = %id, "late stage results dropped: no frame is stored");
            return;
        }
        Err(e) => {
            tracing::error!(session = %id, "late stage results lost: {e}");
            return;
        }
    };
    let res = store
        .commit_late_outputs(id, seq, chrono::Utc::now(), &late.outputs)
        .await;
    match res {
        Ok(()) => {
            tracing::info!(
                session = %id,
                seq,
                edges = late.outputs.edges.len(),
                map_update = late.outputs.slam.map_update.len(),
                "late stage results stored"
            );
            for e in late.events {
                shared.events.emit(id, e.kind, e.payload);
            }
            if !late.outputs.slam.map_update.is_empty() {
                publish_map(&shared.events, store, id, SOURCE_BACKEND).await;
            }
        }
        Err(e) => tracing::error!(session = %id, seq, "late stage results lost: {e}"),
    }
}

/// Publishes a committed frame's stage events, then its "frame" event.
fn publish(shared: &Shared, r: &FrameRecord, live: &LiveResults, events: Vec<StageEvent>) {
    let id = &shared.info.id;
    for e in events {
        shared.events.emit(id, e.kind, e.payload);
    }
    let frame = FrameEvent {
        seq: r.seq,
        detections: r.outputs.detections.len(),
        tracks: live.tracks.len(),
        people: live.people.len(),
        keyframe: live.keyframe,
    };
    shared.events.emit(id, KIND_FRAME, payload(&frame));
}

fn fail_all(shared: &Shared, records: &[FrameRecord], e: &str) {
    tracing::error!(session = %shared.info.id, "commit failed: {e}");
    for r in records {
        shared.resolve(
            r.seq,
            ack(
                r.seq,
                AckStatus::AckDropped,
                format!("storage failed, resend later: {e}"),
            ),
        );
    }
}

async fn flush_counts(shared: &Shared, store: &Store) {
    let d = shared.take_counts();
    if d == Default::default() {
        return;
    }
    if let Err(e) = store.add_counts(&shared.info.id, &d).await {
        tracing::warn!(session = %shared.info.id, "writing counters: {e}; retrying later");
        shared.restore_counts(d);
    }
}
