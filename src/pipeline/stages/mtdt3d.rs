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
use gs_mtdt::people3d::{
    FrameDetections, People3d, People3dConfig, TrackState3d, TrackStatus, Visibility,
};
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
        Ok(Self {
            chain: People3d::new(cfg).map_err(err)?,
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
        })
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
            let tracks = self.chain.track(&r.item.det, Some(&r.pose));
            let at = FrameAt {
                seq: r.seq,
                timestamp_ns: r.item.timestamp_ns,
                gps: r.item.gps,
                world: Some(r.pose),
                // A pose SLAM gave is the frame's; otherwise the sightings ask SLAM again
                // (they leave a skipped frame's people out once aligned).
                local: match r.source {
                    PoseSource::Slam => LocalPose::Known(Some(r.pose)),
                    PoseSource::Interpolated | PoseSource::Held => LocalPose::Slam,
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
                backfill_seq,
            });
            let o = Observed {
                track_id: t.id.0,
                visible: seen,
                bbox,
                velocity: arr(&t.velocity).to_vec(),
                head: Some(arr(&t.head)),
                state,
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
            let tracks = self.chain.track(&det, odometry.as_ref());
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
mod tests {
    use super::*;
    use crate::pipeline::stages::slam_convert::proto_pose;
    use gs_sim::{SimConfig, Simulator};
    use std::sync::Arc;

    /// A 30 fps session over `sim`'s camera running `pipelines`.
    fn session_of(sim: &Simulator, pipelines: Vec<PipelineKind>) -> Arc<SessionInfo> {
        Arc::new(SessionInfo {
            id: "s".into(),
            drone_id: "d".into(),
            intrinsics: sim.config().intrinsics.clone(),
            depth_scale: sim.config().depth_scale,
            frame_rate: 30.0,
            pipelines,
            store_frames: false,
            detector_2d: None,
            wait_for_perception: false,
            gps_sigma_m: None,
        })
    }

    #[test]
    fn stores_3d_detections_and_tracks_and_sends_live_people() {
        let sim = Simulator::new(SimConfig::people_crossing()).expect("sim");
        let session = session_of(&sim, vec![PipelineKind::Mtdt3d]);
        let mut stage = Mtdt3dStage::new(&session).expect("stage");
        assert!(stage.needs_depth());
        let mut last = StageContext::new(session.clone());
        for i in 60..70 {
            let f = sim.render(i).expect("render");
            let mut ctx = StageContext::new(session.clone());
            stage.process(&f.frame, &mut ctx).expect("process");
            assert!(ctx
                .outputs
                .detections
                .iter()
                .all(|d| d.kind == TrackKind::ThreeD));
            last = ctx;
        }
        let truth = sim.render(69).expect("render").people;
        assert!(!last.outputs.detections.is_empty());
        assert!(!last.live.people.is_empty());
        for p in &last.live.people {
            let head = Vector3::new(p.x, p.y, p.z);
            let near = truth
                .iter()
                .any(|t| (Vector3::from(t.head_cam) - head).norm() < 0.3);
            assert!(near, "live person {} at {head:?} matches no one", p.id);
        }
        let st = &last.outputs.track_states;
        assert!(st
            .iter()
            .all(|s| s.kind == TrackKind::ThreeD && s.head.is_some() && s.velocity.len() == 3));
        assert!(
            st.iter().all(|s| s.head_map.is_none()),
            "no SLAM pose, no map frame"
        );
    }

    /// The stage runs exactly what `eval people3d` measures: the same frames through the
    /// stage and through gs-mtdt's `People3d` chain give the same validated tracks.
    #[test]
    fn the_stage_and_the_eval_chain_give_the_same_tracks() {
        let sim = Simulator::new(SimConfig::people_crossing()).expect("sim");
        let session = Arc::new(SessionInfo {
            id: "s".into(),
            drone_id: "d".into(),
            intrinsics: sim.config().intrinsics.clone(),
            depth_scale: sim.config().depth_scale,
            frame_rate: sim.config().fps as f32,
            pipelines: vec![PipelineKind::Mtdt3d],
            store_frames: false,
            detector_2d: None,
            wait_for_perception: false,
            gps_sigma_m: None,
        });
        let mut cfg = People3dConfig::default();
        cfg.tracker.frame_rate = sim.config().fps;
        let mut chain = People3d::new(cfg).expect("chain");
        let mut stage = Mtdt3dStage::new(&session).expect("stage");
        let mut compared = 0;
        for i in 40..70 {
            let f = sim.render(i).expect("render").frame;
            let mut ctx = StageContext::new(session.clone());
            stage.process(&f, &mut ctx).expect("stage");
            let depth = f.depth.as_ref().expect("depth");
            let (_, tracks) = chain
                .process(depth, Some(&f.color), &session.intrinsics)
                .expect("chain");
            let want: Vec<(u64, [f64; 3])> = tracks
                .iter()
                .filter(|t| t.status == TrackStatus::Validated)
                .map(|t| (t.id.0, arr(&t.head)))
                .collect();
            let got: Vec<(u64, [f64; 3])> = ctx
                .outputs
                .track_states
                .iter()
                .map(|s| (s.track_id, s.head.expect("head")))
                .collect();
            assert_eq!(got, want, "frame {i}");
            compared += got.len();
        }
        assert!(compared > 0, "no validated track to compare");
    }

    #[test]
    fn heads_are_given_in_the_map_frame_when_slam_set_the_pose() {
        let sim = Simulator::new(SimConfig::people_crossing()).expect("sim");
        let session = session_of(&sim, vec![PipelineKind::Slam, PipelineKind::Mtdt3d]);
        let mut stage = Mtdt3dStage::new(&session).expect("stage");
        let mut last = None;
        for i in 60..70 {
            let f = sim.render(i).expect("render");
            let mut ctx = StageContext::new(session.clone());
            // A map whose origin is not the camera's: the simulator's exact pose, then
            // shifted and turned, so an identity mistake cannot pass.
            let shift = Isometry3::from_parts(
                Translation3::new(4.0, -2.0, 0.5),
                UnitQuaternion::from_euler_angles(0.0, 0.0, 1.2),
            );
            let pose = shift * f.pose;
            ctx.live.pose = Some(proto_pose(&pose));
            stage.process(&f.frame, &mut ctx).expect("process");
            for s in &ctx.outputs.track_states {
                let head = Vector3::from(s.head.expect("head"));
                let map = Vector3::from(s.head_map.expect("head_map with a pose"));
                let want = (pose * Point3::from(head)).coords;
                assert!((map - want).norm() < 1e-9, "{map:?} vs {want:?}");
            }
            last = Some((ctx, shift, f.people));
        }
        let (ctx, shift, truth) = last.expect("frames");
        assert!(!ctx.live.people.is_empty());
        for p in &ctx.live.people {
            let h = p.head_map.as_ref().expect("live head_map");
            let map = Vector3::new(h.tx, h.ty, h.tz);
            // Each live person sits on a true person's head in the (shifted) world frame.
            let near = truth.iter().any(|t| {
                let world = (shift * Point3::from(Vector3::from(t.head_world))).coords;
                (world - map).norm() < 0.3
            });
            assert!(near, "live person {} at {map:?} is on no one", p.id);
        }
    }

    /// Issue 13's moving drone: a person standing still while the camera arcs around keeps
    /// one id and one place when the stage tracks in the drone's world, which is its
    /// odometry (pose hints) without SLAM and SLAM's poses, arriving `slam_lag` frames after
    /// the 3D stage saw the frame, with it.
    fn still_person_keeps_one_id(slam_lag: Option<u64>) {
        let sim = Simulator::new(SimConfig::validation_arc()).expect("sim");
        let pipelines = match slam_lag {
            Some(_) => vec![PipelineKind::Slam, PipelineKind::Mtdt3d],
            None => vec![PipelineKind::Mtdt3d],
        };
        let session = session_of(&sim, pipelines);
        let board = Arc::new(crate::pipeline::live::LiveBoard::default());
        // Person 3 of validation_arc stands still at (0.8, 1.4).
        const STILL: u64 = 3;
        let mut stage = Mtdt3dStage::new(&session).expect("stage");
        let mut ids = std::collections::BTreeMap::<u64, usize>::new();
        let mut places = Vec::new();
        let (mut late, mut states) = (0, 0);
        let frames: Vec<_> = (0..sim.len()).step_by(2).collect();
        let mut poses = std::collections::HashMap::new();
        for (n, &i) in frames.iter().enumerate() {
            let mut f = sim.render(i).expect("render");
            f.frame.seq = i as u64 + 1;
            poses.insert(f.frame.seq, f.pose);
            let mut ctx = StageContext::new(session.clone());
            match slam_lag {
                None => f.frame.pose_hint = Some(f.pose),
                Some(lag) => {
                    // SLAM's pose of the frame `lag` frames back arrives now.
                    if let Some(&j) = n.checked_sub(lag as usize).and_then(|k| frames.get(k)) {
                        let live = crate::pipeline::stage::LiveResults {
                            pose: Some(proto_pose(&poses[&(j as u64 + 1)])),
                            ..Default::default()
                        };
                        board.update(j as u64 + 1, crate::pipeline::live::LiveParts::POSE, &live);
                    }
                    ctx.slam = Some(board.clone());
                }
            }
            let truth = f
                .people
                .iter()
                .find(|p| p.id == STILL && p.visibility > 0.5)
                .map(|t| Vector3::from(t.head_world));
            stage.process(&f.frame, &mut ctx).expect("process");
            for s in ctx.outputs.track_states.iter().filter(|s| !s.predicted) {
                let seq = s.backfill_seq.unwrap_or(f.frame.seq);
                late += usize::from(s.backfill_seq.is_some());
                states += 1;
                let map = Vector3::from(s.head_map.expect("head_map"));
                let head = Vector3::from(s.head.expect("head"));
                // head stays in the camera frame, head_map is its place in the world, each
                // with the pose of the state's own frame.
                let want = (poses[&seq] * Point3::from(head)).coords;
                assert!((map - want).norm() < 1e-6, "{map:?} vs {want:?}");
                if let Some(at) = truth {
                    if (map - at).xy().norm() < 0.3 {
                        *ids.entry(s.track_id).or_default() += 1;
                        places.push(map);
                    }
                }
            }
        }
        if let Some(lag) = slam_lag {
            // Every state came `lag` frames after its frame, stored against its own frame.
            assert!(lag == 0 || late == states, "{late} of {states} states late");
        }
        let seen: usize = ids.values().sum();
        assert!(seen >= 40, "the still person was tracked on {seen} frames");
        let (main, n) = ids.iter().max_by_key(|(_, n)| **n).expect("tracked");
        assert!(
            *n * 10 >= seen * 9,
            "one id ({main}) on {n} of {seen} frames: {ids:?}"
        );
        let mean = places.iter().sum::<Vector3<f64>>() / places.len() as f64;
        let spread = places
            .iter()
            .map(|p| (p - mean).xy().norm())
            .fold(0.0, f64::max);
        assert!(spread < 0.2, "the still person's head_map moved {spread} m");
    }

    #[test]
    fn a_person_standing_still_keeps_one_id_and_place_while_the_drone_flies() {
        still_person_keeps_one_id(None);
    }

    /// With SLAM the frame waits for SLAM's pose (here 3 frames late) and is tracked in the
    /// map frame, its states stored against their own frame.
    #[test]
    fn with_slam_people_are_tracked_in_the_map_once_slams_pose_of_their_frame_comes() {
        still_person_keeps_one_id(Some(3));
    }
}
