//! The `PIPELINE_MTDT_2D` stage: 2D people detection and tracking on each colour frame
//! (gs-mtdt's `Mtdt2d`), stored with the frame and sent live in the ack.

mod backfill;
pub mod skeletons;

use super::ground_locate::GroundLocator;
use crate::pipeline::events::SightingEvent;
use crate::pipeline::stage::{SessionInfo, Stage, StageContext, StageError};
use crate::pipeline::track_events::track_events_2d;
use crate::pipeline::PipelineKind;
use crate::proto;
use crate::store::{
    DetectionRecord, TrackKind, TrackState, TrackStateRecord, TrackStatus, TrackUpsert,
};
use backfill::{Backfill, BackfillKind, BackfillLog};
use gs_core::{BBox, Detection2D, RgbdFrame};
use gs_mtdt::frame_gap::{StreamClock, StreamPoint};
use gs_mtdt::report::DEFAULT_MAX_BRIDGED_GAP;
use gs_mtdt::tracker2d::TrackState as Tracked2d;
use gs_mtdt::{DetectorKind, Mtdt2d, Mtdt2dConfig, TrackEventKind};
use serde_json::json;
use skeletons::{Skeletons, SkeletonsConfig};
use std::collections::HashMap;

const STAGE: &str = "mtdt2d";
/// Track and detection kind stored for this stage.
const KIND: TrackKind = TrackKind::TwoD;
/// Source label of detections the drone sent with the frame.
pub const EXTERNAL_SOURCE: &str = "external";

/// Per-track bookkeeping for the stored track summaries.
#[derive(Debug, Clone, Copy)]
struct Span {
    first_seq: u64,
    last_seen: u64,
    length: u64,
}

/// The 2D detection and tracking stage of one session.
///
/// It runs the configured built-in detector until a frame arrives with the drone's own
/// boxes; from then on the session is tracked on the drone's boxes (a fresh tracker, since
/// mixing two detectors' boxes in one track would break its size model).
pub struct Mtdt2dStage {
    cfg: Mtdt2dConfig,
    mtdt: Mtdt2d,
    spans: HashMap<u64, Span>,
    backfill: BackfillLog,
    /// Places people on the ground for frames the 3D stage does not place (no depth, or
    /// no 3D pipeline in the session).
    ground: GroundLocator,
    runs_3d: bool,
    drone_id: String,
    /// Skeletons and postures of the confirmed people.
    skeletons: Skeletons,
    /// The frames skipped before each one processed: the tracker predicts across them.
    clock: StreamClock,
}

fn err(e: impl std::fmt::Display) -> StageError {
    StageError {
        stage: STAGE,
        message: e.to_string(),
    }
}

/// The drone's boxes as tracker detections (invalid boxes are dropped by the tracker side).
pub fn external_detections(boxes: &[proto::BoxDetection]) -> Vec<Detection2D> {
    boxes
        .iter()
        .map(|b| Detection2D {
            bbox: BBox::new(
                f64::from(b.left),
                f64::from(b.top),
                f64::from(b.width),
                f64::from(b.height),
            ),
            score: f64::from(b.confidence),
            source: EXTERNAL_SOURCE.into(),
        })
        .collect()
}

impl Mtdt2dStage {
    /// A stage with the session's chosen detector (default: motion + person cues).
    pub fn new(session: &SessionInfo) -> Result<Self, StageError> {
        let cfg = crate::pipeline::detector2d::config_for(session.detector_2d);
        Self::with_config(session, cfg)
    }

    /// A stage with an explicit configuration (a learned detector without its model falls
    /// back to motion + HOG with a warning).
    pub fn with_config(session: &SessionInfo, mut cfg: Mtdt2dConfig) -> Result<Self, StageError> {
        // The tracker's per-frame values hold at the drone's declared rate (0: not declared).
        let rate = f64::from(session.frame_rate);
        if rate.is_finite() && rate > 0.0 {
            cfg.tracker.frame_rate = Some(rate);
        }
        let (mtdt, cfg) = crate::pipeline::detector2d::build(cfg).map_err(err)?;
        Ok(Self {
            mtdt,
            cfg,
            spans: HashMap::new(),
            backfill: BackfillLog::new(DEFAULT_MAX_BRIDGED_GAP),
            ground: GroundLocator::new(session.intrinsics.clone(), session.gps_sigma_m),
            runs_3d: session.pipelines.contains(&PipelineKind::Mtdt3d),
            drone_id: session.drone_id.clone(),
            skeletons: Skeletons::new(
                SkeletonsConfig::default(),
                session.intrinsics.clone(),
                f64::from(session.frame_rate),
            ),
            clock: StreamClock::new(rate),
        })
    }

    /// Replaces the skeleton step (tests: another model or budget).
    pub fn with_skeletons(mut self, cfg: SkeletonsConfig, session: &SessionInfo) -> Self {
        self.skeletons = Skeletons::new(
            cfg,
            session.intrinsics.clone(),
            f64::from(session.frame_rate),
        );
        self
    }

    /// Switches to tracking on the drone's boxes, once.
    fn use_external(&mut self) -> Result<(), StageError> {
        if self.mtdt.config().detector == DetectorKind::External {
            return Ok(());
        }
        let cfg = Mtdt2dConfig {
            detector: DetectorKind::External,
            ..self.cfg.clone()
        };
        self.mtdt = Mtdt2d::new(cfg).map_err(err)?;
        self.spans.clear();
        self.backfill = BackfillLog::new(DEFAULT_MAX_BRIDGED_GAP);
        Ok(())
    }
}

/// The record of an earlier frame's state (stored with that frame's seq).
fn backfill_record(b: &Backfill) -> TrackStateRecord {
    let (state, predicted) = match b.kind {
        BackfillKind::Tentative => (TrackState::Tentative, false),
        BackfillKind::Bridged => (TrackState::Bridged, true),
    };
    TrackStateRecord {
        track_id: b.state.id.0,
        kind: KIND,
        bbox: Some(b.state.bbox),
        velocity: vec![b.state.velocity.0, b.state.velocity.1],
        head: None,
        head_map: None,
        state,
        predicted,
        keypoints: None,
        posture: None,
        head_pose: None,
        backfill_seq: Some(b.seq),
    }
}

fn live_track(t: &Tracked2d) -> proto::Track2D {
    proto::Track2D {
        id: t.id.0,
        left: t.bbox.x as f32,
        top: t.bbox.y as f32,
        width: t.bbox.w as f32,
        height: t.bbox.h as f32,
        vx: t.velocity.0 as f32,
        vy: t.velocity.1 as f32,
    }
}

impl Stage for Mtdt2dStage {
    fn name(&self) -> &'static str {
        STAGE
    }

    fn live_parts(&self) -> crate::pipeline::live::LiveParts {
        crate::pipeline::live::LiveParts::TRACKS
    }

    fn process(&mut self, frame: &RgbdFrame, ctx: &mut StageContext) -> Result<(), StageError> {
        if !ctx.external.is_empty() {
            self.use_external()?;
        }
        // Frames the stage skipped (busy) still passed on the stream's clock.
        let skipped = self.clock.take(StreamPoint {
            seq: frame.seq,
            timestamp_ns: frame.timestamp_ns,
        });
        self.mtdt.skip_frames(skipped);
        let out = self
            .mtdt
            .process(&frame.color, &ctx.external)
            .map_err(err)?;
        let confirmed: Vec<_> = out.confirmed().collect();
        let mut fresh = self.skeletons.run(frame, &confirmed);
        // Track changes for the event bus (published once the frame is stored).
        ctx.events.extend(track_events_2d(frame.seq, &out, |id| {
            self.skeletons.posture(id)
        }));
        for d in &out.detections {
            ctx.outputs.detections.push(DetectionRecord {
                kind: KIND,
                source: d.source.clone(),
                bbox: Some(d.bbox),
                position: None,
                confidence: d.score,
                attrs: json!({}),
            });
        }
        let seq = frame.seq;
        // People on frames the 3D stage places (depth, and a 3D pipeline) are left to it.
        let on_ground = (frame.depth.is_none() || !self.runs_3d) && self.ground.observe(frame);
        let earlier = self.backfill.push(seq, &out.tracks);
        ctx.outputs
            .track_states
            .extend(earlier.iter().map(backfill_record));
        for t in out.confirmed() {
            let seen = t.is_visible();
            // A new track's span starts at its first frame, whose states were just back-filled.
            let first_seq = self.backfill.first_seq(t.id.0).unwrap_or(seq);
            let span = self.spans.entry(t.id.0).or_insert(Span {
                first_seq,
                last_seen: seq,
                length: 0,
            });
            if seen {
                span.last_seen = seq;
            }
            span.length = span.last_seen.saturating_sub(span.first_seq) + 1;
            let state = if seen {
                TrackState::Visible
            } else {
                TrackState::Predicted
            };
            ctx.outputs.tracks.push(TrackUpsert {
                track_id: t.id.0,
                kind: KIND,
                status: if seen {
                    TrackStatus::Confirmed
                } else {
                    TrackStatus::Lost
                },
                first_seq: span.first_seq,
                last_seq: span.last_seen,
                length: span.length,
            });
            let est = fresh.remove(&t.id.0);
            let head_pose = est.as_ref().and_then(|e| e.head_pose.clone());
            ctx.outputs.track_states.push(TrackStateRecord {
                track_id: t.id.0,
                kind: KIND,
                bbox: Some(t.bbox),
                velocity: vec![t.velocity.0, t.velocity.1],
                head: head_pose.as_ref().map(|h| h.position),
                head_map: None,
                state,
                predicted: !seen,
                keypoints: est.map(|e| e.keypoints),
                posture: self.skeletons.posture(t.id.0),
                head_pose,
                backfill_seq: None,
            });
            ctx.live.tracks.push(live_track(t));
            if on_ground && seen {
                let b = [t.bbox.x, t.bbox.y, t.bbox.w, t.bbox.h];
                if let Some(at) = self.ground.locate(&b) {
                    let ev = SightingEvent {
                        drone_id: self.drone_id.clone(),
                        track_id: t.id.0,
                        seq,
                        at,
                        bbox: Some(t.bbox),
                        confidence: t.score,
                        age_s: 0.0,
                        taken_ns: Some(frame.timestamp_ns),
                        posture: self.skeletons.posture(t.id.0),
                    };
                    ctx.events.push(ev.to_stage_event());
                }
            }
        }
        for e in out
            .events
            .iter()
            .filter(|e| e.kind == TrackEventKind::Deleted)
        {
            // The span is kept: re-identification may give this id back to the same person,
            // whose track then continues with its first frame and length.
            self.skeletons.forget(e.id.0);
            if let Some(span) = self.spans.get(&e.id.0) {
                ctx.outputs.tracks.push(TrackUpsert {
                    track_id: e.id.0,
                    kind: KIND,
                    status: TrackStatus::Deleted,
                    first_seq: span.first_seq,
                    last_seq: span.last_seen,
                    length: span.length,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::PipelineKind;
    use gs_core::{ColorImage, Intrinsics};
    use std::sync::Arc;

    const W: u32 = 320;
    const H: u32 = 240;

    fn session() -> Arc<SessionInfo> {
        Arc::new(SessionInfo {
            id: "s".into(),
            drone_id: "d".into(),
            intrinsics: Intrinsics::kinect(),
            depth_scale: 1000.0,
            frame_rate: 10.0,
            pipelines: vec![PipelineKind::Mtdt2d],
            store_frames: false,
            detector_2d: None,
            wait_for_perception: false,
            gps_sigma_m: None,
        })
    }

    fn frame(seq: u64) -> RgbdFrame {
        RgbdFrame {
            seq,
            timestamp_ns: seq as i64 * 100_000_000,
            color: ColorImage::new(W, H, vec![90; (W * H * 3) as usize]).expect("image"),
            depth: None,
            pose_hint: None,
            gps: None,
            attitude: None,
            height_agl: None,
        }
    }

    fn boxes(seq: u64) -> Vec<proto::BoxDetection> {
        let s = seq as f32;
        vec![
            proto::BoxDetection {
                left: 10.0 + 3.0 * s,
                top: 50.0,
                width: 30.0,
                height: 80.0,
                confidence: 0.9,
            },
            proto::BoxDetection {
                left: 260.0 - 3.0 * s,
                top: 100.0,
                width: 30.0,
                height: 80.0,
                confidence: 0.8,
            },
        ]
    }

    #[test]
    fn frames_the_stage_skipped_pass_on_the_streams_clock() {
        let session = session();
        let mut stage = Mtdt2dStage::new(&session).expect("stage");
        let mut last = StageContext::new(session.clone());
        // Every frame at first, then every third one (a busy stage): 3 px a frame throughout.
        for seq in (1..=10).chain((13..=60).step_by(3)) {
            let mut ctx = StageContext::new(session.clone());
            ctx.external = external_detections(&boxes(seq));
            stage.process(&frame(seq), &mut ctx).expect("process");
            last = ctx;
        }
        // Per stream frame, not per processed one (9 px).
        assert_follow_the_boxes(&last, 58);
    }

    /// The live tracks after frame `seq` sit on its two boxes, moving 3 px a frame.
    fn assert_follow_the_boxes(last: &StageContext, seq: u64) {
        assert_eq!(last.live.tracks.len(), 2);
        let truth = external_detections(&boxes(seq));
        for t in &last.live.tracks {
            let b = BBox::new(t.left.into(), t.top.into(), t.width.into(), t.height.into());
            assert!(truth.iter().any(|d| d.bbox.iou(&b) > 0.7), "track {t:?}");
            assert!((t.vx.abs() - 3.0).abs() < 0.5, "velocity {t:?}");
        }
    }

    #[test]
    fn tracks_drone_boxes_and_stores_confirmed_tracks() {
        let session = session();
        let mut stage = Mtdt2dStage::new(&session).expect("stage");
        assert!(!stage.needs_depth(), "colour-only sessions are tracked");
        let mut last = StageContext::new(session.clone());
        let mut first_live = None;
        // Every stored state by (track, the seq of the frame it belongs to).
        let mut stored: HashMap<(u64, u64), TrackStateRecord> = HashMap::new();
        for seq in 1..=30 {
            let mut ctx = StageContext::new(session.clone());
            ctx.external = external_detections(&boxes(seq));
            stage.process(&frame(seq), &mut ctx).expect("process");
            assert_eq!(ctx.outputs.detections.len(), 2);
            assert!(ctx
                .outputs
                .detections
                .iter()
                .all(|d| d.kind == TrackKind::TwoD && d.source == EXTERNAL_SOURCE));
            if first_live.is_none() && !ctx.live.tracks.is_empty() {
                first_live = Some(seq);
            }
            for s in &ctx.outputs.track_states {
                let at = s.backfill_seq.unwrap_or(seq);
                assert!(at <= seq, "a state is stored for this or an earlier frame");
                let again = stored.insert((s.track_id, at), s.clone());
                assert!(again.is_none(), "one state per track and frame: {s:?}");
            }
            last = ctx;
        }
        let min_visible = stage.cfg.tracker.min_visible_count as u64;
        let confirmed_at = first_live.expect("tracks were confirmed");
        assert!(confirmed_at > 1 && confirmed_at <= min_visible + 2);
        assert_follow_the_boxes(&last, 30);
        let ids: Vec<u64> = last.live.tracks.iter().map(|t| t.id).collect();
        assert_ne!(ids[0], ids[1]);
        for u in &last.outputs.tracks {
            assert_eq!(u.kind, TrackKind::TwoD);
            assert_eq!(u.status, TrackStatus::Confirmed);
            assert_eq!(u.last_seq, 30);
            // The track's frames before its confirmation are part of it.
            assert_eq!(u.first_seq, 1);
            assert_eq!(u.length, 30);
        }
        // The frames before confirmation were stored late, each with its own seq and box.
        for id in &ids {
            for seq in 1..=30 {
                let s = stored.get(&(*id, seq)).expect("a state in every frame");
                let late = seq < confirmed_at;
                assert_eq!(s.backfill_seq.is_some(), late, "{s:?}");
                assert_eq!(
                    s.state,
                    if late {
                        TrackState::Tentative
                    } else {
                        TrackState::Visible
                    }
                );
                assert!(!s.predicted);
                let b = s.bbox.expect("box");
                let truth = external_detections(&boxes(seq));
                assert!(
                    truth.iter().any(|d| d.bbox.iou(&b) > 0.6),
                    "seq {seq}: {b:?}"
                );
            }
        }
        let st = &last.outputs.track_states;
        assert_eq!(st.len(), 2, "no late states once the tracks are confirmed");
        assert!(st
            .iter()
            .all(|s| !s.predicted && s.velocity.len() == 2 && s.head.is_none()));
    }

    #[test]
    fn predicts_through_a_gap_then_deletes_the_track() {
        let session = session();
        let mut stage = Mtdt2dStage::new(&session).expect("stage");
        for seq in 1..=20 {
            let mut ctx = StageContext::new(session.clone());
            ctx.external = external_detections(&boxes(seq)[..1]);
            stage.process(&frame(seq), &mut ctx).expect("process");
        }
        // The drone still sends boxes, just none of this person: the stage stays external.
        let far = proto::BoxDetection {
            left: 0.0,
            top: 0.0,
            width: 5.0,
            height: 5.0,
            confidence: 0.1,
        };
        let mut ctx = StageContext::new(session.clone());
        ctx.external = external_detections(&[far]);
        stage.process(&frame(21), &mut ctx).expect("process");
        let predicted: Vec<_> = ctx
            .outputs
            .track_states
            .iter()
            .filter(|s| s.predicted)
            .collect();
        assert_eq!(predicted.len(), 1, "{:?}", ctx.outputs.track_states);
        assert_eq!(predicted[0].state, TrackState::Predicted);
        assert!(ctx
            .outputs
            .tracks
            .iter()
            .any(|u| u.status == TrackStatus::Lost));
        let mut deleted = false;
        for seq in 22..60 {
            let mut ctx = StageContext::new(session.clone());
            ctx.external = external_detections(&[far]);
            stage.process(&frame(seq), &mut ctx).expect("process");
            deleted |= ctx
                .outputs
                .tracks
                .iter()
                .any(|u| u.status == TrackStatus::Deleted && u.last_seq == 20);
        }
        assert!(
            deleted,
            "a track invisible for too long is stored as deleted"
        );
    }
}
