//! 3D multi-person tracking (thesis Ch. 5): a constant-velocity Kalman filter per head,
//! Hungarian association on the Kalman-gated 3D distance plus appearance, and the track
//! management new -> validated; visible / occluded / lost; recovery of a recently lost id by
//! colour-histogram appearance; removal.

use super::appearance::Appearance;
use super::config::Tracker3dConfig;
use super::same_person;
use crate::assign::{assign, assign_cascade, strongest, Assignment};
use crate::kalman::ConstantVelocityKalman;
use gs_core::TrackId;
use nalgebra::{DMatrix, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// A person measurement handed to the tracker (any fixed frame: camera or map).
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement3d {
    /// Head position, metres.
    pub head: Vector3<f64>,
    /// Colour histogram.
    pub appearance: Appearance,
    /// Fused detection confidence.
    pub confidence: f64,
}

/// Whether a track has earned trust.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackStatus {
    /// Seen fewer than `validate_hits` times.
    New,
    /// Confirmed.
    Validated,
}

/// Whether a track was seen this frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Visibility {
    /// Matched a detection this frame.
    Visible,
    /// Not matched, and hidden behind a nearer person.
    Occluded,
    /// Not matched and nothing explains why.
    Lost,
}

impl Visibility {
    /// The name used in storage and the API.
    pub fn as_str(self) -> &'static str {
        match self {
            Visibility::Visible => "visible",
            Visibility::Occluded => "occluded",
            Visibility::Lost => "lost",
        }
    }
}

/// One track after an update.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackState3d {
    /// Stable id.
    pub id: TrackId,
    /// Filtered head position, metres.
    pub head: Vector3<f64>,
    /// Velocity, m/s.
    pub velocity: Vector3<f64>,
    /// New or validated.
    pub status: TrackStatus,
    /// Visible, occluded or lost.
    pub visibility: Visibility,
    /// The measurement it matched this frame (index into the update's input).
    pub detection: Option<usize>,
    /// Existence probability.
    pub existence: f64,
    /// Frames since it was created.
    pub age: u32,
    /// Served as a person: confirmed by the rule of [`Tracker3dConfig`] (see
    /// `Tracker3d::update`); `false` marks a tentative track (or one no longer supported).
    pub confirmed: bool,
}

#[derive(Debug, Clone)]
struct Track {
    id: TrackId,
    kf: ConstantVelocityKalman<3>,
    status: TrackStatus,
    visibility: Visibility,
    hits: u32,
    /// Processed frames missed in a row (the tentative rule counts evidence).
    misses: u32,
    /// Stream frames since last matched, skipped ones included (the removal age is a time).
    unseen: u32,
    age: u32,
    appearance: Appearance,
    existence: f64,
    /// The head's height above the floor when last measured (a levelled update keeps it).
    head_height: Option<f64>,
}

/// Most Markov steps of the existence prior applied over one gap of skipped frames.
const MAX_EXISTENCE_STEPS: u32 = 64;

/// The tracker.
#[derive(Debug, Clone)]
pub struct Tracker3d {
    cfg: Tracker3dConfig,
    tracks: Vec<Track>,
    next_id: u64,
    /// Places recently shown not to be a person, with the frame they were last seen.
    non_people: Vec<(Vector3<f64>, u64)>,
    frame: u64,
    /// Frames of the stream that went by unseen since the last update (see `skip_frames`).
    skipped: u32,
    /// The camera centre in the tracker's frame (occlusion is judged from it).
    viewpoint: Vector3<f64>,
    /// The floor in the tracker's frame, once known (see `set_floor`).
    floor: Option<same_person::Floor>,
    /// Pairs of validated tracks on one spot, with the frames in a row they have been.
    sharing: HashMap<(TrackId, TrackId), u32>,
}

impl Tracker3d {
    /// An empty tracker.
    pub fn new(cfg: Tracker3dConfig) -> Self {
        Self {
            cfg,
            tracks: Vec::new(),
            next_id: 1,
            non_people: Vec::new(),
            frame: 0,
            skipped: 0,
            viewpoint: Vector3::zeros(),
            floor: None,
            sharing: HashMap::new(),
        }
    }

    /// `n` frames of the stream went by untracked (the stage was busy): the next update
    /// predicts across them and counts them towards a lost track's removal age.
    pub fn skip_frames(&mut self, n: u32) {
        self.skipped = self.skipped.saturating_add(n);
    }

    /// Where the camera is in the tracker's frame, for the next updates: the origin when
    /// measurements are in the camera frame (the default), the camera's position when they
    /// are in a world frame (`People3d::process_in_world`). A non-finite one is ignored.
    pub fn set_viewpoint(&mut self, camera: Vector3<f64>) {
        if camera.iter().all(|v| v.is_finite()) {
            self.viewpoint = camera;
        }
    }

    /// The floor `n . p + d = 0` (normal up) in the tracker's frame (the ground plane, turned
    /// into the world frame when tracking there), for the next updates: what "the same place
    /// across the floor" means (`Tracker3dConfig::same_person_radius`) and the heads'
    /// heights. A degenerate one is ignored; until one is given, 3D distance is used.
    pub fn set_floor(&mut self, n: Vector3<f64>, d: f64) {
        if let Some(f) = same_person::Floor::new(n, d) {
            self.floor = Some(f);
        }
    }

    /// As [`Tracker3d::update`], also told where this frame's detector showed person-height
    /// things not to be people (`FrameDetections::non_people`): a track there is not
    /// validated while such a sighting is at most `non_person_memory` frames old (the thing
    /// may pass as a person while something hides its base).
    pub fn update_with_non_people(
        &mut self,
        dets: &[Measurement3d],
        non_people: &[Vector3<f64>],
    ) -> Vec<TrackState3d> {
        self.frame += 1 + u64::from(self.skipped);
        let (frame, memory) = (self.frame, u64::from(self.cfg.non_person_memory));
        self.non_people
            .retain(|(_, seen)| frame.saturating_sub(*seen) <= memory);
        for p in non_people
            .iter()
            .filter(|p| p.iter().all(|v| v.is_finite()))
        {
            if self.non_people.len() >= self.cfg.max_tracks {
                break;
            }
            self.non_people.push((*p, frame));
        }
        self.update_inner(dets)
    }

    /// Advances one frame with this frame's measurements; returns every live track.
    pub fn update(&mut self, dets: &[Measurement3d]) -> Vec<TrackState3d> {
        self.update_with_non_people(dets, &[])
    }

    fn update_inner(&mut self, dets: &[Measurement3d]) -> Vec<TrackState3d> {
        // A non-finite head would poison its Kalman filter; too many would make the
        // assignment huge. `detection` indices refer to `dets` as given.
        let finite: Vec<usize> = (0..dets.len())
            .filter(|&i| dets[i].head.iter().all(|v| v.is_finite()))
            .collect();
        let conf: Vec<f64> = finite.iter().map(|&i| dets[i].confidence).collect();
        let mut kept: Vec<usize> = strongest(&conf, self.cfg.max_measurements)
            .into_iter()
            .map(|k| finite[k])
            .collect();
        if let (true, true, Some(f)) = (
            self.cfg.one_head_per_spot,
            self.same_person_on(),
            self.floor,
        ) {
            let heads: Vec<Vector3<f64>> = kept.iter().map(|&i| dets[i].head).collect();
            let under = same_person::under_another(
                &heads,
                &f.n,
                self.cfg.same_person_radius,
                self.cfg.same_person_max_drop,
            );
            kept = kept
                .into_iter()
                .zip(under)
                .filter(|(_, u)| !u)
                .map(|(i, _)| i)
                .collect();
        }
        let picked: Vec<Measurement3d> = kept.iter().map(|&i| dets[i].clone()).collect();
        let mut out = self.update_kept(&picked);
        for t in &mut out {
            t.detection = t.detection.and_then(|d| kept.get(d).copied());
        }
        out
    }

    fn update_kept(&mut self, dets: &[Measurement3d]) -> Vec<TrackState3d> {
        let steps = std::mem::take(&mut self.skipped).saturating_add(1);
        for t in &mut self.tracks {
            t.kf.predict_steps(f64::from(steps));
            t.age = t.age.saturating_add(steps);
            t.unseen = t.unseen.saturating_add(steps);
            // Markov existence, once per stream frame: stay with the prior, enter with the
            // enter prior (converged long before `MAX_EXISTENCE_STEPS`).
            for _ in 0..steps.min(MAX_EXISTENCE_STEPS) {
                t.existence = self.cfg.existence_prior * t.existence
                    + self.cfg.enter_prior * (1.0 - t.existence);
            }
        }
        self.merge_same_person();
        let cost = self.cost_matrix(dets, steps);
        let a = if self.cfg.matching_cascade {
            let unseen: Vec<u32> = self.tracks.iter().map(|t| t.unseen).collect();
            assign_cascade(&cost, &unseen, self.cfg.cost_of_non_assignment)
        } else {
            assign(&cost, self.cfg.cost_of_non_assignment)
        };
        let (a, levelled) = self.same_person(dets, a);
        let mut matched = vec![None; self.tracks.len()];
        for &(ti, di) in &a.matches {
            matched[ti] = Some(di);
            let floor = self.floor;
            let (cfg, t, d) = (&self.cfg, &mut self.tracks[ti], &dets[di]);
            if !levelled.contains(&ti) {
                t.kf.correct(&d.head);
                t.head_height = floor.map(|f| f.height(&d.head));
            } else if let (Some(f), Some(h)) = (floor, t.head_height) {
                // Something in front can only lower the top one sees: a lower detection
                // keeps the height last measured, a higher one is the head.
                let h = h.max(f.height(&d.head));
                t.kf.correct(&f.at_height(&d.head, h));
                t.head_height = Some(h);
            }
            t.hits += 1;
            t.misses = 0;
            t.unseen = 0;
            t.visibility = Visibility::Visible;
            t.appearance.blend(&d.appearance, cfg.appearance_blend);
            t.existence = bayes_hit(t.existence, d.confidence, cfg.detection_probability);
            let vetoed = self
                .non_people
                .iter()
                .any(|(p, _)| (p - t.kf.position()).norm() <= cfg.non_person_radius);
            if t.status == TrackStatus::New
                && t.hits >= cfg.validate_hits
                && t.existence >= cfg.validate_existence
                && !vetoed
            {
                t.status = TrackStatus::Validated;
            }
        }
        let seen: Vec<Vector3<f64>> = a.matches.iter().map(|&(_, d)| dets[d].head).collect();
        for &ti in &a.unassigned_tracks {
            let occluded = self.is_occluded(&self.tracks[ti].kf.position(), &seen);
            let (cfg, t) = (&self.cfg, &mut self.tracks[ti]);
            t.misses += 1;
            t.visibility = if occluded {
                Visibility::Occluded
            } else {
                Visibility::Lost
            };
            t.existence = bayes_miss(t.existence, cfg.detection_probability, occluded);
        }
        let mut det_of: Vec<Option<usize>> = matched;
        for &di in &a.unassigned_detections {
            match self.recoverable(&dets[di], &det_of) {
                Some(ti) => {
                    let t = &mut self.tracks[ti];
                    t.kf = ConstantVelocityKalman::new(dets[di].head, self.cfg.kalman);
                    t.head_height = self.floor.map(|f| f.height(&dets[di].head));
                    t.misses = 0;
                    t.unseen = 0;
                    t.hits += 1;
                    t.visibility = Visibility::Visible;
                    t.appearance
                        .blend(&dets[di].appearance, self.cfg.appearance_blend);
                    det_of[ti] = Some(di);
                }
                None if self.tracks.len() >= self.cfg.max_tracks => {}
                None => {
                    self.tracks.push(Track {
                        id: TrackId(self.next_id),
                        kf: ConstantVelocityKalman::new(dets[di].head, self.cfg.kalman),
                        status: TrackStatus::New,
                        visibility: Visibility::Visible,
                        hits: 1,
                        misses: 0,
                        unseen: 0,
                        age: 0,
                        appearance: dets[di].appearance.clone(),
                        existence: self.cfg.enter_prior.max(dets[di].confidence),
                        head_height: self.floor.map(|f| f.height(&dets[di].head)),
                    });
                    det_of.push(Some(di));
                    self.next_id += 1;
                }
            }
        }
        let keep: Vec<bool> = self
            .tracks
            .iter()
            .map(|t| match t.status {
                TrackStatus::New => t.misses <= self.cfg.tentative_max_misses,
                TrackStatus::Validated => t.unseen <= self.cfg.remove_after,
            })
            .collect();
        let fps = self.cfg.frame_rate;
        let out = self
            .tracks
            .iter()
            .zip(&det_of)
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|((t, d), _)| TrackState3d {
                id: t.id,
                head: t.kf.position(),
                velocity: t.kf.velocity() * fps,
                status: t.status,
                visibility: t.visibility,
                detection: *d,
                existence: t.existence,
                age: t.age,
                confirmed: t.status == TrackStatus::Validated
                    && t.visibility == Visibility::Visible,
            })
            .collect();
        let mut it = keep.iter();
        self.tracks.retain(|_| *it.next().unwrap_or(&false));
        out
    }

    /// Hands each detection the assignment left over that stands on a tracked person's spot
    /// to that person (module `same_person`): an unmatched validated track takes it (returned among
    /// the levelled tracks: corrected across the floor only), next to a matched track it is
    /// dropped. Detections away from every track stay unassigned.
    fn same_person(&self, dets: &[Measurement3d], mut a: Assignment) -> (Assignment, Vec<usize>) {
        let radius = self.cfg.same_person_radius;
        if !self.same_person_on() || a.unassigned_detections.is_empty() {
            return (a, Vec::new());
        }
        // Only validated tracks: a tentative one fed detections of any height would gather
        // the scattered hits of furniture into one track and validate it.
        let positions: Vec<Vector3<f64>> = self
            .tracks
            .iter()
            .map(|t| match t.status {
                TrackStatus::Validated => t.kf.position(),
                TrackStatus::New => Vector3::repeat(f64::INFINITY),
            })
            .collect();
        let up = self.floor.map(|f| f.n);
        let mut taken: Vec<bool> = vec![false; self.tracks.len()];
        for &(ti, _) in &a.matches {
            taken[ti] = true;
        }
        let (mut levelled, mut left) = (Vec::new(), Vec::new());
        for &di in &a.unassigned_detections {
            let near = same_person::nearest_across(
                &dets[di].head,
                positions.iter(),
                up.as_ref(),
                radius,
                self.cfg.same_person_max_drop,
            );
            match near {
                Some(ti) if !taken[ti] => {
                    taken[ti] = true;
                    a.matches.push((ti, di));
                    levelled.push(ti);
                }
                Some(_) => {}
                None => left.push(di),
            }
        }
        a.matches.sort_unstable();
        a.unassigned_tracks.retain(|ti| !levelled.contains(ti));
        a.unassigned_detections = left;
        (a, levelled)
    }

    /// Two validated tracks predicted on one person's spot (module `same_person`) for
    /// `same_person_frames` frames in a row are one person: the one with fewer hits goes,
    /// else the two take that person's detections in turns (its head and, when the head is
    /// hidden, its shoulders).
    fn merge_same_person(&mut self) {
        let (radius, drop) = (self.cfg.same_person_radius, self.cfg.same_person_max_drop);
        if !self.same_person_on() {
            return;
        }
        let up = self.floor.map(|f| f.n);
        let mut sharing = HashMap::new();
        let mut gone = vec![false; self.tracks.len()];
        for i in 0..self.tracks.len() {
            for j in i + 1..self.tracks.len() {
                let (a, b) = (&self.tracks[i], &self.tracks[j]);
                if a.status != TrackStatus::Validated || b.status != TrackStatus::Validated {
                    continue;
                }
                let (pa, pb) = (a.kf.position(), b.kf.position());
                if !same_person::same_spot(&pa, &pb, up.as_ref(), radius, drop) {
                    continue;
                }
                // A map: many tracks on one spot (a hostile stream) must not cost pairs^2.
                let n = self.sharing.get(&(a.id, b.id)).map_or(0, |n| *n) + 1;
                if n >= self.cfg.same_person_frames && !gone[i] && !gone[j] {
                    gone[if a.hits >= b.hits { j } else { i }] = true;
                } else {
                    sharing.insert((a.id, b.id), n);
                }
            }
        }
        self.sharing = sharing;
        let mut it = gone.iter();
        self.tracks.retain(|_| !*it.next().unwrap_or(&false));
    }

    fn cost_matrix(&self, dets: &[Measurement3d], steps: u32) -> DMatrix<f64> {
        let r = self.cfg.kalman.measurement_noise;
        let owner = self.spot_owners(dets, steps);
        DMatrix::from_fn(self.tracks.len(), dets.len(), |ti, di| {
            let t = &self.tracks[ti];
            // A track also seen last frame still competes (people passing close).
            if owner[di].is_some_and(|o| o != ti) && t.unseen > steps {
                return f64::INFINITY;
            }
            let e = dets[di].head - t.kf.position();
            let var = t.kf.position_variance();
            let m2: f64 = (0..3).map(|k| e[k] * e[k] / (var[k] + r)).sum();
            if m2 > self.cfg.gate_chi2 || e.norm() > self.cfg.max_distance {
                return f64::INFINITY;
            }
            m2.sqrt() + self.cfg.appearance_weight * t.appearance.distance(&dets[di].appearance)
        })
    }

    /// Whether the same-person rule is on (a positive radius; NaN is off).
    fn same_person_on(&self) -> bool {
        self.cfg.same_person_radius > 0.0
    }

    /// Per detection, the validated track seen last frame on whose spot it stands (module
    /// `same_person`): no coasting track may take it (its wide gate would, and then the two
    /// take that person's detections in turns).
    fn spot_owners(&self, dets: &[Measurement3d], steps: u32) -> Vec<Option<usize>> {
        let radius = self.cfg.same_person_radius;
        if !self.same_person_on() {
            return vec![None; dets.len()];
        }
        let up = self.floor.map(|f| f.n);
        let far = Vector3::repeat(f64::INFINITY);
        let recent: Vec<Vector3<f64>> = self
            .tracks
            .iter()
            .map(|t| {
                if t.status == TrackStatus::Validated && t.unseen <= steps {
                    t.kf.position()
                } else {
                    far
                }
            })
            .collect();
        dets.iter()
            .map(|d| {
                same_person::nearest_across(
                    &d.head,
                    recent.iter(),
                    up.as_ref(),
                    radius,
                    self.cfg.same_person_max_drop,
                )
            })
            .collect()
    }

    /// A head hidden behind a nearer seen head, seen from the camera at the origin.
    fn is_occluded(&self, p: &Vector3<f64>, seen: &[Vector3<f64>]) -> bool {
        let cos_max = self.cfg.occlusion_angle_deg.to_radians().cos();
        let p = p - self.viewpoint;
        let (pn, dir) = (p.norm(), p.normalize());
        seen.iter().any(|s| {
            let s = s - self.viewpoint;
            s.norm() < pn && s.normalize().dot(&dir) >= cos_max
        })
    }

    /// The unseen validated track this unmatched detection most resembles, if close enough.
    fn recoverable(&self, d: &Measurement3d, taken: &[Option<usize>]) -> Option<usize> {
        self.tracks
            .iter()
            .enumerate()
            .filter(|(i, t)| {
                t.status == TrackStatus::Validated && t.misses > 0 && taken[*i].is_none()
            })
            .map(|(i, t)| (i, t.appearance.distance(&d.appearance), t))
            .filter(|(_, app, t)| {
                *app <= self.cfg.recovery_max_appearance
                    && (t.kf.position() - d.head).norm() <= self.cfg.recovery_max_distance
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _, _)| i)
    }
}

/// Existence after a detection of confidence `c`.
fn bayes_hit(e: f64, c: f64, pd: f64) -> f64 {
    let yes = e * pd * c;
    let no = (1.0 - e) * (1.0 - c);
    yes / (yes + no).max(f64::MIN_POSITIVE)
}

/// Existence after a miss; an occluded person could not be seen, so nothing is learnt.
fn bayes_miss(e: f64, pd: f64, occluded: bool) -> f64 {
    if occluded {
        return e;
    }
    let yes = e * (1.0 - pd);
    yes / (yes + (1.0 - e)).max(f64::MIN_POSITIVE)
}
