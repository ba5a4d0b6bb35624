//! The session's store writer. Frames: group commit (everything waiting, up to the batch size,
//! in one transaction), then the acks with the newest live results, then each committed frame is
//! offered to the stages. Stage results: stored with their frame after it (one transaction per
//! batch), then their events. Failures of stages are recorded; at close, once the ingest thread
//! is done, the stages' inputs are closed and their late outputs stored with the last frame.

use super::dispatch::Dispatcher;
use super::events::{EventBody, FrameEvent, StageEvent, StageFailedEvent};
use super::live::LiveSnapshot;
use super::map_events::{publish_map, SOURCE_BACKEND};
use super::runner::{StageFrame, StageInput};
use super::{ack, Shared};
use crate::config::PipelineConfig;
use crate::proto::{AckStatus, FrameAck};
use crate::store::{CommitOutcome, FrameRecord, StageCommit, StageOutputs, Store};
use gs_core::{Detection2D, RgbdFrame};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::mpsc;

/// How often counters of rejected/duplicate frames reach the store when no frame is stored.
const COUNT_FLUSH_EVERY: Duration = Duration::from_millis(250);

/// A decoded frame ready to commit, and what its stages get once it is stored.
pub(super) struct Stored {
    pub record: FrameRecord,
    pub frame: Arc<RgbdFrame>,
    pub external: Arc<Vec<Detection2D>>,
}

/// One stage's results for one stored frame.
pub(super) struct StageResult {
    pub stage: &'static str,
    pub seq: u64,
    pub outputs: StageOutputs,
    pub events: Vec<StageEvent>,
}

/// What a stage produced after the session's last frame (its finish hook).
pub(super) struct Late {
    pub stage: &'static str,
    pub outputs: StageOutputs,
    pub events: Vec<StageEvent>,
}

/// What the ingest thread and the stage runners hand the writer.
pub(super) enum ToWriter {
    /// Boxed: the records are large, and the channel holds a batch of them.
    Frame(Box<Stored>),
    /// The ingest thread has drained its queue: no frame follows.
    IngestDone,
    Output(Box<StageResult>),
    /// A stage was turned off.
    Failed {
        stage: &'static str,
        reason: String,
    },
    Late(Box<Late>),
}

/// The ACK_STORED of frame `seq` with the newest live results.
pub(super) fn stored_ack(seq: u64, s: LiveSnapshot) -> FrameAck {
    FrameAck {
        seq,
        status: AckStatus::AckStored as i32,
        reason: String::new(),
        tracks: s.live.tracks,
        people: s.live.people,
        pose: s.live.pose,
        tracking: s.live.tracking as i32,
        keyframe: s.live.keyframe,
        tracks_seq: s.tracks_seq,
        people_seq: s.people_seq,
        pose_seq: s.pose_seq,
    }
}

/// The writer's state besides the store.
pub(super) struct Writer {
    shared: Arc<Shared>,
    store: Store,
    stages: Arc<Vec<StageInput>>,
    /// A replay session's hand-over (acks wait until every stage took the frame).
    dispatcher: Option<Dispatcher>,
    /// Most frames the hand-over may hold; beyond it frames are acked and skipped by the
    /// stages (a sender that does not wait for its acks cannot grow memory without bound).
    dispatch_cap: usize,
    /// Skips not yet written to the store, by stage.
    skipped: BTreeMap<&'static str, u64>,
}

/// One batch of messages, sorted by kind.
#[derive(Default)]
struct Batch {
    frames: Vec<Stored>,
    outputs: Vec<StageResult>,
    failed: Vec<(&'static str, String)>,
    late: Vec<Late>,
    ingest_done: bool,
}

impl Batch {
    fn add(&mut self, m: ToWriter) {
        match m {
            ToWriter::Frame(f) => self.frames.push(*f),
            ToWriter::IngestDone => self.ingest_done = true,
            ToWriter::Output(o) => self.outputs.push(*o),
            ToWriter::Failed { stage, reason } => self.failed.push((stage, reason)),
            ToWriter::Late(l) => self.late.push(*l),
        }
    }
    fn len(&self) -> usize {
        self.frames.len() + self.outputs.len() + self.failed.len() + self.late.len()
    }
}

impl Writer {
    /// A writer that offers committed frames to `stages`, through `dispatcher` (holding at
    /// most `dispatch_cap` frames) when the session is a replay.
    pub(super) fn new(
        shared: Arc<Shared>,
        store: Store,
        stages: Arc<Vec<StageInput>>,
        dispatcher: Option<Dispatcher>,
        dispatch_cap: usize,
    ) -> Self {
        Self {
            shared,
            store,
            stages,
            dispatcher,
            dispatch_cap,
            skipped: BTreeMap::new(),
        }
    }

    /// Runs until the ingest thread and every stage runner have dropped their senders.
    pub(super) async fn run(mut self, mut rx: mpsc::Receiver<ToWriter>, cfg: PipelineConfig) {
        let latency = Duration::from_millis(cfg.batch_latency_ms);
        loop {
            let first = match tokio::time::timeout(COUNT_FLUSH_EVERY, rx.recv()).await {
                Ok(Some(m)) => m,
                Ok(None) => break,
                Err(_) => {
                    self.flush_counts().await;
                    continue;
                }
            };
            let mut batch = Batch::default();
            batch.add(first);
            let deadline = tokio::time::Instant::now() + latency;
            while batch.len() < cfg.batch_size.max(1) && !batch.ingest_done {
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
                batch.add(next);
            }
            self.handle(batch).await;
            self.flush_counts().await;
        }
        self.flush_counts().await;
    }

    async fn handle(&mut self, b: Batch) {
        if !b.frames.is_empty() {
            self.commit_frames(b.frames).await;
        }
        if !b.outputs.is_empty() {
            self.commit_outputs(b.outputs).await;
        }
        for (stage, reason) in b.failed {
            self.record_failure(stage, &reason).await;
        }
        for l in b.late {
            self.commit_late(l).await;
        }
        if b.ingest_done {
            // Every frame is committed and offered: the stages finish what they hold.
            let handed_over = self.dispatcher.as_ref().is_some_and(Dispatcher::close);
            if !handed_over {
                for s in self.stages.iter() {
                    s.close();
                }
            }
        }
    }

    async fn commit_frames(&mut self, batch: Vec<Stored>) {
        let shared = Arc::clone(&self.shared);
        let (records, rest): (Vec<FrameRecord>, Vec<_>) = batch
            .into_iter()
            .map(|s| (s.record, (s.frame, s.external)))
            .unzip();
        let t = std::time::Instant::now();
        let res = self.store.commit_frames(&records).await;
        crate::metrics::commit_latency(self.store.backend(), t.elapsed().as_secs_f64());
        let outcomes = match res {
            Ok(o) if o.len() == records.len() => o,
            Ok(o) => {
                let e = format!(
                    "store returned {} outcomes for {} frames",
                    o.len(),
                    records.len()
                );
                return fail_all(&shared, &records, &e);
            }
            Err(e) => return fail_all(&shared, &records, &e.to_string()),
        };
        for ((r, (frame, external)), o) in records.iter().zip(rest).zip(outcomes) {
            match o {
                CommitOutcome::Inserted => {
                    let live = shared.board.snapshot();
                    publish_frame(&shared, r.seq, &live);
                    let handed = match &self.dispatcher {
                        Some(d) if d.backlog() < self.dispatch_cap => {
                            d.send(r.seq, Arc::clone(&frame), Arc::clone(&external))
                        }
                        Some(_) => {
                            self.skip_all(frame.depth.is_some());
                            shared.resolve(r.seq, stored_ack(r.seq, live));
                            continue;
                        }
                        None => false,
                    };
                    if !handed {
                        // Offered first: once acked, the frame is in every stage's input.
                        self.offer(frame, external);
                        shared.resolve(r.seq, stored_ack(r.seq, live));
                    }
                }
                CommitOutcome::Duplicate => shared.resolve(
                    r.seq,
                    ack(r.seq, AckStatus::AckDuplicate, "seq already stored"),
                ),
            }
        }
    }

    /// Counts a frame no stage gets (a replay's hand-over is full).
    fn skip_all(&mut self, has_depth: bool) {
        for s in self.stages.iter().filter(|s| has_depth || !s.needs_depth) {
            crate::metrics::stage_skipped(s.name, 1);
            *self.skipped.entry(s.name).or_default() += 1;
        }
    }

    /// Offers a committed frame to every stage that takes it, counting what they skip.
    fn offer(&mut self, frame: Arc<RgbdFrame>, external: Arc<Vec<Detection2D>>) {
        let has_depth = frame.depth.is_some();
        for s in self.stages.iter() {
            if s.needs_depth && !has_depth {
                continue;
            }
            let n = s.offer(StageFrame {
                frame: Arc::clone(&frame),
                external: Arc::clone(&external),
            });
            if n > 0 {
                crate::metrics::stage_skipped(s.name, n);
                *self.skipped.entry(s.name).or_default() += n;
            }
        }
    }

    async fn commit_outputs(&self, outputs: Vec<StageResult>) {
        let id = &self.shared.info.id;
        let now = chrono::Utc::now();
        // The outputs move into the commits (no copy of keyframe images); the events wait for
        // the commit's outcome.
        let mut events = Vec::with_capacity(outputs.len());
        let commits: Vec<StageCommit> = outputs
            .into_iter()
            .map(|o| {
                events.push(o.events);
                StageCommit::new(id, o.seq, o.stage, now, o.outputs)
            })
            .collect();
        let t = std::time::Instant::now();
        let res = self.store.commit_stage_outputs(&commits).await;
        crate::metrics::commit_latency(self.store.backend(), t.elapsed().as_secs_f64());
        let ok: Vec<bool> = match res {
            Ok(()) => vec![true; commits.len()],
            Err(e) => {
                // One bad result must not lose the others: store them one by one.
                tracing::warn!(session = %id, "storing {} stage results: {e}; retrying one by one", commits.len());
                let mut ok = Vec::with_capacity(commits.len());
                for c in &commits {
                    let r = self
                        .store
                        .commit_stage_outputs(std::slice::from_ref(c))
                        .await;
                    if let Err(e) = &r {
                        tracing::error!(session = %id, seq = c.seq(), stage = %c.stage, "stage results lost: {e}");
                    }
                    ok.push(r.is_ok());
                }
                ok
            }
        };
        let mut new_map = false;
        for ((c, evs), stored) in commits.iter().zip(events).zip(ok) {
            if !stored {
                continue;
            }
            new_map |= !c.outputs().slam.map_update.is_empty();
            for e in evs {
                self.shared.events.emit(id, e);
            }
        }
        if new_map {
            publish_map(&self.shared.events, &self.store, id, SOURCE_BACKEND).await;
        }
    }

    async fn record_failure(&self, stage: &'static str, reason: &str) {
        let id = &self.shared.info.id;
        let at = chrono::Utc::now();
        if let Err(e) = self.store.record_stage_failure(id, stage, reason, at).await {
            tracing::error!(session = %id, stage, "recording the stage failure: {e}");
        }
        let ev = StageFailedEvent {
            stage: stage.to_owned(),
            reason: reason.to_owned(),
        };
        self.shared.events.emit(id, EventBody::StageFailed(ev));
    }

    /// Stores late outputs with the session's last stored frame, then publishes their events;
    /// a failure is logged (the frames and their acks are not affected).
    async fn commit_late(&self, late: Late) {
        let id = &self.shared.info.id;
        let store = &self.store;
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
                    stage = late.stage,
                    edges = late.outputs.edges.len(),
                    map_update = late.outputs.slam.map_update.len(),
                    "late stage results stored"
                );
                for e in late.events {
                    self.shared.events.emit(id, e);
                }
                if !late.outputs.slam.map_update.is_empty() {
                    publish_map(&self.shared.events, store, id, SOURCE_BACKEND).await;
                }
            }
            Err(e) => tracing::error!(session = %id, seq, "late stage results lost: {e}"),
        }
    }

    async fn flush_counts(&mut self) {
        let shared = &self.shared;
        let d = shared.take_counts();
        if d != Default::default() {
            if let Err(e) = self.store.add_counts(&shared.info.id, &d).await {
                tracing::warn!(session = %shared.info.id, "writing counters: {e}; retrying later");
                shared.restore_counts(d);
            }
        }
        for (stage, n) in std::mem::take(&mut self.skipped) {
            if let Err(e) = self.store.add_stage_skips(&shared.info.id, stage, n).await {
                tracing::warn!(session = %shared.info.id, "writing skip counts: {e}; retrying later");
                *self.skipped.entry(stage).or_default() += n;
            }
        }
    }
}

/// Publishes the "frame" event of a stored frame, with the newest live results.
fn publish_frame(shared: &Shared, seq: u64, live: &LiveSnapshot) {
    let frame = FrameEvent {
        seq,
        tracks: live.live.tracks.len(),
        people: live.live.people.len(),
        keyframe: live.live.keyframe,
        tracks_seq: live.tracks_seq,
        people_seq: live.people_seq,
        pose_seq: live.pose_seq,
    };
    shared.events.emit(&shared.info.id, EventBody::Frame(frame));
}

fn fail_all(shared: &Shared, records: &[FrameRecord], e: &str) {
    // The database's text stays in the log; the drone gets the id to quote.
    let id = crate::error::new_error_id();
    tracing::error!(session = %shared.info.id, error_id = %id, "commit failed: {e}");
    let e = format!("the store failed (error id {id})");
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
