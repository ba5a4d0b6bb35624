//! The SLAM system the service, `eval slam` and `bench slam` all run: the tracking frontend on
//! the caller's thread, the backend (features, edges, loop closure, pose graph) on a thread of
//! its own behind a bounded keyframe queue. While keyframes wait the frontend makes fewer
//! (ORB-SLAM3's local-mapping backpressure); when the queue is full it makes only those its
//! tracking needs and waits for room to hand them over, so the queue never grows without bound
//! and a backend that cannot keep up costs keyframes first and frames (skipped by the stage's
//! input) only then, never tracking.

use crate::backend::{Backend, BackendUpdate};
use crate::config::SlamConfig;
use crate::frontend::{Frontend, KeyframePressure, TrackOutput};
use crate::keyframes::KeyFrame;
use crate::mask::without_people;
use crate::system::FrameRecord;
use crate::{Result, SlamError};
use gs_core::{BBox, Intrinsics, Pose, RgbdFrame};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TryRecvError, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// When the frontend takes the backend's results.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BackendSync {
    /// Each keyframe is mapped before the next frame is tracked: results do not depend on
    /// timing (evaluation, replayed sequences).
    Lockstep,
    /// The backend runs beside the frontend and its results are applied when they are there
    /// (live drones).
    Free,
}

/// What the backend thread sends back per keyframe.
type Mapped = std::result::Result<BackendUpdate, String>;

/// One frame through [`ThreadedSlam::track`].
#[derive(Debug)]
pub struct Step {
    /// The frontend's answer for this frame.
    pub out: TrackOutput,
    /// The backend's results taken during this call, oldest first (already applied to the
    /// frontend).
    pub updates: Vec<BackendUpdate>,
    /// Backend errors reported during this call (the keyframe stays unmapped).
    pub errors: Vec<String>,
    /// Keyframes the backend will never map that this call found out about (it stopped).
    pub lost: u64,
}

/// The backend's results at the end of a run.
#[derive(Debug, Default)]
pub struct Drained {
    /// The results, oldest first (applied to the frontend).
    pub updates: Vec<BackendUpdate>,
    /// Backend errors.
    pub errors: Vec<String>,
    /// Keyframes still unmapped when the wait ended or the backend stopped (those a [`Step`]
    /// reported lost already are not counted again).
    pub missing: u64,
}

/// Frontend here, backend on its own thread.
pub struct ThreadedSlam {
    frontend: Frontend,
    cfg: SlamConfig,
    sync: BackendSync,
    /// `None` once the run is finished (the backend was joined).
    keyframes_tx: Option<SyncSender<KeyFrame>>,
    results_rx: Receiver<Mapped>,
    stop: Arc<AtomicBool>,
    /// Keyframes handed over, as the backend's thread reads it (how many wait behind the one
    /// it maps).
    queued: Arc<AtomicU64>,
    worker: Option<JoinHandle<Option<Backend>>>,
    /// Keyframes handed to the backend / results taken back.
    sent: u64,
    received: u64,
    backend_gone: bool,
    /// Unmapped keyframes already reported lost (in a [`Step`] or [`Drained`]).
    reported_lost: u64,
    /// Per-frame records for [`ThreadedSlam::trajectory`], when asked for.
    frames: Option<Vec<FrameRecord>>,
}

/// What the backend's thread is given.
struct BackendThread {
    keyframes: Receiver<KeyFrame>,
    results: mpsc::Sender<Mapped>,
    stop: Arc<AtomicBool>,
    queued: Arc<AtomicU64>,
    /// Waiting keyframes (this one included) from which it hurries.
    busy_from: u64,
}

fn run_backend(mut backend: Backend, t: BackendThread) -> Option<Backend> {
    let mut taken = 0u64;
    while let Ok(kf) = t.keyframes.recv() {
        if t.stop.load(Ordering::Relaxed) {
            return None;
        }
        taken += 1;
        let waiting = t.queued.load(Ordering::Acquire).saturating_sub(taken) + 1;
        // At least one behind it: in lockstep the queue only ever holds the keyframe being
        // mapped, so a replayed run (eval, bench slam) never hurries.
        let hurry = waiting >= t.busy_from.max(2);
        // A panic in one keyframe's mapping ends the backend (its state may be torn), never
        // the frontend's thread: the frontend sees the channel close.
        let out = match catch_unwind(AssertUnwindSafe(|| backend.add_keyframe_in(kf, hurry))) {
            Ok(r) => r.map_err(|e| e.to_string()),
            Err(_) => return None,
        };
        // A send only fails when the frontend side is gone.
        if t.results.send(out).is_err() {
            return None;
        }
    }
    Some(backend)
}

impl ThreadedSlam {
    /// A system for one camera; `name` names the backend's thread.
    pub fn new(
        cfg: &SlamConfig,
        intrinsics: &Intrinsics,
        sync: BackendSync,
        name: String,
    ) -> Result<Self> {
        let frontend = Frontend::new(cfg, intrinsics)?;
        let cap = cfg.threading.keyframe_queue.max(1);
        let (keyframes_tx, keyframes_rx) = mpsc::sync_channel(cap);
        // Unbounded back, but at most `cap` results are ever outstanding.
        let (results_tx, results_rx) = mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let queued = Arc::new(AtomicU64::new(0));
        let backend = Backend::new(cfg);
        let thread = BackendThread {
            keyframes: keyframes_rx,
            results: results_tx,
            stop: Arc::clone(&stop),
            queued: Arc::clone(&queued),
            busy_from: cfg.threading.busy_from as u64,
        };
        let nice = cfg.threading.backend_nice;
        let worker = std::thread::Builder::new()
            .name(name)
            .spawn(move || {
                gs_core::thread_nice(nice);
                run_backend(backend, thread)
            })
            .map_err(|e| SlamError::InvalidInput(format!("backend thread: {e}")))?;
        Ok(Self {
            frontend,
            cfg: cfg.clone(),
            sync,
            keyframes_tx: Some(keyframes_tx),
            results_rx,
            stop,
            queued,
            worker: Some(worker),
            sent: 0,
            received: 0,
            backend_gone: false,
            reported_lost: 0,
            frames: None,
        })
    }

    /// Keeps a record per frame so [`ThreadedSlam::trajectory`] can answer (evaluation; a
    /// live session stores each frame's reference instead).
    pub fn record_trajectory(mut self) -> Self {
        self.frames = Some(Vec::new());
        self
    }

    /// Keyframes handed to the backend and not mapped yet.
    pub fn waiting(&self) -> u64 {
        if self.backend_gone {
            0
        } else {
            self.sent - self.received
        }
    }

    /// Whether the backend thread has stopped (its keyframes are lost).
    pub fn backend_gone(&self) -> bool {
        self.backend_gone
    }

    /// Asks the backend to stop after its current keyframe (tests; dropping does it too).
    pub fn stop_backend(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    fn pressure(&self) -> KeyframePressure {
        let waiting = self.waiting() as usize;
        let t = &self.cfg.threading;
        if self.backend_gone || waiting < t.busy_from.max(1) {
            // A stopped backend maps nothing: keyframes still serve tracking.
            KeyframePressure::Idle
        } else if waiting >= t.keyframe_queue.max(1) {
            KeyframePressure::Full
        } else {
            KeyframePressure::Busy
        }
    }

    /// [`ThreadedSlam::track`] with the people in `people` (image boxes) left out: see
    /// [`crate::mask`].
    pub fn track_without_people(&mut self, frame: &RgbdFrame, people: &[BBox]) -> Result<Step> {
        if people.is_empty() {
            return self.track(frame);
        }
        let masked = without_people(frame, people, self.cfg.frontend.people_margin);
        self.track(&masked)
    }

    /// Tracks one frame: takes what the backend finished, tracks, and hands a new keyframe
    /// to the backend (in lockstep, waits for it to be mapped).
    pub fn track(&mut self, frame: &RgbdFrame) -> Result<Step> {
        let mut step_updates = Vec::new();
        let mut errors = Vec::new();
        self.take(&mut step_updates, &mut errors, None)?;
        self.frontend.set_keyframe_pressure(self.pressure());
        let out = self.frontend.track(frame)?;
        if let Some(rec) = &mut self.frames {
            rec.push(FrameRecord {
                seq: frame.seq,
                timestamp_ns: frame.timestamp_ns,
                state: out.state,
                reference: out.reference,
            });
        }
        if let Some(kf) = out.new_keyframe.clone() {
            self.send(kf);
            if self.sync == BackendSync::Lockstep {
                self.take(&mut step_updates, &mut errors, Some(Wait::All))?;
            }
        }
        Ok(Step {
            out,
            updates: step_updates,
            errors,
            lost: if self.backend_gone {
                self.report_lost()
            } else {
                0
            },
        })
    }

    /// Unmapped keyframes not reported lost yet; they count as reported from now on.
    fn report_lost(&mut self) -> u64 {
        let n = (self.sent - self.received).saturating_sub(self.reported_lost);
        self.reported_lost += n;
        n
    }

    fn send(&mut self, kf: KeyFrame) {
        let Some(tx) = &self.keyframes_tx else {
            return;
        };
        if self.backend_gone {
            // Counted as sent, so it is reported lost with the others.
            self.sent += 1;
            return;
        }
        // Counted before it can be taken, so the backend never sees fewer than wait.
        self.queued.fetch_add(1, Ordering::Release);
        match tx.try_send(kf) {
            Ok(()) => self.sent += 1,
            Err(TrySendError::Full(kf)) => {
                // A keyframe tracking needed while the queue is full: wait for room rather
                // than lose a graph node.
                match tx.send(kf) {
                    Ok(()) => self.sent += 1,
                    Err(_) => self.gone(),
                }
            }
            Err(TrySendError::Disconnected(_)) => self.gone(),
        }
    }

    /// The backend is gone with the keyframe just refused (counted as sent, so it is
    /// reported lost with the others).
    fn gone(&mut self) {
        self.sent += 1;
        self.backend_gone = true;
    }

    /// Takes results: without waiting (`None`), or until every keyframe sent is mapped.
    fn take(
        &mut self,
        updates: &mut Vec<BackendUpdate>,
        errors: &mut Vec<String>,
        wait: Option<Wait>,
    ) -> Result<()> {
        let first = updates.len();
        while !self.backend_gone && self.received < self.sent {
            let next = match wait {
                None => self.results_rx.try_recv().map_err(|e| match e {
                    TryRecvError::Empty => RecvTimeoutError::Timeout,
                    TryRecvError::Disconnected => RecvTimeoutError::Disconnected,
                }),
                Some(Wait::All) => self
                    .results_rx
                    .recv()
                    .map_err(|_| RecvTimeoutError::Disconnected),
                Some(Wait::Until(d)) => self
                    .results_rx
                    .recv_timeout(d.saturating_duration_since(Instant::now())),
            };
            match next {
                Ok(r) => {
                    self.received += 1;
                    match r {
                        Ok(u) => updates.push(u),
                        Err(e) => errors.push(e),
                    }
                }
                Err(RecvTimeoutError::Timeout) => break,
                Err(RecvTimeoutError::Disconnected) => self.backend_gone = true,
            }
        }
        self.apply(&mut updates[first..], errors)
    }

    /// Every update in order (a local window's optimisation moves only its own keyframes, so
    /// a later update does not replace an earlier one); non-finite poses are refused.
    fn apply(&mut self, updates: &mut [BackendUpdate], errors: &mut Vec<String>) -> Result<()> {
        for u in updates {
            if u.optimised
                .as_ref()
                .is_some_and(|poses| !poses.iter().all(|(_, p)| finite(p)))
            {
                errors.push("the backend gave non-finite poses: ignored".into());
                u.optimised = None;
            }
            self.frontend.apply_update(u)?;
        }
        Ok(())
    }

    /// Waits until `deadline` for the keyframes still being mapped (all of them with `None`).
    pub fn drain(&mut self, deadline: Option<Instant>) -> Result<Drained> {
        let mut d = Drained::default();
        let wait = deadline.map_or(Wait::All, Wait::Until);
        self.take(&mut d.updates, &mut d.errors, Some(wait))?;
        d.missing = self.report_lost();
        Ok(d)
    }

    /// Ends the run: maps what waits (up to `wait`), joins the backend and returns it (its
    /// keyframes, edges and loops), or `None` when it stopped or could not finish in time.
    pub fn finish(mut self, wait: Option<Duration>) -> Result<(Drained, Option<Backend>)> {
        let drained = self.drain(wait.map(|w| Instant::now() + w))?;
        if drained.missing > 0 {
            self.stop_backend();
        }
        self.keyframes_tx = None;
        let backend = self.worker.take().and_then(|w| w.join().ok().flatten());
        Ok((drained, backend))
    }

    /// Per recorded frame: timestamp and `T_world_cam` at the newest keyframe poses (`None`
    /// when lost; empty unless [`ThreadedSlam::record_trajectory`] was asked for).
    pub fn trajectory(&self) -> Vec<(i64, Option<Pose>)> {
        crate::system::trajectory(
            self.frames.as_deref().unwrap_or(&[]),
            self.frontend.keyframes(),
        )
    }
}

impl Drop for ThreadedSlam {
    fn drop(&mut self) {
        // The worker ends after its current keyframe (the channel closes with us); nobody
        // waits for it.
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// How long [`ThreadedSlam::take`] waits.
#[derive(Debug, Clone, Copy)]
enum Wait {
    /// Until every keyframe sent is mapped.
    All,
    /// Until this instant.
    Until(Instant),
}

/// Whether every component of a pose is finite.
pub fn finite(p: &Pose) -> bool {
    p.translation.vector.iter().all(|v| v.is_finite())
        && p.rotation.coords.iter().all(|v| v.is_finite())
}

#[cfg(test)]
#[path = "threaded_tests.rs"]
mod tests;
