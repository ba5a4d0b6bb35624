//! One session = one pipeline: a bounded drop-oldest queue, an ingest thread that decodes, a
//! store writer task that commits in batches and only then acks, and one thread per stage
//! that reads the committed stream through its own bounded input (SLAM: every frame while it
//! keeps up, else the newest; 2D and 3D: the newest frame wins). Storage never waits for
//! perception; stage results are stored with their frame after it.
//!
//! Every submitted frame resolves exactly one ack: `ACK_REJECTED` (bad frame),
//! `ACK_DUPLICATE` (seq already stored, or a resend of a frame in flight once that one is
//! stored), `ACK_DROPPED` (the store is overloaded: evicted from a full queue, or the store
//! failed), `ACK_STORED` (after `Store::commit_frames` returned).

pub mod detector2d;
mod dispatch;
pub mod events;
mod kind;
pub mod live;
pub mod map_events;
pub mod queue;
mod runner;
pub mod stage;
pub mod stages;
pub mod track_events;
mod worker;
mod writer;

pub use kind::PipelineKind;
pub use stage::{LiveResults, SessionInfo, Stage, StageContext, StageError, StageOptions};

use crate::config::{IngestConfig, PipelineConfig};
use crate::ingest::decode::{check_frame, FrameSpec};
use crate::proto::{self, AckStatus, FrameAck};
use crate::store::{CountDelta, Store};
use events::EventBus;
use queue::{DropOldestQueue, Push};
use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex, MutexGuard};
use tokio::sync::oneshot;

/// A frame waiting for the worker.
struct Job {
    frame: proto::Frame,
    received_at: chrono::DateTime<chrono::Utc>,
}

/// Bookkeeping shared by the stream tasks, the worker and the writer.
#[derive(Default)]
struct State {
    /// Frames queued or being processed; the first sender is the original, the others are
    /// resends waiting for its outcome.
    in_flight: HashMap<u64, Vec<oneshot::Sender<FrameAck>>>,
    /// Seqs known to be stored (committed by this process, or found in the store).
    stored: HashSet<u64>,
    /// Counter increments not yet written to the store.
    pending: CountDelta,
    /// What was left out of an in-flight frame that is still stored (e.g. a bad gps fix): its
    /// ACK_STORED says so in `reason`.
    notes: HashMap<u64, String>,
}

/// What the worker, writer and stream tasks share.
struct Shared {
    info: Arc<SessionInfo>,
    spec: FrameSpec,
    limits: IngestConfig,
    state: Mutex<State>,
    /// Where committed frames' events are published.
    events: EventBus,
    /// The stages' newest live results.
    board: Arc<live::LiveBoard>,
}

/// An ack with a status and reason and no live results.
pub fn ack(seq: u64, status: AckStatus, reason: impl Into<String>) -> FrameAck {
    FrameAck {
        seq,
        status: status as i32,
        reason: reason.into(),
        ..Default::default()
    }
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Sends the outcome of an in-flight frame to its sender and to resends waiting on it.
    fn resolve(&self, seq: u64, mut outcome: FrameAck) {
        let mut st = self.lock();
        let waiters = st.in_flight.remove(&seq).unwrap_or_default();
        let status = AckStatus::try_from(outcome.status).unwrap_or(AckStatus::AckUnspecified);
        if let Some(note) = st.notes.remove(&seq) {
            if status == AckStatus::AckStored && outcome.reason.is_empty() {
                outcome.reason = note;
            }
        }
        for (i, tx) in waiters.into_iter().enumerate() {
            let a = match status {
                AckStatus::AckStored if i > 0 => ack(
                    seq,
                    AckStatus::AckDuplicate,
                    "a resend of a frame that is now stored",
                ),
                _ => outcome.clone(),
            };
            count(&mut st.pending, a.status);
            // A closed receiver means the drone's stream went away; the outcome still holds.
            let _ = tx.send(a);
        }
        if status == AckStatus::AckStored {
            st.stored.insert(seq);
        }
    }

    /// Notes what was left out of frame `seq`, for its ack.
    fn note(&self, seq: u64, what: String) {
        self.lock().notes.insert(seq, what);
    }

    fn take_counts(&self) -> CountDelta {
        std::mem::take(&mut self.lock().pending)
    }

    fn restore_counts(&self, d: CountDelta) {
        let mut st = self.lock();
        st.pending.received += d.received;
        st.pending.duplicate += d.duplicate;
        st.pending.dropped += d.dropped;
        st.pending.rejected += d.rejected;
    }
}

/// Counts a resolved ack (stored frames are counted in the store by `commit_frames`).
fn count(d: &mut CountDelta, status: i32) {
    crate::metrics::frame_status(status_name(status));
    match AckStatus::try_from(status) {
        Ok(AckStatus::AckDuplicate) => d.duplicate += 1,
        Ok(AckStatus::AckDropped) => d.dropped += 1,
        Ok(AckStatus::AckRejected) => d.rejected += 1,
        _ => {}
    }
}

/// The metrics label of an ack status.
fn status_name(status: i32) -> &'static str {
    match AckStatus::try_from(status) {
        Ok(AckStatus::AckStored) => "stored",
        Ok(AckStatus::AckDuplicate) => "duplicate",
        Ok(AckStatus::AckDropped) => "dropped",
        Ok(AckStatus::AckRejected) => "rejected",
        _ => "unspecified",
    }
}

/// A running session pipeline.
pub struct Pipeline {
    shared: Arc<Shared>,
    store: Store,
    queue: Arc<DropOldestQueue<Job>>,
    /// Highest seq stored when the pipeline started: resends at or below it ask the store.
    loaded_max: Option<u64>,
    /// The ingest thread and the stage threads.
    threads: Mutex<Vec<std::thread::JoinHandle<()>>>,
    writer: Mutex<Option<tokio::task::JoinHandle<()>>>,
    /// When the pipeline started or last took a frame (for the idle-session sweep).
    last_activity: Mutex<std::time::Instant>,
    /// Where frames without gps get a position (the drone's MAVLink telemetry).
    positions: Mutex<Option<PositionSource>>,
}

/// The drone's position, height above ground and camera attitude at a moment (ground-station
/// clock), what something (its autopilot's telemetry) knows of them.
pub type PositionSource = Arc<dyn Fn(chrono::DateTime<chrono::Utc>) -> Nav + Send + Sync>;

/// What telemetry knows of a drone at a moment.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Nav {
    /// Position.
    pub gps: Option<gs_core::GeoFix>,
    /// Height above ground, metres.
    pub height_agl_m: Option<f64>,
    /// The camera's attitude.
    pub attitude: Option<gs_core::CameraAttitude>,
}

impl Pipeline {
    /// Starts the ingest thread, the writer task and a thread for each registered stage of the
    /// session's pipelines; committed frames' events go to `events`.
    pub async fn start(
        info: SessionInfo,
        store: Store,
        limits: IngestConfig,
        cfg: &PipelineConfig,
        events: EventBus,
    ) -> crate::Result<Arc<Pipeline>> {
        Self::start_with(info, store, limits, cfg, events, None).await
    }

    /// Like [`Pipeline::start`], with the given stages instead of the registry's.
    pub async fn start_with(
        info: SessionInfo,
        store: Store,
        limits: IngestConfig,
        cfg: &PipelineConfig,
        events: EventBus,
        stages: Option<Vec<Box<dyn Stage>>>,
    ) -> crate::Result<Arc<Pipeline>> {
        let loaded_max = store.max_stored_seq(&info.id).await?;
        let info = Arc::new(info);
        let board = Arc::new(live::LiveBoard::default());
        let shared = Arc::new(Shared {
            spec: FrameSpec {
                intrinsics: info.intrinsics.clone(),
                depth_scale: info.depth_scale,
                store_frames: info.store_frames,
            },
            info: Arc::clone(&info),
            limits,
            state: Mutex::new(State::default()),
            events,
            board: Arc::clone(&board),
        });
        let queue = Arc::new(DropOldestQueue::new(cfg.queue_len));
        let (tx, rx) = tokio::sync::mpsc::channel(cfg.batch_size.max(1) * 2);
        let sources: Vec<runner::Source> = match stages {
            Some(given) => given.into_iter().map(runner::Source::Given).collect(),
            None => info
                .pipelines
                .iter()
                .map(|k| runner::Source::Kind(*k))
                .collect(),
        };
        let env = runner::RunnerEnv {
            info: Arc::clone(&info),
            tx: tx.clone(),
            board,
            finish_wait: std::time::Duration::from_millis(cfg.finish_wait_ms),
            slam_queue_len: cfg.slam_queue_len,
            detector_nice: cfg.detector_nice,
            stage_options: StageOptions {
                slam_leave_out_people: cfg.slam_leave_out_people,
            },
        };
        let mut threads = Vec::new();
        let mut inputs = Vec::new();
        for src in sources {
            match runner::spawn(env.clone(), src) {
                Ok((input, thread)) => {
                    inputs.push(input);
                    threads.push(thread);
                }
                Err(e) => {
                    // The threads started so far end once their inputs are closed.
                    inputs.iter().for_each(runner::StageInput::close);
                    return Err(e);
                }
            }
        }
        drop(env);
        let inputs = Arc::new(inputs);
        let dispatcher = if info.wait_for_perception {
            let (d, t) = dispatch::Dispatcher::spawn(Arc::clone(&shared), Arc::clone(&inputs))?;
            threads.push(t);
            Some(d)
        } else {
            None
        };
        threads.push(worker::spawn(Arc::clone(&shared), Arc::clone(&queue), tx)?);
        let w = writer::Writer::new(
            Arc::clone(&shared),
            store.clone(),
            inputs,
            dispatcher,
            cfg.queue_len,
        );
        let writer = tokio::spawn(w.run(rx, cfg.clone()));
        Ok(Arc::new(Pipeline {
            shared,
            store,
            queue,
            loaded_max,
            threads: Mutex::new(threads),
            writer: Mutex::new(Some(writer)),
            last_activity: Mutex::new(std::time::Instant::now()),
            positions: Mutex::new(None),
        }))
    }

    /// The session this pipeline serves.
    pub fn info(&self) -> &SessionInfo {
        &self.shared.info
    }

    /// The highest seq stored before this pipeline started: Some when it resumes a session
    /// that already has frames.
    pub fn resumed_after(&self) -> Option<u64> {
        self.loaded_max
    }

    /// How long since the pipeline started or last took a frame.
    pub fn idle_for(&self) -> std::time::Duration {
        self.last_activity
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .elapsed()
    }

    /// Frames waiting in the queue now.
    pub fn queue_depth(&self) -> usize {
        self.queue.len()
    }

    /// Takes one frame from a stream; the receiver yields its single ack. Never blocks on the
    /// stages: a full queue evicts its oldest frame instead.
    pub async fn submit(&self, mut frame: proto::Frame) -> oneshot::Receiver<FrameAck> {
        let (tx, rx) = oneshot::channel();
        let seq = frame.seq;
        *self.last_activity.lock().unwrap_or_else(|p| p.into_inner()) = std::time::Instant::now();
        self.shared.lock().pending.received += 1;
        if let Err(reason) = check_frame(&frame, &self.shared.spec, &self.shared.limits) {
            self.reply(tx, ack(seq, AckStatus::AckRejected, reason));
            return rx;
        }
        if self.shared.lock().stored.contains(&seq) {
            self.reply(tx, ack(seq, AckStatus::AckDuplicate, "seq already stored"));
            return rx;
        }
        if self.loaded_max.is_some_and(|m| seq <= m) {
            // Only resends after a restart come here; a failed lookup falls through to
            // commit_frames, which refuses duplicates itself.
            if let Ok(true) = self.store.frame_exists(&self.shared.info.id, seq).await {
                self.shared.lock().stored.insert(seq);
                self.reply(tx, ack(seq, AckStatus::AckDuplicate, "seq already stored"));
                return rx;
            }
        }
        {
            let mut st = self.shared.lock();
            if st.stored.contains(&seq) {
                drop(st);
                self.reply(tx, ack(seq, AckStatus::AckDuplicate, "seq already stored"));
                return rx;
            }
            if let Some(w) = st.in_flight.get_mut(&seq) {
                // A resend while the original is still in the pipeline: answer with its fate.
                w.push(tx);
                return rx;
            }
            st.in_flight.insert(seq, vec![tx]);
        }
        let received_at = chrono::Utc::now();
        self.fill_from_telemetry(&mut frame, received_at);
        let job = Job { frame, received_at };
        let pushed = self.queue.push(job);
        crate::metrics::queue_depth(&self.shared.info.id, self.queue.len());
        match pushed {
            Push::Queued => {}
            Push::Evicted(old) => self.shared.resolve(
                old.frame.seq,
                ack(
                    old.frame.seq,
                    AckStatus::AckDropped,
                    format!(
                        "store overloaded: {} frames wait to be decoded and stored, the oldest \
                         was dropped (perception never holds storage up; this is the disk or \
                         the database falling behind)",
                        self.queue_capacity()
                    ),
                ),
            ),
            Push::Closed(j) => self.shared.resolve(
                j.frame.seq,
                ack(j.frame.seq, AckStatus::AckDropped, "session is closing"),
            ),
        }
        rx
    }

    /// Frames without gps, height or attitude of their own take them from `src` from now on.
    pub fn set_position_source(&self, src: PositionSource) {
        *self.positions.lock().unwrap_or_else(|p| p.into_inner()) = Some(src);
    }

    /// What the frame lacks of its position, height and attitude, from the telemetry at `t`.
    fn fill_from_telemetry(&self, frame: &mut proto::Frame, t: chrono::DateTime<chrono::Utc>) {
        let Some(src) = self
            .positions
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
        else {
            return;
        };
        let nav = src(t);
        if frame.gps.is_none() {
            frame.gps = nav.gps.map(|f| proto::Gps {
                lat: f.lat,
                lon: f.lon,
                alt: f.alt,
            });
        }
        if frame.height_above_ground_m.is_none() {
            frame.height_above_ground_m = nav.height_agl_m;
        }
        if frame.camera_attitude.is_none() {
            frame.camera_attitude = nav.attitude.map(|a| proto::CameraAttitude {
                yaw_deg: a.yaw_deg,
                pitch_deg: a.pitch_deg,
                roll_deg: a.roll_deg,
            });
        }
    }

    fn queue_capacity(&self) -> usize {
        self.queue.capacity()
    }

    fn reply(&self, tx: oneshot::Sender<FrameAck>, a: FrameAck) {
        count(&mut self.shared.lock().pending, a.status);
        let _ = tx.send(a);
    }

    /// Stops taking frames, commits everything queued, lets the stages finish what they hold,
    /// runs their finish hooks (bounded by `finish_wait_ms`) and stores their late outputs,
    /// writes the counters.
    pub async fn shutdown(&self) {
        self.queue.close();
        // The writer ends once the ingest thread and every stage thread dropped their senders.
        let writer = self.writer.lock().unwrap_or_else(|p| p.into_inner()).take();
        if let Some(w) = writer {
            let _ = w.await;
        }
        let threads = std::mem::take(&mut *self.threads.lock().unwrap_or_else(|p| p.into_inner()));
        let _ = tokio::task::spawn_blocking(move || {
            for t in threads {
                // A thread's panic was contained and reported where it happened.
                let _ = t.join();
            }
        })
        .await;
        crate::metrics::forget_session(&self.shared.info.id);
    }
}

#[cfg(test)]
mod close_tests;
#[cfg(test)]
mod sighting_tests;
#[cfg(test)]
mod tests;
