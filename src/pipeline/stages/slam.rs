//! The `PIPELINE_SLAM` stage: gs-slam's tracking frontend on the frame path, its backend (edges,
//! loop closure, pose-graph optimisation) on a worker thread of its own fed by a bounded
//! keyframe channel. Each frame stores its pose, tracking state and reference keyframe; a
//! keyframe frame stores the keyframe; the backend's edges and moved keyframe poses (a new map
//! version) are stored with the next frame after they arrive, and the optimised poses are fed
//! back to the frontend then. A keyframe's SIFT features are extracted by the backend too (off
//! the frame path) and written into its stored row when they come back; at session close, `finish_session` drains the backend (bounded)
//! so the last keyframes' edges and map version are stored too.

use super::slam_codec::{color_jpeg, depth_png, encode_features};
pub use super::slam_convert::{edge_kind_name, finite, pose_moved, tracking_names, tum};
use super::slam_convert::{edge_record, proto_pose};
use crate::metrics::{LOST_BACKEND_STOPPED, LOST_CLOSE_TIMEOUT};
use crate::pipeline::stage::{SessionInfo, Stage, StageContext, StageError};
use crate::store::{KeyframeFeatures, KeyframePose, KeyframeRecord, KeyframeRef};
use gs_core::{Pose, RgbdFrame};
use gs_slam::backend::{Backend, BackendUpdate};
use gs_slam::frontend::Frontend;
use gs_slam::keyframes::KeyFrame;
use gs_slam::{SlamConfig, TrackingState};
use std::collections::{BTreeMap, VecDeque};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TryRecvError, TrySendError};
use std::sync::Arc;

const STAGE: &str = "slam";
/// Keyframes the backend channel holds; beyond it the stage keeps them in its own backlog
/// (and logs it) instead of blocking the frame path or losing a graph node.
pub const KEYFRAME_CHANNEL: usize = 8;
/// How long `finish` sleeps while the backend makes room in its channel.
const FINISH_POLL: std::time::Duration = std::time::Duration::from_millis(1);
/// Characters of the session id in the backend thread's name.
const THREAD_ID_CHARS: usize = 8;

/// What the backend worker sends back per keyframe.
type BackendResult = Result<BackendUpdate, String>;

/// How long `take_backend_results` waits for outstanding results.
#[derive(Debug, Clone, Copy)]
enum Wait {
    /// Not at all: only what has arrived.
    No,
    /// Up to this long for each result.
    PerResult(std::time::Duration),
    /// Until this instant, for all of them.
    Until(std::time::Instant),
}

/// The SLAM stage of one session.
pub struct SlamStage {
    frontend: Frontend,
    keyframes_tx: SyncSender<KeyFrame>,
    results_rx: Receiver<BackendResult>,
    backlog: VecDeque<KeyFrame>,
    stop: Arc<AtomicBool>,
    /// Per keyframe (gs-slam id = index), the pose last stored (at creation or in a map
    /// version) and the stored id: the seq of the frame it was made from, unique in the
    /// session even when a restarted server starts a new SLAM run on it.
    stored: Vec<(Pose, u64)>,
    session_id: String,
    backend_gone: bool,
    /// Keyframes handed to the backend / results taken back.
    sent: u64,
    received: u64,
}

fn err(e: impl std::fmt::Display) -> StageError {
    StageError {
        stage: STAGE,
        message: e.to_string(),
    }
}

/// The backend worker: maps keyframes until the stage goes away.
fn run_backend(
    mut backend: Backend,
    keyframes: Receiver<KeyFrame>,
    results: mpsc::Sender<BackendResult>,
    stop: Arc<AtomicBool>,
    session: String,
) {
    while let Ok(kf) = keyframes.recv() {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let id = kf.id.0;
        let out = backend.add_keyframe(kf).map_err(|e| e.to_string());
        if let Ok(u) = &out {
            crate::metrics::slam_backend_timing(&u.timing);
            if u.loops > 0 {
                tracing::info!(session = %session, kf = id, loops = u.loops, "SLAM loop closed");
            }
        }
        // A send only fails when the stage is gone.
        if results.send(out).is_err() {
            break;
        }
    }
}

impl SlamStage {
    /// A stage with the default configuration for `session`'s camera.
    pub fn new(session: &SessionInfo) -> Result<Self, StageError> {
        Self::with_config(session, &SlamConfig::default())
    }

    /// A stage with an explicit configuration.
    pub fn with_config(session: &SessionInfo, cfg: &SlamConfig) -> Result<Self, StageError> {
        let frontend = Frontend::new(cfg, &session.intrinsics).map_err(err)?;
        let (keyframes_tx, keyframes_rx) = mpsc::sync_channel(KEYFRAME_CHANNEL);
        // Unbounded back (one message per keyframe): the backend never blocks on the stage.
        let (results_tx, results_rx) = mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let backend = Backend::new(cfg);
        let (s, id) = (Arc::clone(&stop), session.id.clone());
        std::thread::Builder::new()
            .name(format!(
                "gs-slam-{}",
                session.id.get(..THREAD_ID_CHARS).unwrap_or(&session.id)
            ))
            .spawn(move || run_backend(backend, keyframes_rx, results_tx, s, id))
            .map_err(err)?;
        Ok(Self {
            frontend,
            keyframes_tx,
            results_rx,
            backlog: VecDeque::new(),
            stop,
            stored: Vec::new(),
            session_id: session.id.clone(),
            backend_gone: false,
            sent: 0,
            received: 0,
        })
    }

    /// Keyframes waiting for room in the backend channel (0 while the backend keeps up).
    pub fn backlog(&self) -> usize {
        self.backlog.len()
    }

    /// Keyframes handed off and not mapped yet: the stage's backlog, the channel and the one
    /// the backend works on (the `groundstation_slam_backend_backlog` gauge).
    pub fn waiting(&self) -> u64 {
        if self.backend_gone {
            return 0;
        }
        self.backlog.len() as u64 + self.sent.saturating_sub(self.received)
    }

    fn report_backlog(&self) {
        crate::metrics::slam_backlog(&self.session_id, self.waiting());
    }

    /// Notes that the backend worker is gone; the keyframes it held are counted lost once.
    fn backend_stopped(&mut self) {
        if !self.backend_gone {
            self.backend_gone = true;
            crate::metrics::slam_keyframes_lost(
                LOST_BACKEND_STOPPED,
                self.sent.saturating_sub(self.received),
            );
        }
    }

    /// Moves backlog keyframes into the backend channel while it has room.
    fn flush_backlog(&mut self) {
        while let Some(kf) = self.backlog.pop_front() {
            match self.keyframes_tx.try_send(kf) {
                Ok(()) => self.sent += 1,
                Err(TrySendError::Full(kf)) => {
                    self.backlog.push_front(kf);
                    return;
                }
                Err(TrySendError::Disconnected(_)) => {
                    // The one refused and those behind it never reach a backend.
                    let lost = 1 + self.backlog.len() as u64;
                    self.backlog.clear();
                    self.backend_stopped();
                    crate::metrics::slam_keyframes_lost(LOST_BACKEND_STOPPED, lost);
                    return;
                }
            }
        }
    }

    fn queue_keyframe(&mut self, kf: KeyFrame) {
        let was_empty = self.backlog.is_empty();
        self.backlog.push_back(kf);
        self.flush_backlog();
        if was_empty && !self.backlog.is_empty() {
            tracing::warn!(
                session = %self.session_id,
                channel = KEYFRAME_CHANNEL,
                "SLAM backend is behind: keyframe channel full, keyframes wait in the stage's \
                 backlog (tracking goes on)"
            );
        }
    }

    /// Waits (up to `timeout` per keyframe) until the backend has mapped every keyframe and
    /// puts its results into `ctx` like a frame would; for the end of a sequence (evaluation,
    /// tests). False when it timed out or the backend stopped.
    pub fn finish(
        &mut self,
        ctx: &mut StageContext,
        timeout: std::time::Duration,
    ) -> Result<bool, StageError> {
        while !self.backlog.is_empty() && !self.backend_gone {
            self.flush_backlog();
            if !self.backlog.is_empty() {
                // Room appears as the backend takes keyframes; results are read below.
                std::thread::sleep(FINISH_POLL);
            }
        }
        self.take_backend_results(ctx, Wait::PerResult(timeout))?;
        Ok(self.received == self.sent && self.backlog.is_empty())
    }

    /// Like [`SlamStage::finish`], all within `wait`; logs what it could not wait for.
    fn drain(
        &mut self,
        ctx: &mut StageContext,
        wait: std::time::Duration,
    ) -> Result<(), StageError> {
        let deadline = std::time::Instant::now() + wait;
        self.flush_backlog();
        while !self.backlog.is_empty() && !self.backend_gone && std::time::Instant::now() < deadline
        {
            std::thread::sleep(FINISH_POLL);
            self.flush_backlog();
        }
        self.take_backend_results(ctx, Wait::Until(deadline))?;
        let missing = self.waiting();
        self.report_backlog();
        if missing > 0 {
            crate::metrics::slam_keyframes_lost(LOST_CLOSE_TIMEOUT, missing);
            tracing::warn!(
                session = %self.session_id,
                missing,
                ?wait,
                "SLAM backend did not map the last keyframes in time: the stored map lacks them"
            );
        }
        Ok(())
    }

    /// Takes the backend's results (waiting up to `wait` for each outstanding one): edges and
    /// moved poses into `ctx`, poses to the frontend.
    fn take_backend_results(
        &mut self,
        ctx: &mut StageContext,
        wait: Wait,
    ) -> Result<(), StageError> {
        let mut latest: Option<Vec<(gs_core::KeyFrameId, Pose)>> = None;
        loop {
            let timeout = match wait {
                Wait::No => None,
                Wait::PerResult(t) => Some(t),
                Wait::Until(d) => Some(d.saturating_duration_since(std::time::Instant::now())),
            };
            let next = match timeout {
                Some(t) if self.received < self.sent => {
                    self.results_rx.recv_timeout(t).map_err(|e| match e {
                        mpsc::RecvTimeoutError::Timeout => TryRecvError::Empty,
                        mpsc::RecvTimeoutError::Disconnected => TryRecvError::Disconnected,
                    })
                }
                Some(_) => Err(TryRecvError::Empty),
                None => self.results_rx.try_recv(),
            };
            if next.is_ok() {
                self.received += 1;
            }
            match next {
                Ok(Ok(u)) => {
                    let ids = &self.stored;
                    ctx.outputs
                        .edges
                        .extend(u.edges.iter().filter_map(|e| edge_record(e, ids)));
                    self.frontend.merge_places(&u.places);
                    if let Some((id, f)) = &u.features {
                        self.frontend.set_keyframe_features(*id, f.clone());
                        if let Some((_, kf_id)) = self.stored.get(id.0 as usize) {
                            ctx.outputs.slam.keyframe_features.push(KeyframeFeatures {
                                kf_id: *kf_id,
                                features: encode_features(f),
                            });
                        }
                    }
                    if u.optimised.is_some() {
                        latest = u.optimised;
                    }
                }
                Ok(Err(e)) => tracing::warn!(session = %self.session_id, "SLAM backend: {e}"),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    if !self.backend_gone {
                        tracing::error!(session = %self.session_id, "SLAM backend stopped");
                    }
                    self.backend_stopped();
                    break;
                }
            }
        }
        let Some(poses) = latest else {
            return Ok(());
        };
        if !poses.iter().all(|(_, p)| finite(p)) {
            tracing::error!(session = %self.session_id, "SLAM backend gave non-finite poses; ignored");
            return Ok(());
        }
        self.frontend.apply_optimised(&poses).map_err(err)?;
        // Merge with what an earlier call put into this frame (see `finish`).
        let mut changed: BTreeMap<u64, [f64; 7]> = ctx
            .outputs
            .slam
            .map_update
            .iter()
            .map(|k| (k.kf_id, k.pose))
            .collect();
        for (id, p) in &poses {
            let Some((old, kf_id)) = self.stored.get_mut(id.0 as usize) else {
                continue;
            };
            if pose_moved(old, p) {
                *old = *p;
                changed.insert(*kf_id, tum(p));
            }
        }
        ctx.outputs.slam.map_update = changed
            .into_iter()
            .map(|(kf_id, pose)| KeyframePose { kf_id, pose })
            .collect();
        Ok(())
    }
}

impl Drop for SlamStage {
    fn drop(&mut self) {
        // The worker ends after its current keyframe (the channel closes with the stage).
        self.stop.store(true, Ordering::Relaxed);
    }
}

impl Stage for SlamStage {
    fn name(&self) -> &'static str {
        STAGE
    }

    fn live_parts(&self) -> crate::pipeline::live::LiveParts {
        crate::pipeline::live::LiveParts::POSE
    }

    fn needs_depth(&self) -> bool {
        true
    }

    fn process(&mut self, frame: &RgbdFrame, ctx: &mut StageContext) -> Result<(), StageError> {
        let out = self.track(frame, ctx);
        self.report_backlog();
        out
    }

    fn finish_session(
        &mut self,
        ctx: &mut StageContext,
        wait: std::time::Duration,
    ) -> Result<(), StageError> {
        self.drain(ctx, wait)
    }
}

impl SlamStage {
    /// One frame through the frontend (see [`Stage::process`]).
    fn track(&mut self, frame: &RgbdFrame, ctx: &mut StageContext) -> Result<(), StageError> {
        self.flush_backlog();
        self.take_backend_results(ctx, Wait::No)?;
        let mut out = self.frontend.track(frame).map_err(err)?;
        let diverged = out.pose.as_ref().is_some_and(|p| !finite(p));
        if diverged {
            tracing::error!(
                session = %self.session_id,
                seq = frame.seq,
                "SLAM frontend diverged (non-finite pose): frame reported lost"
            );
            out.pose = None;
            out.reference = None;
            out.state = TrackingState::Lost;
        }
        let (state, ack_state) = tracking_names(out.state);
        ctx.outputs.tracking_state = Some(state.into());
        ctx.live.tracking = ack_state;
        ctx.outputs.pose = out.pose.as_ref().map(tum);
        ctx.live.pose = out.pose.as_ref().map(proto_pose);
        if let Some(kf) = &out.new_keyframe {
            if self.stored.len() as u64 == kf.id.0 {
                self.stored.push((kf.pose, frame.seq));
            }
        }
        ctx.outputs.slam.reference = out.reference.and_then(|(id, rel)| {
            Some(KeyframeRef {
                kf_id: self.stored.get(id.0 as usize)?.1,
                relative: tum(&rel),
            })
        });
        if let Some(kf) = out.new_keyframe {
            // The keyframe row (pose, images) is written with its frame so an acknowledged
            // keyframe is stored even if the backend never answers; its features follow from
            // the backend (`take_backend_results`) unless the frontend extracted them itself.
            if diverged {
                // The backend still gets it so its ids stay those of the frontend; the store
                // never sees a non-finite pose.
                self.queue_keyframe(kf);
                return Ok(());
            }
            let depth = frame
                .depth
                .as_ref()
                .ok_or_else(|| err("keyframe without depth"))?;
            ctx.outputs.keyframe = Some(KeyframeRecord {
                kf_id: frame.seq,
                pose: tum(&kf.pose),
                color_jpeg: color_jpeg(&frame.color).map_err(err)?,
                depth_png: depth_png(depth).map_err(err)?,
                features: if kf.pending.is_some() {
                    Vec::new()
                } else {
                    encode_features(&kf.features)
                },
            });
            ctx.live.keyframe = true;
            self.queue_keyframe(kf);
        }
        Ok(())
    }
}

#[cfg(test)]
#[path = "slam_tests.rs"]
mod tests;
