//! The `PIPELINE_SLAM` stage: gs-slam's `ThreadedSlam` (what `eval slam` and `bench slam`
//! run): the tracking frontend on the stage's thread, the backend (features, edges, loop
//! closure, pose-graph optimisation) on a thread of its own behind a bounded keyframe queue,
//! with fewer keyframes while it is behind. Each frame stores its pose, tracking state and
//! reference keyframe; a keyframe frame stores the keyframe (images now, SIFT features when
//! the backend sends them); the backend's edges and moved keyframe poses (a new map version)
//! are stored with the frame during which they arrive. At session close `finish_session`
//! drains the backend (bounded) so the last keyframes' edges and map version are stored too.
//! With `pipeline.slam_leave_out_people`, the people the drone or the 2D stage found are left
//! out of tracking (`slam_people`).

use super::slam_codec::{color_jpeg, depth_png, encode_features};
pub use super::slam_convert::{
    edge_kind_of, finite, pose_moved, stored_edge_kind, tracking_states, tum,
};
use super::slam_convert::{edge_record, proto_pose};
use super::slam_people::people_in;
use crate::metrics::{LOST_BACKEND_STOPPED, LOST_CLOSE_TIMEOUT};
use crate::pipeline::stage::{SessionInfo, Stage, StageContext, StageError, StageOptions};
use crate::store::{KeyframeFeatures, KeyframePose, KeyframeRecord, KeyframeRef};
use gs_core::Pose;
use gs_core::RgbdFrame;
use gs_slam::backend::BackendUpdate;
use gs_slam::{BackendSync, SlamConfig, ThreadedSlam, TrackingState};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

const STAGE: &str = "slam";
/// Characters of the session id in the backend thread's name.
const THREAD_ID_CHARS: usize = 8;

/// The SLAM stage of one session.
pub struct SlamStage {
    /// gs-slam's threaded system (the one `eval slam` and `bench slam` run).
    slam: ThreadedSlam,
    /// Per keyframe (gs-slam id = index), the pose last stored (at creation or in a map
    /// version) and the stored id: the seq of the frame it was made from, unique in the
    /// session even when a restarted server starts a new SLAM run on it.
    stored: Vec<(Pose, u64)>,
    session_id: String,
    /// The backend's stop has been logged.
    logged_gone: bool,
    /// When tracking leaves out people: the oldest 2D result used, in frames (`None` = off).
    people_max_age: Option<u64>,
}

fn err(e: impl std::fmt::Display) -> StageError {
    StageError {
        stage: STAGE,
        message: e.to_string(),
    }
}

impl SlamStage {
    /// A stage with the default configuration for `session`'s camera.
    pub fn new(session: &SessionInfo) -> Result<Self, StageError> {
        Self::with_options(session, StageOptions::default())
    }

    /// A stage with the default configuration and the server's stage options.
    pub fn with_options(session: &SessionInfo, opts: StageOptions) -> Result<Self, StageError> {
        let mut cfg = SlamConfig::default();
        cfg.frontend.leave_out_people = opts.slam_leave_out_people;
        Self::with_config(session, &cfg)
    }

    /// A stage with an explicit configuration. A session that waits for perception (a
    /// replayed sequence) maps each keyframe before the next frame, as `eval slam` does, so
    /// its map does not depend on timing; a live one lets the backend run beside it.
    pub fn with_config(session: &SessionInfo, cfg: &SlamConfig) -> Result<Self, StageError> {
        let sync = if session.wait_for_perception {
            BackendSync::Lockstep
        } else {
            BackendSync::Free
        };
        let id = session.id.get(..THREAD_ID_CHARS).unwrap_or(&session.id);
        let slam = ThreadedSlam::new(cfg, &session.intrinsics, sync, format!("gs-map-{id}"))
            .map_err(err)?;
        Ok(Self {
            slam,
            stored: Vec::new(),
            session_id: session.id.clone(),
            logged_gone: false,
            people_max_age: cfg
                .frontend
                .leave_out_people
                .then_some(cfg.frontend.people_max_age_frames),
        })
    }

    /// Keyframes handed off and not mapped yet (the `groundstation_slam_backend_backlog`
    /// gauge); bounded by `SlamConfig::threading`.
    pub fn waiting(&self) -> u64 {
        self.slam.waiting()
    }

    fn report_backlog(&self) {
        crate::metrics::slam_backlog(&self.session_id, self.waiting());
    }

    /// Waits (until `timeout` from now) for the backend to map every keyframe and puts its
    /// results into `ctx` like a frame would; for the end of a sequence (tests). False when
    /// it timed out or the backend stopped.
    pub fn finish(
        &mut self,
        ctx: &mut StageContext,
        timeout: Duration,
    ) -> Result<bool, StageError> {
        self.drain(ctx, timeout)?;
        Ok(self.waiting() == 0 && !self.slam.backend_gone())
    }

    /// Maps what waits within `wait` into `ctx`; logs what it could not wait for.
    fn drain(&mut self, ctx: &mut StageContext, wait: Duration) -> Result<(), StageError> {
        let d = self.slam.drain(Some(Instant::now() + wait)).map_err(err)?;
        self.absorb(d.updates, &d.errors, ctx);
        self.count_lost(d.missing);
        self.report_backlog();
        if d.missing > 0 && !self.slam.backend_gone() {
            tracing::warn!(
                session = %self.session_id,
                missing = d.missing,
                ?wait,
                "SLAM backend did not map the last keyframes in time: the stored map lacks them"
            );
        }
        Ok(())
    }

    /// Counts keyframes that will never be mapped, by why (the backend's stop logged once).
    fn count_lost(&mut self, n: u64) {
        if n == 0 {
            return;
        }
        if self.slam.backend_gone() {
            if !self.logged_gone {
                self.logged_gone = true;
                tracing::error!(
                    session = %self.session_id,
                    "SLAM backend stopped: tracking goes on, new keyframes are not mapped"
                );
            }
            crate::metrics::slam_keyframes_lost(LOST_BACKEND_STOPPED, n);
        } else {
            crate::metrics::slam_keyframes_lost(LOST_CLOSE_TIMEOUT, n);
        }
    }

    /// The backend's results into `ctx`: edges, features, and the keyframes their
    /// optimisations moved (a new map version), later updates over earlier ones.
    fn absorb(&mut self, updates: Vec<BackendUpdate>, errors: &[String], ctx: &mut StageContext) {
        for e in errors {
            tracing::warn!(session = %self.session_id, "SLAM backend: {e}");
        }
        // Merge with what an earlier call put into this frame (see `finish`).
        let mut changed: BTreeMap<u64, [f64; 7]> = ctx
            .outputs
            .slam
            .map_update
            .iter()
            .map(|k| (k.kf_id, k.pose))
            .collect();
        for u in updates {
            crate::metrics::slam_backend_timing(&u.timing);
            if u.loops > 0 {
                tracing::info!(session = %self.session_id, loops = u.loops, "SLAM loop closed");
            }
            ctx.outputs
                .edges
                .extend(u.edges.iter().filter_map(|e| edge_record(e, &self.stored)));
            if let Some((id, f)) = &u.features {
                if let Some((_, kf_id)) = self.stored.get(id.0 as usize) {
                    ctx.outputs.slam.keyframe_features.push(KeyframeFeatures {
                        kf_id: *kf_id,
                        features: encode_features(f),
                    });
                }
            }
            for (id, p) in u.optimised.iter().flatten() {
                let Some((old, kf_id)) = self.stored.get_mut(id.0 as usize) else {
                    continue;
                };
                if pose_moved(old, p) {
                    *old = *p;
                    changed.insert(*kf_id, tum(p));
                }
            }
        }
        ctx.outputs.slam.map_update = changed
            .into_iter()
            .map(|(kf_id, pose)| KeyframePose { kf_id, pose })
            .collect();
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
        let people = self
            .people_max_age
            .map_or_else(Vec::new, |age| people_in(frame.seq, ctx, age));
        let step = self
            .slam
            .track_without_people(frame, &people)
            .map_err(err)?;
        self.count_lost(step.lost);
        let mut out = step.out;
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
        let (state, ack_state) = tracking_states(out.state);
        ctx.outputs.tracking_state = Some(state);
        ctx.live.tracking = ack_state;
        ctx.outputs.pose = out.pose.as_ref().map(tum);
        ctx.live.pose = out.pose.as_ref().map(proto_pose);
        // Registered before the backend's results: in lockstep they include this keyframe's.
        if let Some(kf) = &out.new_keyframe {
            if self.stored.len() as u64 == kf.id.0 {
                self.stored.push((kf.pose, frame.seq));
            }
        }
        self.absorb(step.updates, &step.errors, ctx);
        ctx.outputs.slam.reference = out.reference.and_then(|(id, rel)| {
            Some(KeyframeRef {
                kf_id: self.stored.get(id.0 as usize)?.1,
                relative: tum(&rel),
            })
        });
        // A diverged keyframe went to the backend (its ids stay the frontend's) but the
        // store never sees a non-finite pose.
        if let Some(kf) = out.new_keyframe.filter(|_| !diverged) {
            // The keyframe row (pose, images) is written with its frame so an acknowledged
            // keyframe is stored even if the backend never answers; its features follow from
            // the backend (`absorb`) unless the frontend extracted them itself.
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
        }
        Ok(())
    }
}

#[cfg(test)]
#[path = "slam_tests.rs"]
mod tests;
