//! One perception stage of a session on a thread of its own, reading the committed stream
//! through a bounded input with a stated policy, contained: an error skips the frame, a panic
//! turns the stage off for the session (reported to the writer), never the session itself.

use super::live::{LiveBoard, LiveParts};
use super::queue::{DropOldestQueue, Push};
use super::stage::{SessionInfo, Stage, StageContext, StageOptions};
use super::stages::build_stage;
use super::writer::{Late, StageResult, ToWriter};
use super::PipelineKind;
use gs_core::{Detection2D, RgbdFrame};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// A committed frame offered to a stage.
pub(super) struct StageFrame {
    /// The decoded frame.
    pub frame: Arc<RgbdFrame>,
    /// Boxes the drone sent with it.
    pub external: Arc<Vec<Detection2D>>,
}

/// What a stage's input does when the stage is behind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Policy {
    /// One frame waits; a newer one replaces it (2D, 3D).
    NewestWins,
    /// Every frame while the input has room; when full, every second waiting frame is
    /// skipped (SLAM: tracking needs small gaps between the frames it sees; jumping to the
    /// newest frame left gaps of 17 frames under load, each lost and relocalised at several
    /// times the cost, so the stage fell further behind).
    EveryFrameThenThinned(usize),
}

/// Where a stage comes from.
pub(super) enum Source {
    /// Built in its thread from the registry (building may load models).
    Kind(PipelineKind),
    /// Already built (tests).
    Given(Box<dyn Stage>),
}

/// The writer's handle on a stage: its input and what it takes.
pub(super) struct StageInput {
    /// The stage's name.
    pub name: &'static str,
    /// Colour-only frames are not offered to it (not counted as skipped).
    pub needs_depth: bool,
    policy: Policy,
    queue: Arc<DropOldestQueue<StageFrame>>,
}

impl StageInput {
    /// Offers a committed frame; returns how many frames the stage now skips for it.
    pub fn offer(&self, f: StageFrame) -> u64 {
        match self.policy {
            Policy::NewestWins => match self.queue.push(f) {
                Push::Evicted(_) => 1,
                Push::Queued | Push::Closed(_) => 0,
            },
            Policy::EveryFrameThenThinned(_) => match self.queue.push_thinning(f) {
                Ok(skipped) => skipped.len() as u64,
                Err(_) => 0,
            },
        }
    }

    /// Hands a committed frame over without skipping any: waits while the input is full
    /// (replay sessions). False when the stage is turned off.
    pub fn offer_wait(&self, f: StageFrame) -> bool {
        self.queue.push_wait(f).is_ok()
    }

    /// No more frames: the stage drains what waits, runs its finish hook and ends.
    pub fn close(&self) {
        self.queue.close();
    }
}

/// What every runner of a session shares.
#[derive(Clone)]
pub(super) struct RunnerEnv {
    /// The session.
    pub info: Arc<SessionInfo>,
    /// Where results go.
    pub tx: mpsc::Sender<ToWriter>,
    /// The newest live results and the SLAM poses by seq.
    pub board: Arc<LiveBoard>,
    /// How long the finish hook may wait at close.
    pub finish_wait: Duration,
    /// Capacity of the SLAM input.
    pub slam_queue_len: usize,
    /// Nice level of the 2D stage's thread.
    pub detector_nice: i32,
    /// What the server's configuration fixes for the stages.
    pub stage_options: StageOptions,
}

/// Starts the thread of one stage; returns its input and the thread.
pub(super) fn spawn(
    env: RunnerEnv,
    source: Source,
) -> crate::Result<(StageInput, std::thread::JoinHandle<()>)> {
    let (name, needs_depth, pose) = match &source {
        Source::Kind(k) => (k.as_str(), k.needs_depth(), *k == PipelineKind::Slam),
        Source::Given(s) => (s.name(), s.needs_depth(), s.live_parts().pose),
    };
    let policy = if pose {
        Policy::EveryFrameThenThinned(env.slam_queue_len.max(1))
    } else {
        Policy::NewestWins
    };
    let cap = match policy {
        Policy::NewestWins => 1,
        Policy::EveryFrameThenThinned(n) => n,
    };
    let queue = Arc::new(DropOldestQueue::new(cap));
    let q = Arc::clone(&queue);
    let id = env.info.id.get(..8).unwrap_or(&env.info.id).to_owned();
    let thread = std::thread::Builder::new()
        .name(format!("gs-{name}-{id}"))
        .spawn(move || run(&env, name, source, &q, policy == Policy::NewestWins))
        .map_err(crate::Error::Io)?;
    let input = StageInput {
        name,
        needs_depth,
        policy,
        queue,
    };
    Ok((input, thread))
}

/// The text of a panic's payload.
pub(super) fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_owned()
    }
}

fn build(info: &SessionInfo, source: Source, opts: StageOptions) -> Result<Box<dyn Stage>, String> {
    match source {
        Source::Given(s) => Ok(s),
        Source::Kind(k) => match catch_unwind(AssertUnwindSafe(|| build_stage(k, info, opts))) {
            Ok(Ok(Some(s))) => Ok(s),
            Ok(Ok(None)) => Err("not available in this build".into()),
            Ok(Err(e)) => Err(format!("could not start: {e}")),
            Err(p) => Err(format!("panicked while starting: {}", panic_message(&*p))),
        },
    }
}

/// Reports a failure and turns the stage off: what waits is dropped, nothing more comes.
fn turn_off(
    env: &RunnerEnv,
    name: &'static str,
    queue: &DropOldestQueue<StageFrame>,
    reason: String,
) {
    tracing::error!(session = %env.info.id, stage = name, "stage turned off: {reason}");
    crate::metrics::stage_failed(name);
    if name == PipelineKind::Slam.as_str() {
        // The 3D stage and the sightings stop waiting for SLAM's poses.
        env.board.slam_stopped();
    }
    queue.close();
    while queue.pop().is_some() {}
    // A closed writer means the session is gone; nothing is left to tell.
    let _ = env.tx.blocking_send(ToWriter::Failed {
        stage: name,
        reason,
    });
}

/// Runs a stage's thread; one that `yields` (takes the newest frame, may skip) runs at the
/// lower `detector_nice` priority so that under contention SLAM, for which a skipped frame
/// costs a harder alignment, keeps the CPU it needs.
fn run(
    env: &RunnerEnv,
    name: &'static str,
    source: Source,
    queue: &DropOldestQueue<StageFrame>,
    yields: bool,
) {
    let mut stage = match build(&env.info, source, env.stage_options) {
        Ok(s) => s,
        Err(reason) => return turn_off(env, name, queue, reason),
    };
    if yields && !gs_core::thread_nice(env.detector_nice) {
        tracing::debug!(stage = name, "could not lower the thread's priority");
    }
    let parts = stage.live_parts();
    while let Some(sf) = queue.pop() {
        let seq = sf.frame.seq;
        let mut ctx = StageContext::new(Arc::clone(&env.info));
        ctx.external = sf.external.as_ref().clone();
        // The join with SLAM by seq: there when SLAM already tracked this frame, else not.
        ctx.live.pose = env.board.pose_of(seq);
        ctx.slam = Some(Arc::clone(&env.board));
        ctx.live_seq = Some(seq);
        let t = Instant::now();
        let res = catch_unwind(AssertUnwindSafe(|| stage.process(&sf.frame, &mut ctx)));
        match res {
            Ok(Ok(())) => {
                crate::metrics::stage_latency(name, t.elapsed().as_secs_f64());
                if let (true, Some(live_seq)) = (parts != LiveParts::NONE, ctx.live_seq) {
                    env.board.update(live_seq, parts, &ctx.live);
                }
                let r = StageResult {
                    stage: name,
                    seq,
                    outputs: ctx.outputs,
                    events: ctx.events,
                };
                if env.tx.blocking_send(ToWriter::Output(Box::new(r))).is_err() {
                    return;
                }
            }
            Ok(Err(e)) => {
                // The stage looked at the frame and could not use it (too little depth, ...):
                // it counts as processed with no results, so the frame's stages and the
                // session's counts say so; the frame is stored and the stage goes on.
                crate::metrics::stage_error(name);
                tracing::warn!(session = %env.info.id, seq, "{e}");
                let r = StageResult {
                    stage: name,
                    seq,
                    outputs: Default::default(),
                    events: Vec::new(),
                };
                if env.tx.blocking_send(ToWriter::Output(Box::new(r))).is_err() {
                    return;
                }
            }
            Err(p) => {
                let reason = format!("panicked on frame {seq}: {}", panic_message(&*p));
                return turn_off(env, name, queue, reason);
            }
        }
    }
    finish(env, name, stage.as_mut());
}

/// Runs the stage's finish hook (bounded by `finish_wait`) and hands its results to the writer,
/// which stores them with the session's last stored frame.
fn finish(env: &RunnerEnv, name: &'static str, stage: &mut dyn Stage) {
    let mut ctx = StageContext::new(Arc::clone(&env.info));
    ctx.slam = Some(Arc::clone(&env.board));
    let res = catch_unwind(AssertUnwindSafe(|| {
        stage.finish_session(&mut ctx, env.finish_wait)
    }));
    match res {
        Ok(Ok(())) => {}
        // The frames are stored; only the late results are lost.
        Ok(Err(e)) => tracing::warn!(session = %env.info.id, "finishing: {e}"),
        Err(p) => {
            let reason = format!("panicked at close: {}", panic_message(&*p));
            tracing::error!(session = %env.info.id, stage = name, "{reason}");
            crate::metrics::stage_failed(name);
            return;
        }
    }
    if ctx.outputs == Default::default() && ctx.events.is_empty() {
        return;
    }
    let late = Box::new(Late {
        stage: name,
        outputs: ctx.outputs,
        events: ctx.events,
    });
    if env.tx.blocking_send(ToWriter::Late(late)).is_err() {
        tracing::error!(session = %env.info.id, "the store writer stopped: late stage results lost");
    }
}
