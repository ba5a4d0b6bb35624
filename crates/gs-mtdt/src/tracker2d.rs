//! 2D multi-target tracker (thesis Ch. 4): a constant-velocity Kalman filter per track on the
//! box centre, Hungarian assignment with a cost of non-assignment, and the thesis's track
//! management (age, total visible count, consecutive invisible count).

use crate::assign::assign;
use crate::kalman::{ConstantVelocityKalman, KalmanParams};
use gs_core::{BBox, Detection2D, TrackId};
use nalgebra::{DMatrix, Vector2};
use serde::{Deserialize, Serialize};

/// How a detection's cost against a track is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CostKind {
    /// MATLAB's Kalman `distance` on the centre (the thesis).
    Mahalanobis,
    /// Mahalanobis plus a penalty for poor overlap with the predicted box.
    MahalanobisIou,
}

/// Tracker parameters; `Default` is the thesis's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrackerConfig {
    /// Kalman noises of the centre.
    pub kalman: KalmanParams,
    /// Cost of leaving a track and a detection unassigned.
    pub cost_of_non_assignment: f64,
    /// Cost function.
    pub cost: CostKind,
    /// Weight of `1 - IoU` in the `MahalanobisIou` cost.
    pub iou_weight: f64,
    /// Delete a track after this many consecutive invisible frames.
    pub invisible_for_too_long: u32,
    /// Tracks younger than this are deleted when rarely visible.
    pub age_threshold: u32,
    /// Minimum visible fraction of young tracks.
    pub min_visibility: f64,
    /// A track is confirmed (reported) once seen in more than this many frames.
    pub min_visible_count: u32,
    /// Weight of a new detection's size in the smoothed box size (1 = take it).
    pub size_smoothing: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            kalman: KalmanParams::default(),
            cost_of_non_assignment: 20.0,
            cost: CostKind::Mahalanobis,
            iou_weight: 10.0,
            invisible_for_too_long: 20,
            age_threshold: 8,
            min_visibility: 0.6,
            min_visible_count: 8,
            size_smoothing: 1.0,
        }
    }
}

/// One track's state after a frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackState {
    /// Track id, unique per tracker.
    pub id: TrackId,
    /// Box: the matched detection's size around the filtered centre, or the prediction.
    pub bbox: BBox,
    /// Centre velocity, pixels per frame.
    pub velocity: (f64, f64),
    /// Frames since creation.
    pub age: u32,
    /// Frames with a matched detection.
    pub total_visible: u32,
    /// Consecutive frames without a detection.
    pub consecutive_invisible: u32,
    /// Seen in more than `min_visible_count` frames (reported to operators).
    pub confirmed: bool,
    /// Score of the matched detection (0 when predicted).
    pub score: f64,
}

impl TrackState {
    /// True when a detection was matched this frame (false: the box is predicted).
    pub fn is_visible(&self) -> bool {
        self.consecutive_invisible == 0
    }
}

/// A change in a confirmed track, for the operator's event stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackEventKind {
    /// The track was confirmed.
    Created,
    /// A confirmed track was matched again.
    Updated,
    /// A confirmed track lost its detection (now predicted).
    Lost,
    /// A confirmed track was deleted.
    Deleted,
}

/// A track event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrackEvent {
    /// Which track.
    pub id: TrackId,
    /// What happened.
    pub kind: TrackEventKind,
}

#[derive(Debug, Clone)]
struct Track {
    id: TrackId,
    kf: ConstantVelocityKalman<2>,
    size: (f64, f64),
    age: u32,
    total_visible: u32,
    consecutive_invisible: u32,
    confirmed: bool,
    score: f64,
}

impl Track {
    fn bbox(&self) -> BBox {
        let c = self.kf.position();
        BBox::new(
            c[0] - self.size.0 / 2.0,
            c[1] - self.size.1 / 2.0,
            self.size.0,
            self.size.1,
        )
    }

    fn state(&self) -> TrackState {
        let v = self.kf.velocity();
        TrackState {
            id: self.id,
            bbox: self.bbox(),
            velocity: (v[0], v[1]),
            age: self.age,
            total_visible: self.total_visible,
            consecutive_invisible: self.consecutive_invisible,
            confirmed: self.confirmed,
            score: if self.consecutive_invisible == 0 {
                self.score
            } else {
                0.0
            },
        }
    }
}

fn centre(b: &BBox) -> Vector2<f64> {
    let (x, y) = b.center();
    Vector2::new(x, y)
}

/// The 2D tracker.
#[derive(Debug, Clone)]
pub struct Tracker2d {
    cfg: TrackerConfig,
    tracks: Vec<Track>,
    next_id: u64,
}

impl Tracker2d {
    /// An empty tracker; ids start at 1.
    pub fn new(cfg: TrackerConfig) -> Self {
        Self {
            cfg,
            tracks: Vec::new(),
            next_id: 1,
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &TrackerConfig {
        &self.cfg
    }

    /// Boxes the live tracks are predicted at in the next frame (without advancing them).
    pub fn predicted_boxes(&self) -> Vec<BBox> {
        self.tracks
            .iter()
            .map(|t| {
                let mut kf = t.kf.clone();
                let c = kf.predict();
                BBox::new(
                    c[0] - t.size.0 / 2.0,
                    c[1] - t.size.1 / 2.0,
                    t.size.0,
                    t.size.1,
                )
            })
            .collect()
    }

    /// Cost of pairing each track (row, already predicted) with each detection (column).
    fn cost_matrix(&self, dets: &[Detection2D]) -> DMatrix<f64> {
        DMatrix::from_fn(self.tracks.len(), dets.len(), |t, d| {
            let tr = &self.tracks[t];
            let mut c = tr.kf.distance(&centre(&dets[d].bbox));
            if self.cfg.cost == CostKind::MahalanobisIou {
                c += self.cfg.iou_weight * (1.0 - tr.bbox().iou(&dets[d].bbox));
            }
            c
        })
    }

    /// Runs one frame: predicts, assigns `detections`, updates, deletes and creates tracks.
    /// Returns every live track's state and the events of confirmed tracks.
    pub fn update(&mut self, detections: &[Detection2D]) -> (Vec<TrackState>, Vec<TrackEvent>) {
        let dets: Vec<&Detection2D> = detections.iter().filter(|d| d.bbox.is_valid()).collect();
        let dets: Vec<Detection2D> = dets.into_iter().cloned().collect();
        for t in &mut self.tracks {
            t.kf.predict();
        }
        let a = assign(&self.cost_matrix(&dets), self.cfg.cost_of_non_assignment);
        let mut events = Vec::new();
        let alpha = self.cfg.size_smoothing.clamp(0.0, 1.0);
        for &(ti, di) in &a.matches {
            let t = &mut self.tracks[ti];
            let d = &dets[di];
            t.kf.correct(&centre(&d.bbox));
            t.size = (
                alpha * d.bbox.w + (1.0 - alpha) * t.size.0,
                alpha * d.bbox.h + (1.0 - alpha) * t.size.1,
            );
            t.age += 1;
            t.total_visible += 1;
            t.consecutive_invisible = 0;
            t.score = d.score;
            if !t.confirmed && t.total_visible > self.cfg.min_visible_count {
                t.confirmed = true;
                events.push(TrackEvent {
                    id: t.id,
                    kind: TrackEventKind::Created,
                });
            } else if t.confirmed {
                events.push(TrackEvent {
                    id: t.id,
                    kind: TrackEventKind::Updated,
                });
            }
        }
        for &ti in &a.unassigned_tracks {
            let t = &mut self.tracks[ti];
            t.age += 1;
            t.consecutive_invisible += 1;
            if t.confirmed && t.consecutive_invisible == 1 {
                events.push(TrackEvent {
                    id: t.id,
                    kind: TrackEventKind::Lost,
                });
            }
        }
        let cfg = &self.cfg;
        self.tracks.retain(|t| {
            let visibility = t.total_visible as f64 / t.age.max(1) as f64;
            let lost = (t.age < cfg.age_threshold && visibility < cfg.min_visibility)
                || t.consecutive_invisible >= cfg.invisible_for_too_long;
            if lost && t.confirmed {
                events.push(TrackEvent {
                    id: t.id,
                    kind: TrackEventKind::Deleted,
                });
            }
            !lost
        });
        for &di in &a.unassigned_detections {
            let d = &dets[di];
            self.tracks.push(Track {
                id: TrackId(self.next_id),
                kf: ConstantVelocityKalman::new(centre(&d.bbox), cfg.kalman),
                size: (d.bbox.w, d.bbox.h),
                age: 1,
                total_visible: 1,
                consecutive_invisible: 0,
                confirmed: false,
                score: d.score,
            });
            self.next_id += 1;
        }
        (self.tracks.iter().map(Track::state).collect(), events)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(x: f64, y: f64) -> Detection2D {
        Detection2D {
            bbox: BBox::new(x, y, 20.0, 50.0),
            score: 1.0,
            source: "test".into(),
        }
    }

    #[test]
    fn confirmed_after_more_than_min_visible_frames() {
        let mut tr = Tracker2d::new(TrackerConfig::default());
        for f in 1..=9u32 {
            let (states, events) = tr.update(&[det(10.0 + f as f64, 10.0)]);
            assert_eq!(states.len(), 1);
            assert_eq!(states[0].confirmed, f > 8, "frame {f}");
            assert_eq!(
                events.iter().any(|e| e.kind == TrackEventKind::Created),
                f == 9
            );
        }
    }

    #[test]
    fn deleted_after_twenty_invisible_frames() {
        let mut tr = Tracker2d::new(TrackerConfig::default());
        for f in 0..10 {
            tr.update(&[det(100.0 + f as f64, 50.0)]);
        }
        let mut deleted_at = None;
        for k in 1..=25u32 {
            let (states, events) = tr.update(&[]);
            if k == 1 {
                assert!(events.iter().any(|e| e.kind == TrackEventKind::Lost));
            }
            if events.iter().any(|e| e.kind == TrackEventKind::Deleted) {
                assert!(states.is_empty());
                deleted_at = Some(k);
                break;
            }
            assert_eq!(states[0].consecutive_invisible, k);
        }
        assert_eq!(deleted_at, Some(20));
    }

    #[test]
    fn young_rarely_visible_track_is_deleted() {
        let mut tr = Tracker2d::new(TrackerConfig::default());
        tr.update(&[det(10.0, 10.0)]); // age 1, visible 1
        let (states, _) = tr.update(&[]); // age 2, visible 1: 0.5 < 0.6 -> deleted
        assert!(states.is_empty());
        // A track seen 2 of 3 frames (0.67) survives.
        let mut tr = Tracker2d::new(TrackerConfig::default());
        tr.update(&[det(10.0, 10.0)]);
        tr.update(&[det(11.0, 10.0)]);
        let (states, _) = tr.update(&[]);
        assert_eq!(states.len(), 1);
    }

    #[test]
    fn far_detection_starts_a_new_track() {
        let mut tr = Tracker2d::new(TrackerConfig::default());
        for f in 0..5 {
            tr.update(&[det(10.0 + f as f64, 10.0)]);
        }
        let (states, _) = tr.update(&[det(400.0, 300.0)]);
        assert_eq!(states.len(), 2);
        assert_eq!(states[0].consecutive_invisible, 1);
        assert_eq!(states[1].id, TrackId(2));
    }

    #[test]
    fn keeps_ids_through_a_short_occlusion() {
        let mut tr = Tracker2d::new(TrackerConfig::default());
        // Two people walking towards each other on separate rows; B hidden for 5 frames.
        let mut ids_a = Vec::new();
        let mut ids_b = Vec::new();
        for f in 0..40 {
            let a = det(50.0 + 4.0 * f as f64, 100.0);
            let b = det(300.0 - 4.0 * f as f64, 200.0);
            let hidden = (15..20).contains(&f);
            let dets = if hidden { vec![a] } else { vec![a, b] };
            let (states, _) = tr.update(&dets);
            for s in states.iter().filter(|s| s.is_visible()) {
                if (s.bbox.center().1 - 125.0).abs() < 10.0 {
                    ids_a.push(s.id);
                } else {
                    ids_b.push(s.id);
                }
            }
        }
        ids_a.dedup();
        ids_b.dedup();
        assert_eq!(ids_a.len(), 1, "{ids_a:?}");
        assert_eq!(ids_b.len(), 1, "{ids_b:?}");
        assert_ne!(ids_a[0], ids_b[0]);
    }
}
