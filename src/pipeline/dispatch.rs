//! The hand-over of a replay session (`wait_for_perception`): a thread that gives each
//! committed frame to every stage, waiting while a stage's input is full, and only then acks
//! it, so no stage skips a frame and the sender slows to perception's pace. The writer never
//! waits on it (an unbounded channel whose backlog the writer bounds), so stage results are
//! still stored while the hand-over waits.

use super::runner::{StageFrame, StageInput};
use super::writer::stored_ack;
use super::Shared;
use gs_core::{Detection2D, RgbdFrame};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::sync::Arc;

enum Msg {
    Frame {
        seq: u64,
        frame: Arc<RgbdFrame>,
        external: Arc<Vec<Detection2D>>,
    },
    /// Every frame was handed over: close the stages' inputs.
    Close,
}

/// The writer's side of the hand-over.
pub(super) struct Dispatcher {
    tx: mpsc::Sender<Msg>,
    backlog: Arc<AtomicUsize>,
}

impl Dispatcher {
    /// Starts the hand-over thread of a session over `stages`.
    pub(super) fn spawn(
        shared: Arc<Shared>,
        stages: Arc<Vec<StageInput>>,
    ) -> crate::Result<(Self, std::thread::JoinHandle<()>)> {
        let (tx, rx) = mpsc::channel();
        let backlog = Arc::new(AtomicUsize::new(0));
        let b = Arc::clone(&backlog);
        let id = shared
            .info
            .id
            .get(..8)
            .unwrap_or(&shared.info.id)
            .to_owned();
        let thread = std::thread::Builder::new()
            .name(format!("gs-handover-{id}"))
            .spawn(move || run(&shared, &stages, &rx, &b))
            .map_err(crate::Error::Io)?;
        Ok((Self { tx, backlog }, thread))
    }

    /// Frames handed to the thread and not yet acked.
    pub(super) fn backlog(&self) -> usize {
        self.backlog.load(Ordering::SeqCst)
    }

    /// Queues a committed frame; false when the thread is gone (the caller acks it then).
    pub(super) fn send(
        &self,
        seq: u64,
        frame: Arc<RgbdFrame>,
        external: Arc<Vec<Detection2D>>,
    ) -> bool {
        self.backlog.fetch_add(1, Ordering::SeqCst);
        let ok = self
            .tx
            .send(Msg::Frame {
                seq,
                frame,
                external,
            })
            .is_ok();
        if !ok {
            self.backlog.fetch_sub(1, Ordering::SeqCst);
        }
        ok
    }

    /// After the last frame: the thread closes the stages' inputs once it handed all over.
    pub(super) fn close(&self) -> bool {
        self.tx.send(Msg::Close).is_ok()
    }
}

fn run(shared: &Shared, stages: &[StageInput], rx: &mpsc::Receiver<Msg>, backlog: &AtomicUsize) {
    while let Ok(m) = rx.recv() {
        match m {
            Msg::Frame {
                seq,
                frame,
                external,
            } => {
                let has_depth = frame.depth.is_some();
                for s in stages.iter().filter(|s| has_depth || !s.needs_depth) {
                    // A stage that was turned off takes nothing; the others still wait.
                    s.offer_wait(StageFrame {
                        frame: Arc::clone(&frame),
                        external: Arc::clone(&external),
                    });
                }
                backlog.fetch_sub(1, Ordering::SeqCst);
                shared.resolve(seq, stored_ack(seq, shared.board.snapshot()));
            }
            Msg::Close => break,
        }
    }
    for s in stages {
        s.close();
    }
}
