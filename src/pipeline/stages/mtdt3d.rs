//! The `PIPELINE_MTDT_3D` stage: 3D people detection and tracking on each RGB-D frame with
//! gs-mtdt's `People3d` chain (the same one `eval people3d` and `bench people3d` run), stored
//! with the frame and sent live in the acks.

use super::geo_locate::GeoLocator;
use super::map_frame::{Around, MapFrameJoin, PoseSource, Ready};
use super::sighting_join::{Candidate, LocalPose, SightingJoin};
use crate::pipeline::events::SightingEvent;
use crate::pipeline::live::SlamResult;
use crate::pipeline::stage::{SessionInfo, Stage, StageContext, StageError};
use crate::pipeline::track_events::{Observed, TrackChanges};
use crate::pipeline::PipelineKind;
use crate::proto;
use crate::store::{self, DetectionRecord, TrackKind, TrackState, TrackStateRecord, TrackUpsert};
use gs_core::{Intrinsics, RgbdFrame};
use gs_geo::AlignConfig;
use gs_mtdt::frame_gap::{StreamClock, StreamPoint};
use gs_mtdt::people3d::{
    FrameDetections, People3d, People3dConfig, TrackState3d, TrackStatus, Visibility,
};
use gs_mtdt::posture::Posture;
use gs_mtdt::skeleton::{PoseNet, SkeletonConfig, MODEL_FILE};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde_json::json;
use std::collections::HashMap;

const STAGE: &str = "mtdt3d";
/// How often the close waits for SLAM's last poses are checked.
const FINISH_POLL: std::time::Duration = std::time::Duration::from_millis(20);

/// Per-track bookkeeping for the stored track summaries.
#[derive(Debug, Clone, Copy)]
struct Span {
    first_seq: u64,
    last_seen: u64,
    length: u64,
    /// gs-mtdt confirmed the track as a person on some frame (validated, matched, not at a
    /// place where a person-height object stood).
    confirmed: bool,
}

/// A state the chain saw but did not confirm as a person this frame (new, or at a place
/// where a non-person stood): stored and served marked so, never as a live person.
const TENTATIVE: TrackState = TrackState::Tentative;

/// The stored state of a 3D track's visibility.
fn visibility_state(v: Visibility) -> TrackState {
    match v {
        Visibility::Visible => TrackState::Visible,
        Visibility::Occluded => TrackState::Occluded,
        Visibility::Lost => TrackState::Lost,
    }
}

/// The 3D people stage of one session.
pub struct Mtdt3dStage {
    chain: People3d,
    intrinsics: Intrinsics,
    spans: HashMap<u64, Span>,
    /// Track changes for the event bus.
    changes: TrackChanges,
    /// Where people are on Earth (sessions with GPS), once their frame's pose is known.
    geo: SightingJoin,
    /// The local map people are placed in: SLAM's when the session runs it, else the drone's
    /// pose hints (mixing the two would break the GPS alignment).
    uses_slam: bool,
    /// The newest frame processed.
    last_seq: u64,
    /// The newest pose hint (sessions without SLAM): the frame people are tracked in.
    odometry: Option<Isometry3<f64>>,
    /// With SLAM: frames detected, waiting for SLAM's pose to be tracked in its map.
    map_frame: MapFrameJoin<Held>,
    /// Each track's latest known posture.
    postures: HashMap<u64, Posture>,
    /// The frames skipped before each one tracked: the tracker predicts across them.
    clock: StreamClock,
}

/// The pose network that finds sitting and lying people among the low clusters, or `None`
/// (with a warning naming the fetch command) when its model is missing or the skeleton
/// budget (`GS_SKELETON_BUDGET`) is 0: then only standing people are found.
pub(crate) fn low_people_net() -> Option<PoseNet> {
    if super::mtdt2d::skeletons::budget_from_env() <= 0.0 {
        return None;
    }
    let cfg = SkeletonConfig {
        model: crate::pipeline::detector2d::models_dir().join(MODEL_FILE),
        ..SkeletonConfig::default()
    };
    match PoseNet::new(cfg) {
        Ok(n) => Some(n),
        Err(e) => {
            tracing::warn!("3D people: sitting and lying people are not looked for: {e}");
            None
        }
    }
}

fn err(e: impl std::fmt::Display) -> StageError {
    StageError {
        stage: STAGE,
        message: e.to_string(),
    }
}

impl Mtdt3dStage {
    /// A stage with the default (thesis) configuration for `session`'s camera.
    pub fn new(session: &SessionInfo) -> Result<Self, StageError> {
        Self::with_config(session, People3dConfig::default())
    }

    /// A stage with an explicit configuration.
    pub fn with_config(session: &SessionInfo, mut cfg: People3dConfig) -> Result<Self, StageError> {
        if session.frame_rate > 0.0 {
            cfg.tracker.frame_rate = session.frame_rate as f64;
        }
        let mut chain = People3d::new(cfg).map_err(err)?;
        chain.set_pose_net(low_people_net());
        Ok(Self {
            chain,
            intrinsics: session.intrinsics.clone(),
            spans: HashMap::new(),
            changes: TrackChanges::new(TrackKind::ThreeD),
            geo: SightingJoin::new(
                GeoLocator::new(
                    session
                        .gps_sigma_m
                        .map_or_else(AlignConfig::default, AlignConfig::for_gps_sigma),
                ),
                session.drone_id.clone(),
            ),
            uses_slam: session.pipelines.contains(&PipelineKind::Slam),
            last_seq: 0,
            odometry: None,
            map_frame: MapFrameJoin::default(),
            postures: HashMap::new(),
            clock: StreamClock::new(f64::from(session.frame_rate)),
        })
    }

    /// Tracks a frame's people (in `pose`'s world, or the camera frame), first telling the
    /// tracker how many frames of the stream went by since the last one it tracked.
    fn track(
        &mut self,
        seq: u64,
        timestamp_ns: i64,
        det: &FrameDetections,
        pose: Option<&Isometry3<f64>>,
    ) -> Vec<TrackState3d> {
        let skipped = self.clock.take(StreamPoint { seq, timestamp_ns });
        self.chain.tracker.skip_frames(skipped);
        self.chain.track(det, pose)
    }
}

/// What a frame waiting for SLAM's pose keeps: its people, fix and time.
#[derive(Debug)]
struct Held {
    timestamp_ns: i64,
    gps: Option<gs_core::GeoFix>,
    det: FrameDetections,
}

/// The frame a set of tracks belongs to and the frame they were tracked in.
struct FrameAt {
    seq: u64,
    timestamp_ns: i64,
    gps: Option<gs_core::GeoFix>,
    /// T_world_cam the tracker predicts in (`None`: the camera frame).
    world: Option<Isometry3<f64>>,
    /// How the sightings find the frame's pose.
    local: LocalPose,
}

/// Stores the frame's 3D detections (camera frame) with the frame.
fn push_detections(ctx: &mut StageContext, det: &FrameDetections) {
    for p in &det.people {
        let cues: serde_json::Map<String, serde_json::Value> = p
            .cues
            .named()
            .into_iter()
            .map(|(k, v)| (k.to_string(), json!(v)))
            .collect();
        ctx.outputs.detections.push(DetectionRecord {
            kind: TrackKind::ThreeD,
            source: "people3d".into(),
            bbox: Some(p.bbox),
            position: Some(arr(&p.head)),
            confidence: p.confidence,
            attrs: json!({
                "centroid": arr(&p.centroid),
                "height": p.height,
                "cues": cues,
            }),
        });
    }
}

impl Mtdt3dStage {
    /// Tracks the frames SLAM has given a pose, in the map frame; `now` is the frame being
    /// processed (states of other frames are stored against their own).
    fn track_ready(&mut self, ready: Vec<Ready<Held>>, now: u64, ctx: &mut StageContext) {
        ctx.live_seq = None;
        for r in ready {
            let tracks = self.track(r.seq, r.item.timestamp_ns, &r.item.det, Some(&r.pose));
            let at = FrameAt {
                seq: r.seq,
                timestamp_ns: r.item.timestamp_ns,
                gps: r.item.gps,
                world: Some(r.pose),
                // A pose SLAM gave, or one between two it gave close by, is the frame's: a
                // live SLAM that falls behind skips frames, and their people are placed too.
                // Otherwise the sightings ask SLAM again (they leave a skipped frame's people
                // out once aligned rather than place them at the drone).
                local: match r.source {
                    PoseSource::Slam | PoseSource::Interpolated => LocalPose::Known(Some(r.pose)),
                    PoseSource::Held => LocalPose::Slam,
                },
            };
            self.emit(&at, now, &r.item.det, tracks, ctx);
            ctx.live_seq = Some(r.seq);
        }
    }

    /// Stores, sends live and queues for placing on Earth the validated tracks of frame
    /// `at.seq` (processed while frame `now` is).
    fn emit(
        &mut self,
        at: &FrameAt,
        now: u64,
        det: &FrameDetections,
        mut tracks: Vec<TrackState3d>,
        ctx: &mut StageContext,
    ) {
        // Heads and velocities in the camera frame as always; `head_map` in the local map.
        let mut heads_map = HashMap::new();
        if let Some(w) = &at.world {
            let cam = w.inverse();
            for t in &mut tracks {
                heads_map.insert(t.id.0, t.head);
                t.head = (cam * Point3::from(t.head)).coords;
                t.velocity = cam.rotation * t.velocity;
            }
        }
        let backfill_seq = (at.seq != now).then_some(at.seq);
        let mut candidates = Vec::new();
        ctx.live.people.clear();
        // A track the tracker no longer reports is gone for good (ids are not reused): its
        // span and posture go with it, so a long flight's maps stay the size of its live
        // tracks.
        let live = |id: &u64| tracks.iter().any(|t| t.id.0 == *id);
        self.postures.retain(|id, _| live(id));
        self.spans.retain(|id, _| live(id));
        for t in tracks {
            if t.status != TrackStatus::Validated {
                continue;
            }
            let seen = t.detection.is_some();
            let span = self.spans.entry(t.id.0).or_insert(Span {
                first_seq: at.seq,
                last_seen: at.seq,
                length: 0,
                confirmed: false,
            });
            span.confirmed |= t.confirmed;
            if seen {
                span.last_seen = at.seq;
            }
            // The frames from the first to the last detection (as the 2D stage counts).
            span.length = span.last_seen.saturating_sub(span.first_seq) + 1;
            let head_map = heads_map.get(&t.id.0).copied();
            let status = match t.visibility {
                Visibility::Lost => store::TrackStatus::Lost,
                _ if span.confirmed => store::TrackStatus::Confirmed,
                _ => store::TrackStatus::Tentative,
            };
            // Per frame: a seen state the chain did not confirm is tentative.
            let state = if seen && !t.confirmed {
                TENTATIVE
            } else {
                visibility_state(t.visibility)
            };
            let bbox = t.detection.map(|d| det.people[d].bbox);
            if let Some(p) = t.detection.and_then(|d| det.people[d].posture) {
                self.postures.insert(t.id.0, p);
            }
            let posture = self.postures.get(&t.id.0).copied();
            ctx.outputs.tracks.push(TrackUpsert {
                track_id: t.id.0,
                kind: TrackKind::ThreeD,
                status,
                first_seq: span.first_seq,
                last_seq: span.last_seen,
                length: span.length,
            });
            ctx.outputs.track_states.push(TrackStateRecord {
                track_id: t.id.0,
                kind: TrackKind::ThreeD,
                bbox,
                velocity: arr(&t.velocity).to_vec(),
                head: Some(arr(&t.head)),
                head_map: head_map.as_ref().map(arr),
                state,
                predicted: !seen,
                keypoints: None,
                posture,
                head_pose: None,
                backfill_seq,
            });
            let o = Observed {
                track_id: t.id.0,
                visible: seen,
                bbox,
                velocity: arr(&t.velocity).to_vec(),
                head: Some(arr(&t.head)),
                state,
                posture,
            };
            ctx.events.extend(self.changes.observe(at.seq, o));
            // The live people are the confirmed ones (a tentative track is not yet a person).
            let person = t.visibility != Visibility::Lost && span.confirmed && state != TENTATIVE;
            if let (true, Some(d)) = (person, t.detection) {
                candidates.push(Candidate {
                    track_id: t.id.0,
                    head_cam: t.head,
                    bbox,
                    confidence: det.people[d].confidence,
                    posture,
                });
            }
            if person {
                ctx.live.people.push(proto::Person3D {
                    id: t.id.0,
                    x: t.head.x,
                    y: t.head.y,
                    z: t.head.z,
                    vx: t.velocity.x,
                    vy: t.velocity.y,
                    vz: t.velocity.z,
                    state: t.visibility.as_str().into(),
                    head_map: head_map.map(|h| proto::Pose {
                        tx: h.x,
                        ty: h.y,
                        tz: h.z,
                        qw: 1.0,
                        ..Default::default()
                    }),
                });
            }
        }
        ctx.events.extend(self.changes.finish(at.seq));
        self.geo
            .push(at.seq, at.timestamp_ns, at.gps, at.local, candidates);
    }
}

/// T_world_cam from the ack's pose, if SLAM gave one.
pub(super) fn pose_of(p: &proto::Pose) -> Isometry3<f64> {
    let q = UnitQuaternion::from_quaternion(Quaternion::new(p.qw, p.qx, p.qy, p.qz));
    Isometry3::from_parts(Translation3::new(p.tx, p.ty, p.tz), q)
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl Stage for Mtdt3dStage {
    fn name(&self) -> &'static str {
        STAGE
    }

    fn live_parts(&self) -> crate::pipeline::live::LiveParts {
        crate::pipeline::live::LiveParts::PEOPLE
    }

    fn needs_depth(&self) -> bool {
        true
    }

    fn process(&mut self, frame: &RgbdFrame, ctx: &mut StageContext) -> Result<(), StageError> {
        let Some(depth) = frame.depth.as_ref() else {
            return Ok(());
        };
        self.last_seq = self.last_seq.max(frame.seq);
        if self.uses_slam {
            // People are detected now; the frame is tracked in SLAM's map once SLAM has made
            // something of it (map_frame), so a person standing still stays still.
            let det = self
                .chain
                .detector
                .detect(depth, Some(&frame.color), &self.intrinsics)
                .map_err(err)?;
            push_detections(ctx, &det);
            self.map_frame.push(
                frame.seq,
                Held {
                    timestamp_ns: frame.timestamp_ns,
                    gps: frame.gps,
                    det,
                },
            );
            // The runner's join: SLAM may have tracked this very frame already.
            let current = ctx.live.pose;
            let slam = |s: u64| match current {
                Some(p) if s == frame.seq => SlamResult::Tracked(p),
                _ => slam_result(ctx, s),
            };
            let ready = self
                .map_frame
                .ready(frame.seq, slam, |s| slam_around(ctx, s), false);
            self.track_ready(ready, frame.seq, ctx);
        } else {
            // Without SLAM, the drone's odometry (pose hints) is the tracking frame: a person
            // standing still stays still while the drone flies and turns, so a track lost
            // behind the turn is not given to whoever appears where it was in the image. A
            // frame without a hint keeps the last one (the drone is taken to hold still).
            self.odometry = frame.pose_hint.or(self.odometry);
            let odometry = self.odometry;
            let det = self
                .chain
                .detector
                .detect(depth, Some(&frame.color), &self.intrinsics)
                .map_err(err)?;
            let tracks = self.track(frame.seq, frame.timestamp_ns, &det, odometry.as_ref());
            push_detections(ctx, &det);
            let at = FrameAt {
                seq: frame.seq,
                timestamp_ns: frame.timestamp_ns,
                gps: frame.gps,
                world: odometry,
                local: LocalPose::Known(frame.pose_hint),
            };
            self.emit(&at, frame.seq, &det, tracks, ctx);
        }
        let placed = self.geo.drain(frame.seq, |s| slam_result(ctx, s), false);
        ctx.events
            .extend(placed.iter().map(SightingEvent::to_stage_event));
        Ok(())
    }

    fn finish_session(
        &mut self,
        ctx: &mut StageContext,
        wait: std::time::Duration,
    ) -> Result<(), StageError> {
        // SLAM finishes its last frames on its own thread: wait for their poses (bounded),
        // then place what still waits as without a pose.
        let deadline = std::time::Instant::now() + wait;
        loop {
            let flush = std::time::Instant::now() >= deadline;
            let ready = self.map_frame.ready(
                self.last_seq,
                |s| slam_result(ctx, s),
                |s| slam_around(ctx, s),
                flush,
            );
            // Stored with the session's last frame: each state says its own frame.
            self.track_ready(ready, u64::MAX, ctx);
            if self.map_frame.pending() == 0 || flush {
                break;
            }
            std::thread::sleep(FINISH_POLL);
        }
        loop {
            let placed = self
                .geo
                .drain(self.last_seq, |s| slam_result(ctx, s), false);
            ctx.events
                .extend(placed.iter().map(SightingEvent::to_stage_event));
            if self.geo.pending() == 0 || std::time::Instant::now() >= deadline {
                break;
            }
            std::thread::sleep(FINISH_POLL);
        }
        let placed = self.geo.drain(self.last_seq, |s| slam_result(ctx, s), true);
        ctx.events
            .extend(placed.iter().map(SightingEvent::to_stage_event));
        Ok(())
    }
}

/// The tracked SLAM poses around frame `seq` (none outside a running session).
fn slam_around(ctx: &StageContext, seq: u64) -> Around {
    let Some(board) = ctx.slam.as_ref() else {
        return (None, None);
    };
    let (a, b) = board.tracked_around(seq);
    (
        a.map(|(s, p)| (s, pose_of(&p))),
        b.map(|(s, p)| (s, pose_of(&p))),
    )
}

/// What SLAM made of frame `seq` (nothing to wait for outside a running session).
fn slam_result(ctx: &StageContext, seq: u64) -> SlamResult {
    ctx.slam
        .as_ref()
        .map_or(SlamResult::Never, |b| b.slam_result(seq))
}

#[cfg(test)]
#[path = "mtdt3d_tests.rs"]
mod tests;
