//! 2D multi-target tracker (thesis Ch. 4): a constant-velocity Kalman filter per track on the
//! box centre, Hungarian assignment with a cost of non-assignment, and the thesis's track
//! management (age, total visible count, consecutive invisible count).

use crate::appearance::{AppearanceCost, Histogram};
use crate::assign::{assign, strongest};
use crate::kalman::{ConstantVelocityKalman, KalmanParams};
use crate::reid::{LostTracks, ReidConfig};
use crate::weak::{match_weak, WeakConfig};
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

/// Default [`TrackerConfig::max_detections`]: the door's limit of drone boxes per frame.
pub const DEFAULT_MAX_DETECTIONS: usize = 1000;
/// Default [`TrackerConfig::min_noise_scale`].
pub const DEFAULT_MIN_NOISE_SCALE: f64 = 0.01;
/// Default [`TrackerConfig::max_tracks`].
pub const DEFAULT_MAX_TRACKS: usize = 1000;
/// Frame rate (frames/s) the thesis's per-frame motion noise and deletion age were set at:
/// PETS09-S2L1 as it reaches the service (vtest.avi declares 10 frames/s).
pub const REFERENCE_FPS: f64 = 10.0;

/// Tracker parameters; `Default` is the thesis's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrackerConfig {
    /// Kalman noises of the centre.
    pub kalman: KalmanParams,
    /// Person height (pixels) the `kalman` noises are meant for: a track born on a shorter
    /// box gets every noise scaled by the squared ratio (at least `min_noise_scale`), since
    /// a person a tenth the size moves and jitters a tenth as many pixels. `None`: the same
    /// noises for every size (the thesis's).
    pub noise_ref_height_px: Option<f64>,
    /// Lower bound of the noise scale.
    pub min_noise_scale: f64,
    /// Cost of leaving a track and a detection unassigned.
    pub cost_of_non_assignment: f64,
    /// Cost function.
    pub cost: CostKind,
    /// Weight of `1 - IoU` in the `MahalanobisIou` cost.
    pub iou_weight: f64,
    /// Delete a track after this many consecutive invisible frames (at [`REFERENCE_FPS`]).
    pub invisible_for_too_long: u32,
    /// The stream's frame rate, frames/s (`None`: the per-frame values as set). The motion
    /// noise is rescaled so that a coasting track grows as uncertain per second as at
    /// [`REFERENCE_FPS`] (a random walk: position variance x reference / rate; velocity in
    /// pixels per frame, white acceleration: x (reference / rate)^3), and
    /// `invisible_for_too_long` is kept as a time. At the thesis's per-frame noise a track
    /// coasting 0.7 s at 30 frames/s grew so uncertain (MATLAB's distance adds ln of it) that
    /// the person reappearing at its prediction started a new identity.
    pub frame_rate: Option<f64>,
    /// Tracks younger than this are deleted when rarely visible.
    pub age_threshold: u32,
    /// Minimum visible fraction of young tracks.
    pub min_visibility: f64,
    /// A track is confirmed (reported) once seen in more than this many frames.
    pub min_visible_count: u32,
    /// Weight of a new detection's size in the smoothed box size (1 = take it).
    pub size_smoothing: f64,
    /// Colour appearance in the association cost (used when histograms are given).
    pub appearance: AppearanceCost,
    /// Re-identification of recently deleted tracks by appearance.
    pub reid: ReidConfig,
    /// Weak detections (see [`Tracker2d::update_with_weak`]) matched to the tracks left.
    pub weak: WeakConfig,
    /// Detections associated per frame; beyond it the highest-scoring are kept (the
    /// assignment costs memory in the square of detections plus tracks).
    pub max_detections: usize,
    /// Live tracks at most; detections left unmatched beyond it start none.
    pub max_tracks: usize,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            kalman: KalmanParams::default(),
            noise_ref_height_px: None,
            min_noise_scale: DEFAULT_MIN_NOISE_SCALE,
            cost_of_non_assignment: 20.0,
            cost: CostKind::Mahalanobis,
            iou_weight: 10.0,
            invisible_for_too_long: 20,
            frame_rate: None,
            age_threshold: 8,
            min_visibility: 0.6,
            min_visible_count: 8,
            size_smoothing: 1.0,
            appearance: AppearanceCost::default(),
            reid: ReidConfig::default(),
            weak: WeakConfig::default(),
            max_detections: DEFAULT_MAX_DETECTIONS,
            max_tracks: DEFAULT_MAX_TRACKS,
        }
    }
}

impl TrackerConfig {
    /// The Kalman noises and deletion age at `frame_rate` (the values as set without one).
    pub fn at_frame_rate(&self) -> (KalmanParams, u32) {
        match self.frame_rate {
            Some(f) if f.is_finite() && f > 0.0 => {
                let r = REFERENCE_FPS / f;
                let [pos, vel] = self.kalman.motion_noise;
                let kalman = KalmanParams {
                    motion_noise: [pos * r, vel * r.powi(3)],
                    ..self.kalman
                };
                let frames = f64::from(self.invisible_for_too_long) * f / REFERENCE_FPS;
                (kalman, (frames.round() as u32).max(1))
            }
            _ => (self.kalman, self.invisible_for_too_long),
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
    appearance: Option<Histogram>,
    last_visible: BBox,
    last_seen: u64,
}

impl Track {
    /// Marks detection `d` seen by this track at frame `now` (its place, size and colours
    /// are the caller's); confirms it once seen in more than `min_visible_count` frames.
    fn seen(
        &mut self,
        d: &Detection2D,
        now: u64,
        min_visible_count: u32,
        events: &mut Vec<TrackEvent>,
    ) {
        self.last_visible = d.bbox;
        self.last_seen = now;
        self.total_visible += 1;
        self.consecutive_invisible = 0;
        self.score = d.score;
        if !self.confirmed && self.total_visible > min_visible_count {
            self.confirmed = true;
            events.push(TrackEvent {
                id: self.id,
                kind: TrackEventKind::Created,
            });
        } else if self.confirmed {
            events.push(TrackEvent {
                id: self.id,
                kind: TrackEventKind::Updated,
            });
        }
    }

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

/// How the image moved between two frames: about the image centre, scaled by `scale` and then
/// shifted by `dx`, `dy` (pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageMotion {
    /// The image centre, pixels.
    pub centre: (f64, f64),
    /// Shift, pixels.
    pub dx: f64,
    /// See `dx`.
    pub dy: f64,
    /// Scale about the centre (1 = none).
    pub scale: f64,
}

impl ImageMotion {
    /// Where the point seen at (`x`, `y`) in the last frame is in this one.
    pub fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        let (cx, cy) = self.centre;
        (
            cx + (x - cx) * self.scale + self.dx,
            cy + (y - cy) * self.scale + self.dy,
        )
    }
}

/// The 2D tracker.
#[derive(Debug, Clone)]
pub struct Tracker2d {
    cfg: TrackerConfig,
    /// `cfg.kalman` at the stream's frame rate.
    kalman: KalmanParams,
    /// `cfg.invisible_for_too_long` at the stream's frame rate.
    invisible_for_too_long: u32,
    tracks: Vec<Track>,
    next_id: u64,
    frame: u64,
    /// Frames of the stream that went by unseen since the last update (see `skip_frames`).
    skipped: u32,
    lost: LostTracks,
    /// `cfg.reid` at the stream's frame rate.
    reid: ReidConfig,
    /// Whether the camera moves (see `set_camera_moving`).
    camera_moving: bool,
}

impl Tracker2d {
    /// An empty tracker; ids start at 1.
    pub fn new(cfg: TrackerConfig) -> Self {
        let (kalman, invisible_for_too_long) = cfg.at_frame_rate();
        let reid = cfg.reid.at_frame_rate(REFERENCE_FPS, cfg.frame_rate);
        Self {
            reid,
            camera_moving: false,
            cfg,
            kalman,
            invisible_for_too_long,
            tracks: Vec::new(),
            next_id: 1,
            frame: 0,
            skipped: 0,
            lost: LostTracks::default(),
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &TrackerConfig {
        &self.cfg
    }

    /// `n` frames of the stream went by without being tracked (the stage was busy): the next
    /// update predicts across them and counts them towards the deletion age, so the filter
    /// runs on the stream's clock, not on how many frames it was shown.
    pub fn skip_frames(&mut self, n: u32) {
        self.skipped = self.skipped.saturating_add(n);
    }

    /// Whether the camera moves from now on (the 2D stage knows: its camera-motion estimate,
    /// or a detector that only runs from drones); while it does, coasting tracks can be
    /// re-identified (`ReidConfig::coasting`).
    pub fn set_camera_moving(&mut self, moving: bool) {
        self.camera_moving = moving;
    }

    /// Moves every live track with the image: the camera moved by `m` since the last frame, so
    /// a person standing still is predicted where the scene now shows them.
    pub fn compensate(&mut self, m: &ImageMotion) {
        for t in &mut self.tracks {
            let (x, y) = m.apply(t.kf.position()[0], t.kf.position()[1]);
            t.kf.move_to(&Vector2::new(x, y));
            t.size = (t.size.0 * m.scale, t.size.1 * m.scale);
        }
    }

    /// Boxes the live tracks are predicted at in the next frame (without advancing them).
    pub fn predicted_boxes(&self) -> Vec<BBox> {
        self.predicted_tracks()
            .into_iter()
            .map(|(_, b)| b)
            .collect()
    }

    /// Ids and predicted boxes of the live tracks in the next frame (without advancing them).
    pub fn predicted_tracks(&self) -> Vec<(TrackId, BBox)> {
        self.tracks
            .iter()
            .map(|t| {
                let mut kf = t.kf.clone();
                let c = kf.predict_steps(f64::from(self.skipped) + 1.0);
                let b = BBox::new(
                    c[0] - t.size.0 / 2.0,
                    c[1] - t.size.1 / 2.0,
                    t.size.0,
                    t.size.1,
                );
                (t.id, b)
            })
            .collect()
    }

    /// The Kalman noises of a track born on `b`.
    fn noises(&self, b: &BBox) -> KalmanParams {
        match self.cfg.noise_ref_height_px {
            Some(h0) if h0 > 0.0 && b.h < h0 => {
                let k = (b.h / h0).powi(2).max(self.cfg.min_noise_scale);
                self.kalman.scaled(k)
            }
            _ => self.kalman,
        }
    }

    /// Cost of pairing each track (row, already predicted) with each detection (column).
    fn cost_matrix(&self, dets: &[Detection2D], hists: &[Option<Histogram>]) -> DMatrix<f64> {
        let app = &self.cfg.appearance;
        DMatrix::from_fn(self.tracks.len(), dets.len(), |t, d| {
            let tr = &self.tracks[t];
            let mut c = tr.kf.distance(&centre(&dets[d].bbox));
            if self.cfg.cost == CostKind::MahalanobisIou {
                c += self.cfg.iou_weight * (1.0 - tr.bbox().iou(&dets[d].bbox));
            }
            if let (Some(th), Some(dh)) = (&tr.appearance, &hists[d]) {
                let dist = th.distance(dh);
                if dist > app.gate {
                    return f64::INFINITY;
                }
                c += app.weight * (dist - app.neutral);
            }
            c
        })
    }

    /// Runs one frame: predicts, assigns `detections`, updates, deletes and creates tracks.
    /// Returns every live track's state and the events of confirmed tracks.
    pub fn update(&mut self, detections: &[Detection2D]) -> (Vec<TrackState>, Vec<TrackEvent>) {
        self.update_with_appearance(detections, &[])
    }

    /// As [`Tracker2d::update`], with a colour histogram per detection (missing entries and
    /// `None`: no appearance for that detection) for the association cost and re-identification.
    pub fn update_with_appearance(
        &mut self,
        detections: &[Detection2D],
        appearance: &[Option<Histogram>],
    ) -> (Vec<TrackState>, Vec<TrackEvent>) {
        self.update_with_weak(detections, appearance, &[])
    }

    /// As [`Tracker2d::update_with_appearance`], with `weak` detections too (scored below the
    /// detector's bar for a new person): once the others are assigned, a track left without
    /// one that was seen recently takes the weak box overlapping its prediction
    /// (`TrackerConfig::weak`); weak boxes start no track and leave the track's colours as
    /// they are (a half-hidden person's box holds the occluder's).
    pub fn update_with_weak(
        &mut self,
        detections: &[Detection2D],
        appearance: &[Option<Histogram>],
        weak: &[Detection2D],
    ) -> (Vec<TrackState>, Vec<TrackEvent>) {
        let steps = std::mem::take(&mut self.skipped).saturating_add(1);
        self.frame += u64::from(steps);
        let now = self.frame;
        let mut events = Vec::new();
        // A track that went unseen for the deletion age during the skipped frames is gone
        // before it could take a detection.
        let max_invisible = self.invisible_for_too_long;
        self.drop_tracks(&mut events, |t| {
            t.consecutive_invisible.saturating_add(steps) > max_invisible
        });
        let valid: Vec<usize> = (0..detections.len())
            .filter(|&i| detections[i].bbox.is_valid())
            .collect();
        let scores: Vec<f64> = valid.iter().map(|&i| detections[i].score).collect();
        let (dets, hists): (Vec<Detection2D>, Vec<Option<Histogram>>) =
            strongest(&scores, self.cfg.max_detections)
                .into_iter()
                .map(|k| valid[k])
                .map(|i| (detections[i].clone(), appearance.get(i).cloned().flatten()))
                .unzip();
        for t in &mut self.tracks {
            t.kf.predict_steps(f64::from(steps));
        }
        let a = assign(
            &self.cost_matrix(&dets, &hists),
            self.cfg.cost_of_non_assignment,
        );
        let rate = self.cfg.appearance.update_rate;
        for &(ti, di) in &a.matches {
            let t = &mut self.tracks[ti];
            match (&mut t.appearance, &hists[di]) {
                (Some(th), Some(dh)) => th.blend(dh, rate),
                (th @ None, Some(dh)) => *th = Some(dh.clone()),
                _ => {}
            }
            self.take(ti, &dets[di], now, &mut events);
        }
        let unassigned = self.take_weak(&a.unassigned_tracks, weak, now, &mut events);
        for &ti in &unassigned {
            let t = &mut self.tracks[ti];
            t.age += 1;
            let was_visible = t.consecutive_invisible == 0;
            t.consecutive_invisible = t.consecutive_invisible.saturating_add(steps);
            if t.confirmed && was_visible {
                events.push(TrackEvent {
                    id: t.id,
                    kind: TrackEventKind::Lost,
                });
            }
        }
        let (age_threshold, min_visibility) = (self.cfg.age_threshold, self.cfg.min_visibility);
        self.drop_tracks(&mut events, |t| {
            let visibility = t.total_visible as f64 / t.age.max(1) as f64;
            (t.age < age_threshold && visibility < min_visibility)
                || t.consecutive_invisible >= max_invisible
        });
        self.lost.expire(now, &self.reid);
        let candidates: Vec<(BBox, Option<&Histogram>)> = a
            .unassigned_detections
            .iter()
            .map(|&di| (dets[di].bbox, hists[di].as_ref()))
            .collect();
        let reborn = self.lost.reidentify(now, &candidates, &self.reid);
        let resumed = if self.reid.coasting && self.camera_moving {
            let open = (&a.unassigned_detections[..], &dets[..], &hists[..]);
            self.resume_coasting(now, &candidates, &reborn, open, &mut events)
        } else {
            vec![false; candidates.len()]
        };
        let room = self.cfg.max_tracks.saturating_sub(self.tracks.len());
        let fresh = a
            .unassigned_detections
            .iter()
            .zip(reborn)
            .zip(resumed)
            .filter(|(_, r)| !*r)
            .map(|(c, _)| c);
        for (&di, old) in fresh.take(room) {
            let d = &dets[di];
            let id = old.unwrap_or_else(|| {
                self.next_id += 1;
                TrackId(self.next_id - 1)
            });
            self.tracks.push(Track {
                id,
                kf: ConstantVelocityKalman::new(centre(&d.bbox), self.noises(&d.bbox)),
                size: (d.bbox.w, d.bbox.h),
                age: 1,
                total_visible: 1,
                consecutive_invisible: 0,
                // A re-identified person keeps the id but is confirmed again like any new
                // track, so that a look-alike false detection does not report at once.
                confirmed: false,
                score: d.score,
                appearance: hists[di].clone(),
                last_visible: d.bbox,
                last_seen: now,
            });
        }
        (self.tracks.iter().map(Track::state).collect(), events)
    }

    /// Track `ti` takes detection `d` this frame (its colours are the caller's).
    fn take(&mut self, ti: usize, d: &Detection2D, now: u64, events: &mut Vec<TrackEvent>) {
        let alpha = self.cfg.size_smoothing.clamp(0.0, 1.0);
        let min_visible_count = self.cfg.min_visible_count;
        let t = &mut self.tracks[ti];
        t.kf.correct(&centre(&d.bbox));
        t.size = (
            alpha * d.bbox.w + (1.0 - alpha) * t.size.0,
            alpha * d.bbox.h + (1.0 - alpha) * t.size.1,
        );
        t.age += 1;
        t.seen(d, now, min_visible_count, events);
    }

    /// The second association: of the tracks `open` (left by the strong detections), those
    /// seen recently take the `weak` boxes overlapping their prediction. Returns the tracks
    /// still without a detection.
    fn take_weak(
        &mut self,
        open: &[usize],
        weak: &[Detection2D],
        now: u64,
        events: &mut Vec<TrackEvent>,
    ) -> Vec<usize> {
        if !self.cfg.weak.enabled {
            return open.to_vec();
        }
        let max_invisible = self.cfg.weak.max_invisible;
        let eligible: Vec<usize> = open
            .iter()
            .copied()
            .filter(|&ti| self.tracks[ti].consecutive_invisible <= max_invisible)
            .collect();
        let weak: Vec<&Detection2D> = weak.iter().filter(|d| d.bbox.is_valid()).collect();
        let predicted: Vec<BBox> = eligible.iter().map(|&ti| self.tracks[ti].bbox()).collect();
        let boxes: Vec<BBox> = weak.iter().map(|d| d.bbox).collect();
        let pairs = match_weak(&predicted, &boxes, self.cfg.weak.min_iou);
        let mut taken = vec![false; self.tracks.len()];
        for (k, wi) in pairs {
            let ti = eligible[k];
            self.take(ti, weak[wi], now, events);
            taken[ti] = true;
        }
        open.iter().copied().filter(|&ti| !taken[ti]).collect()
    }

    /// A coasting confirmed track takes back the candidate that looks like it where it was
    /// (`ReidConfig::coasting`; candidates `reborn` gave an id are left alone): it jumps to
    /// the detection and goes on, confirmed. Candidate `k` is detection `unassigned[k]`.
    /// Returns which candidates were taken.
    fn resume_coasting(
        &mut self,
        now: u64,
        candidates: &[(BBox, Option<&Histogram>)],
        reborn: &[Option<TrackId>],
        (unassigned, dets, hists): (&[usize], &[Detection2D], &[Option<Histogram>]),
        events: &mut Vec<TrackEvent>,
    ) -> Vec<bool> {
        let mut coasting = LostTracks::default();
        for t in self
            .tracks
            .iter()
            .filter(|t| t.confirmed && t.consecutive_invisible > 0)
        {
            if let Some(h) = &t.appearance {
                coasting.remember(t.id, t.last_visible, h.clone(), t.last_seen);
            }
        }
        if coasting.is_empty() {
            return vec![false; candidates.len()];
        }
        let open: Vec<(BBox, Option<&Histogram>)> = candidates
            .iter()
            .zip(reborn)
            .map(|(&(b, h), r)| (b, if r.is_some() { None } else { h }))
            .collect();
        let taken = coasting.reidentify(now, &open, &self.reid.for_coasting());
        let rate = self.cfg.appearance.update_rate;
        let min_visible_count = self.cfg.min_visible_count;
        for (ci, id) in taken.iter().enumerate() {
            let Some(id) = id else { continue };
            let di = unassigned.get(ci).copied().unwrap_or(usize::MAX);
            let (Some(d), Some(h)) = (dets.get(di), hists.get(di)) else {
                continue;
            };
            let noises = self.noises(&d.bbox);
            let Some(t) = self.tracks.iter_mut().find(|t| t.id == *id) else {
                continue;
            };
            t.kf = ConstantVelocityKalman::new(centre(&d.bbox), noises);
            if let (Some(th), Some(dh)) = (&mut t.appearance, h) {
                th.blend(dh, rate);
            }
            t.size = (d.bbox.w, d.bbox.h);
            t.seen(d, now, min_visible_count, events);
        }
        taken.iter().map(Option::is_some).collect()
    }

    /// Deletes the tracks `lost` picks: a confirmed one reports it and is remembered for
    /// re-identification.
    fn drop_tracks(&mut self, events: &mut Vec<TrackEvent>, lost: impl Fn(&Track) -> bool) {
        let reid = self.cfg.reid.enabled;
        let lost_tracks = &mut self.lost;
        self.tracks.retain(|t| {
            let gone = lost(t);
            if gone && t.confirmed {
                events.push(TrackEvent {
                    id: t.id,
                    kind: TrackEventKind::Deleted,
                });
                if let (true, Some(h)) = (reid, &t.appearance) {
                    lost_tracks.remember(t.id, t.last_visible, h.clone(), t.last_seen);
                }
            }
            !gone
        });
    }
}
