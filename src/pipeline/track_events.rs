//! Track change events ("track" kind) of the 2D and 3D stages: the payload operators get
//! over SSE, built from the 2D tracker's own events or from 3D track states frame to frame.

use super::events::{EventBody, StageEvent};
use crate::store::{TrackKind, TrackState};
use gs_core::BBox;
use gs_mtdt::{FrameResult, TrackEventKind};
use serde::Serialize;
use std::collections::HashMap;

/// What happened to a track.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum TrackChange {
    /// The track was confirmed (first reported to operators).
    Created,
    /// A confirmed track was seen again.
    Updated,
    /// A confirmed track lost its detection (its box is now predicted).
    Lost,
    /// The track ended.
    Deleted,
}

impl From<TrackEventKind> for TrackChange {
    fn from(k: TrackEventKind) -> Self {
        match k {
            TrackEventKind::Created => Self::Created,
            TrackEventKind::Updated => Self::Updated,
            TrackEventKind::Lost => Self::Lost,
            TrackEventKind::Deleted => Self::Deleted,
        }
    }
}

/// Payload of a "track" event.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct TrackEvent {
    /// created, updated, lost or deleted.
    pub change: TrackChange,
    /// 2D (image tracks) or 3D (people in the camera frame).
    pub kind: TrackKind,
    /// The track's id (the same id as in /tracks, unique per session and kind).
    pub track_id: u64,
    /// The frame it happened in.
    pub seq: u64,
    /// Image box now (null for a deleted track, and for a 3D track not seen this frame).
    #[schema(value_type = Option<crate::store::BBoxDoc>)]
    pub bbox: Option<BBox>,
    /// Velocity: 2D pixels/frame, 3D metres/second (empty for a deleted track).
    pub velocity: Vec<f64>,
    /// 3D head position in the camera frame, metres (null for 2D tracks).
    pub head: Option<[f64; 3]>,
    /// visible, predicted (2D), tentative, occluded or lost (3D), deleted.
    pub state: TrackState,
    /// The person's latest posture from their skeleton (2D tracks; absent until known).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<crate::store::PostureDoc>)]
    pub posture: Option<gs_mtdt::posture::Posture>,
}

impl TrackEvent {
    fn into_stage(self) -> StageEvent {
        EventBody::Track(self)
    }
}

/// The events of one 2D frame, from the tracker's own events (confirmed tracks only).
pub fn track_events_2d(
    seq: u64,
    out: &FrameResult,
    posture: impl Fn(u64) -> Option<gs_mtdt::posture::Posture>,
) -> Vec<StageEvent> {
    out.events
        .iter()
        .map(|e| {
            let state = out.tracks.iter().find(|t| t.id == e.id);
            TrackEvent {
                change: e.kind.into(),
                kind: TrackKind::TwoD,
                track_id: e.id.0,
                seq,
                bbox: state.map(|t| t.bbox),
                velocity: state.map_or_else(Vec::new, |t| vec![t.velocity.0, t.velocity.1]),
                head: None,
                state: match state {
                    Some(t) if t.is_visible() => TrackState::Visible,
                    Some(_) => TrackState::Predicted,
                    None => TrackState::Deleted,
                },
                posture: posture(e.id.0),
            }
            .into_stage()
        })
        .collect()
}

/// One confirmed track as a stage reports it in a frame (for [`TrackChanges`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Observed {
    /// Track id.
    pub track_id: u64,
    /// Matched a detection this frame.
    pub visible: bool,
    /// Image box, if it has one this frame.
    pub bbox: Option<BBox>,
    /// Velocity.
    pub velocity: Vec<f64>,
    /// 3D head, camera frame.
    pub head: Option<[f64; 3]>,
    /// The stage's state of it.
    pub state: TrackState,
    /// The person's latest known posture.
    pub posture: Option<gs_mtdt::posture::Posture>,
}

/// Derives created/updated/lost/deleted from the confirmed tracks a stage reports frame by
/// frame, for trackers without events of their own (the 3D tracker): first report = created,
/// visible = updated, the first invisible frame = lost, no longer reported = deleted.
#[derive(Debug, Clone)]
pub struct TrackChanges {
    kind: TrackKind,
    /// Visible in the last frame, per live track.
    last: HashMap<u64, bool>,
    /// Tracks reported in the current frame.
    seen: Vec<u64>,
}

impl TrackChanges {
    /// A tracker of changes for tracks of `kind`.
    pub fn new(kind: TrackKind) -> Self {
        Self {
            kind,
            last: HashMap::new(),
            seen: Vec::new(),
        }
    }

    /// One track of this frame; returns its event, if its change is worth one.
    pub fn observe(&mut self, seq: u64, t: Observed) -> Option<StageEvent> {
        self.seen.push(t.track_id);
        let change = match self.last.insert(t.track_id, t.visible) {
            None => TrackChange::Created,
            Some(_) if t.visible => TrackChange::Updated,
            Some(true) => TrackChange::Lost,
            Some(false) => return None,
        };
        Some(
            TrackEvent {
                change,
                kind: self.kind,
                track_id: t.track_id,
                seq,
                bbox: t.bbox,
                velocity: t.velocity,
                head: t.head,
                state: t.state,
                posture: t.posture,
            }
            .into_stage(),
        )
    }

    /// Ends the frame: tracks not reported in it are deleted.
    pub fn finish(&mut self, seq: u64) -> Vec<StageEvent> {
        let seen = std::mem::take(&mut self.seen);
        let gone: Vec<u64> = self
            .last
            .keys()
            .filter(|id| !seen.contains(id))
            .copied()
            .collect();
        gone.into_iter()
            .map(|id| {
                self.last.remove(&id);
                TrackEvent {
                    change: TrackChange::Deleted,
                    kind: self.kind,
                    track_id: id,
                    seq,
                    bbox: None,
                    velocity: Vec::new(),
                    head: None,
                    state: TrackState::Deleted,
                    posture: None,
                }
                .into_stage()
            })
            .collect()
    }
}

/// A "created" event of a 2D track (test stages).
#[cfg(test)]
pub(crate) fn test_track_event(seq: u64, track_id: u64) -> StageEvent {
    EventBody::Track(TrackEvent {
        change: TrackChange::Created,
        kind: TrackKind::TwoD,
        track_id,
        seq,
        bbox: None,
        velocity: Vec::new(),
        head: None,
        state: TrackState::Visible,
        posture: None,
    })
}

/// A track event's JSON payload, as SSE serves it (tests).
#[cfg(test)]
fn payload_of(e: &StageEvent) -> serde_json::Value {
    let v = serde_json::to_value(e).expect("json");
    assert_eq!(v["kind"], "track", "{v}");
    v["payload"].clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(id: u64, visible: bool) -> Observed {
        Observed {
            track_id: id,
            visible,
            bbox: visible.then(|| BBox::new(1.0, 2.0, 3.0, 4.0)),
            velocity: vec![0.1, 0.0, 0.0],
            head: Some([0.0, -1.0, 3.0]),
            posture: None,
            state: if visible {
                TrackState::Visible
            } else {
                TrackState::Occluded
            },
        }
    }

    fn changes(evs: &[StageEvent]) -> Vec<(u64, String)> {
        evs.iter()
            .map(|e| {
                let p = payload_of(e);
                (
                    p["track_id"].as_u64().expect("id"),
                    p["change"].as_str().expect("change").to_string(),
                )
            })
            .collect()
    }

    #[test]
    fn derives_created_updated_lost_once_and_deleted() {
        let mut c = TrackChanges::new(TrackKind::ThreeD);
        let mut frame = |seq: u64, tracks: Vec<Observed>| {
            let mut evs: Vec<StageEvent> = tracks
                .into_iter()
                .filter_map(|t| c.observe(seq, t))
                .collect();
            evs.extend(c.finish(seq));
            changes(&evs)
        };
        assert_eq!(frame(1, vec![obs(7, true)]), vec![(7, "created".into())]);
        assert_eq!(frame(2, vec![obs(7, true)]), vec![(7, "updated".into())]);
        assert_eq!(frame(3, vec![obs(7, false)]), vec![(7, "lost".into())]);
        assert_eq!(frame(4, vec![obs(7, false)]), vec![], "lost is said once");
        assert_eq!(frame(5, vec![obs(7, true)]), vec![(7, "updated".into())]);
        assert_eq!(frame(6, vec![]), vec![(7, "deleted".into())]);
        assert_eq!(frame(7, vec![]), vec![], "deleted is said once");
    }

    #[test]
    fn payload_names_the_track_frame_and_box() {
        let mut c = TrackChanges::new(TrackKind::ThreeD);
        let e = c.observe(42, obs(3, true)).expect("created");
        let p = &payload_of(&e);
        assert_eq!(p["kind"], "3d");
        assert_eq!(p["seq"], 42);
        assert_eq!(p["bbox"]["x"], 1.0);
        assert_eq!(p["bbox"]["h"], 4.0);
        assert_eq!(p["head"][2], 3.0);
        assert_eq!(p["state"], "visible");
    }
}

#[cfg(test)]
mod tests_2d {
    use super::*;
    use gs_core::Detection2D;
    use gs_mtdt::{Mtdt2d, Mtdt2dConfig};

    #[test]
    fn real_2d_tracker_events_become_payloads() {
        let mut m = Mtdt2d::new(Mtdt2dConfig::external()).expect("tracker");
        let blank = gs_core::ColorImage::new(8, 8, vec![0; 8 * 8 * 3]).expect("image");
        let min = m.config().tracker.min_visible_count as u64;
        let mut seen: Vec<(u64, String, String)> = Vec::new();
        for seq in 1..=60u64 {
            // One person walking right for 20 frames, then gone.
            let dets: Vec<Detection2D> = (seq <= 20)
                .then(|| Detection2D {
                    bbox: BBox::new(10.0 + 2.0 * seq as f64, 40.0, 20.0, 50.0),
                    score: 1.0,
                    source: "test".into(),
                })
                .into_iter()
                .collect();
            let out = m.process(&blank, &dets).expect("process");
            for e in track_events_2d(seq, &out, |_| None) {
                let p = &payload_of(&e);
                assert_eq!(p["seq"], seq);
                assert_eq!(p["kind"], "2d");
                let change = p["change"].as_str().expect("change").to_string();
                if change != "deleted" {
                    assert!(p["bbox"]["w"].as_f64().expect("box") > 0.0, "{p}");
                    assert_eq!(p["velocity"].as_array().expect("v").len(), 2);
                }
                seen.push((seq, change, p["state"].as_str().expect("s").into()));
            }
        }
        assert_eq!(seen[0], (min + 1, "created".into(), "visible".into()));
        assert!(seen[1..]
            .iter()
            .take_while(|s| s.0 <= 20)
            .all(|s| s.1 == "updated"));
        let lost: Vec<_> = seen.iter().filter(|s| s.1 == "lost").collect();
        assert_eq!(lost.len(), 1);
        assert_eq!((lost[0].0, lost[0].2.as_str()), (21, "predicted"));
        let deleted: Vec<_> = seen.iter().filter(|s| s.1 == "deleted").collect();
        assert_eq!(deleted.len(), 1);
        assert_eq!(deleted[0].2, "deleted");
    }
}
