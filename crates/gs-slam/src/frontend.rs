//! Tracking on the frame path: dense photometric + geometric alignment of each frame against
//! the newest keyframe, seeded by the motion model and, when that fails, by feature RANSAC;
//! keyframe selection by motion and overlap; tracking loss detected by the alignment's quality
//! and recovered by relocalising against the keyframes. Features and the GICP cloud are only
//! computed for keyframes and recovery, which keeps the frame path fast.

use crate::backend::BackendUpdate;
use crate::cloud::Cloud;
use crate::config::DenseConfig;
use crate::config::SlamConfig;
use crate::dense::{align, self_overlap, DenseResult};
use crate::features::{FeatureExtractor, Features};
use crate::icp::renormalise;
use crate::keyframes::{KeyFrame, KeyFrameSource, KeyFrames};
use crate::loop_closure::shortlist;
use crate::matching::match_descriptors;
use crate::motion::{MotionModel, Stamp};
use crate::places::PlaceIndex;
use crate::pyramid::Pyramid;
use crate::rigid::ransac;
use crate::{Result, SlamError};
use gs_core::{DepthImage, Intrinsics, KeyFrameId, Pose, RgbdFrame};
use serde::{Deserialize, Serialize};
use std::cell::Cell;
use std::sync::Arc;

/// Where tracking stands after a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TrackingState {
    /// The first frame: it defines the world frame.
    Initialised,
    /// Tracked against the local map.
    Tracking,
    /// Tracking was lost and this frame relocalised against a keyframe.
    Relocalised,
    /// No trustworthy pose for this frame.
    Lost,
}

/// The frontend's answer for one frame.
#[derive(Debug, Clone)]
pub struct TrackOutput {
    /// `T_world_cam`, or `None` when lost (never a silent jump).
    pub pose: Option<Pose>,
    /// Tracking state.
    pub state: TrackingState,
    /// The keyframe this frame's pose is expressed against, and `T_kf_cam`.
    pub reference: Option<(KeyFrameId, Pose)>,
    /// Set when this frame became a keyframe (to queue for the backend).
    pub new_keyframe: Option<KeyFrame>,
    /// Overlap (GICP fitness) with the model.
    pub fitness: f64,
}

/// How far behind the backend is, as the frontend's keyframe decision sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum KeyframePressure {
    /// The backend keeps up: keyframes by the usual thresholds.
    #[default]
    Idle,
    /// Keyframes wait: only larger motion or lost overlap makes one.
    Busy,
    /// The queue is full: motion thresholds scaled twice over, so in practice only lost
    /// overlap makes one (and handing it over waits for room).
    Full,
}

/// The tracking frontend.
pub struct Frontend {
    cfg: SlamConfig,
    /// Dense settings of frame-to-keyframe tracking (sparser and quicker than the edges').
    track_dense: DenseConfig,
    intrinsics: Intrinsics,
    extractor: FeatureExtractor,
    keyframes: KeyFrames,
    /// The backend's bags of words of the keyframes (relocalisation shortlist).
    places: PlaceIndex,
    last_pose: Option<Pose>,
    motion: MotionModel,
    /// While lost: the last tracked pose (the drone keeps flying, so relocalisation also
    /// tries where the motion model says it went since).
    lost_since: Option<Pose>,
    /// The backend's queue as of the next frame.
    pressure: KeyframePressure,
    /// The keyframe frames are tracked against: the newest, or an older one tracking came
    /// back to (`None` = the newest).
    reference: Option<KeyFrameId>,
    /// The reference keyframe's `self_overlap`, computed once per keyframe.
    ceiling: Cell<Option<(KeyFrameId, f64)>>,
}

/// Whether a dense alignment is trustworthy enough to track on.
pub fn dense_ok(r: &DenseResult, cfg: &crate::config::DenseConfig) -> bool {
    r.inlier_ratio >= cfg.min_inlier_ratio
        && r.intensity_rmse <= cfg.max_intensity_rmse
        && r.depth_rmse <= cfg.max_depth_rmse
}

impl Frontend {
    /// A frontend for one camera.
    pub fn new(cfg: &SlamConfig, intrinsics: &Intrinsics) -> Result<Self> {
        intrinsics.validate()?;
        let track_dense = DenseConfig {
            intermediate_stride: cfg.frontend.tracking_intermediate_stride,
            coarse_convergence_factor: cfg.frontend.tracking_coarse_convergence_factor,
            ..cfg.dense.clone()
        };
        Ok(Self {
            cfg: cfg.clone(),
            track_dense,
            intrinsics: intrinsics.clone(),
            extractor: FeatureExtractor::new(&cfg.features)?,
            keyframes: KeyFrames::default(),
            places: PlaceIndex::default(),
            last_pose: None,
            motion: MotionModel::new(cfg.frontend.motion_max_scale, cfg.frontend.motion_same_step),
            lost_since: None,
            pressure: KeyframePressure::Idle,
            reference: None,
            ceiling: Cell::new(None),
        })
    }

    /// Tells the keyframe decision how far behind the backend is (see [`KeyframePressure`]).
    pub fn set_keyframe_pressure(&mut self, p: KeyframePressure) {
        self.pressure = p;
    }

    /// The keyframes made so far (at the latest poses the backend sent).
    pub fn keyframes(&self) -> &KeyFrames {
        &self.keyframes
    }

    /// Tracks one frame.
    pub fn track(&mut self, frame: &RgbdFrame) -> Result<TrackOutput> {
        let depth = frame
            .depth
            .as_ref()
            .ok_or_else(|| SlamError::InvalidInput("frame without depth".into()))?;
        let pyr = Pyramid::new(&frame.color, depth, &self.intrinsics, &self.cfg.dense)?;
        let now = Stamp::of(frame);
        if self.keyframes.is_empty() {
            let pose = frame.pose_hint.unwrap_or_else(Pose::identity);
            let kf = self.add_keyframe(frame, depth, pose, pyr, None)?;
            self.motion.update(None, &pose, now);
            self.last_pose = Some(pose);
            return Ok(TrackOutput {
                pose: Some(pose),
                state: TrackingState::Initialised,
                reference: Some((kf.id, Pose::identity())),
                new_keyframe: Some(kf),
                fitness: 1.0,
            });
        }
        let mut features = None;
        let tracked = match self.last_pose {
            Some(last) => self.track_keyframe(
                frame,
                depth,
                &pyr,
                &mut features,
                &[self.motion.predict(&last, now), last],
            )?,
            None => None,
        };
        let (pose, fitness, state) = match tracked.map(|(p, r)| (renormalise(&p), r)) {
            Some((p, r)) => (p, r.inlier_ratio, TrackingState::Tracking),
            None => match self.relocalise(frame, depth, &pyr, &mut features, now)? {
                Some((p, r)) => (renormalise(&p), r.inlier_ratio, TrackingState::Relocalised),
                None => {
                    self.lost_since = self.last_pose.or(self.lost_since);
                    self.last_pose = None;
                    return Ok(TrackOutput {
                        pose: None,
                        state: TrackingState::Lost,
                        reference: None,
                        new_keyframe: None,
                        fitness: 0.0,
                    });
                }
            },
        };
        // How far tracking landed from the motion model's prediction.
        let surprise = self.last_pose.map_or(0.0, |last| {
            (self.motion.predict(&last, now).inverse() * pose)
                .translation
                .vector
                .norm()
        });
        self.motion.update(self.last_pose.as_ref(), &pose, now);
        self.last_pose = Some(pose);
        self.lost_since = None;
        let last_kf = self
            .reference_keyframe()
            .ok_or_else(|| SlamError::NotEnough("no keyframe".into()))?;
        let rel = last_kf.pose.inverse() * pose;
        let f = &self.cfg.frontend;
        let busy = self.cfg.threading.busy_motion_scale;
        let scale = match self.pressure {
            KeyframePressure::Idle => 1.0,
            KeyframePressure::Busy => busy,
            // Only what tracking needs (lost overlap): a keyframe made then waits for room in
            // the queue, while one not made would leave tracking ever further from its
            // reference (dense tracking fails, the feature path costs 10x).
            KeyframePressure::Full => busy * busy,
        };
        let moved = rel.translation.vector.norm() > scale * f.keyframe_translation
            || rel.rotation.angle().to_degrees() > scale * f.keyframe_rotation_deg
            || self.overlap(last_kf, fitness) < f.keyframe_min_overlap
            || surprise > scale * f.keyframe_surprise_translation;
        let last_id = last_kf.id;
        if moved && state == TrackingState::Tracking {
            if let Some((id, rel, overlap)) = self.reusable(&pyr, &pose, last_id) {
                self.reference = Some(id);
                // The pose as that keyframe holds it, so the frame and its reference agree.
                let pose = match self.keyframes.get(id) {
                    Some(k) => renormalise(&(k.pose * rel)),
                    None => pose,
                };
                self.last_pose = Some(pose);
                return Ok(TrackOutput {
                    pose: Some(pose),
                    state,
                    reference: Some((id, rel)),
                    new_keyframe: None,
                    fitness: overlap,
                });
            }
        }
        if moved || state == TrackingState::Relocalised {
            let kf = self.add_keyframe(frame, depth, pose, pyr, features)?;
            return Ok(TrackOutput {
                pose: Some(pose),
                state,
                reference: Some((kf.id, Pose::identity())),
                new_keyframe: Some(kf),
                fitness,
            });
        }
        Ok(TrackOutput {
            pose: Some(pose),
            state,
            reference: Some((last_id, rel)),
            new_keyframe: None,
            fitness,
        })
    }

    /// Applies what the backend sent back: optimised poses and extracted features.
    pub fn apply_update(&mut self, up: &BackendUpdate) -> Result<()> {
        if let Some((id, f)) = &up.features {
            self.set_keyframe_features(*id, f.clone());
        }
        self.merge_places(&up.places);
        match &up.optimised {
            Some(p) => self.apply_optimised(p),
            None => Ok(()),
        }
    }

    /// Takes the backend's vocabulary and keyframe bags of words (relocalisation shortlist).
    pub fn merge_places(&mut self, places: &PlaceIndex) {
        self.places.merge(places);
    }

    /// Takes the features the backend extracted for a deferred keyframe.
    pub fn set_keyframe_features(&mut self, id: KeyFrameId, features: Arc<Features>) {
        self.keyframes.set_features(id, features);
    }

    /// Extracts a deferred keyframe's features here (for a caller that needs them at once)
    /// and keeps them for the frontend's own copy too.
    pub fn complete_keyframe(&mut self, kf: &mut KeyFrame) -> Result<()> {
        if kf.complete(&mut self.extractor)? {
            self.keyframes.set_features(kf.id, kf.features.clone());
        }
        Ok(())
    }

    /// Applies optimised keyframe poses from the backend and moves the live pose with them.
    pub fn apply_optimised(&mut self, poses: &[(KeyFrameId, Pose)]) -> Result<()> {
        let Some(last) = self.reference_keyframe().map(|k| (k.id, k.pose)) else {
            return Ok(());
        };
        for (id, p) in poses {
            self.keyframes.set_pose(*id, *p);
        }
        if let (Some(live), Some(now)) = (self.last_pose, self.keyframes.get(last.0)) {
            // Keep the live pose rigidly attached to the keyframe it is tracked against (the
            // newest, or the older one tracking came back to).
            self.last_pose = Some(renormalise(&(now.pose * last.1.inverse() * live)));
        }
        Ok(())
    }

    /// The keyframe frames are tracked against.
    fn reference_keyframe(&self) -> Option<&KeyFrame> {
        self.reference
            .and_then(|id| self.keyframes.get(id))
            .or(self.keyframes.last())
    }

    /// Where a keyframe is due at `pose`: the nearest older keyframes within the keyframe
    /// thresholds that this frame overlaps as well as a keyframe must; returns the first
    /// that holds, with `T_kf_cam` and the overlap.
    fn reusable(
        &self,
        pyr: &Pyramid,
        pose: &Pose,
        current: KeyFrameId,
    ) -> Option<(KeyFrameId, Pose, f64)> {
        let f = &self.cfg.frontend;
        if f.reuse_candidates == 0 {
            return None;
        }
        let mut near: Vec<(f64, &KeyFrame)> = self
            .keyframes
            .iter()
            .filter(|k| k.id != current && k.dense.is_some())
            .filter_map(|k| {
                let rel = k.pose.inverse() * pose;
                let t = rel.translation.vector.norm();
                let close = t <= f.keyframe_translation
                    && rel.rotation.angle().to_degrees() <= f.keyframe_rotation_deg;
                close.then_some((t, k))
            })
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (_, k) in near.into_iter().take(f.reuse_candidates) {
            let target = k.dense.as_ref()?;
            let seed = k.pose.inverse() * pose;
            let Ok(r) = align(pyr, target, &seed, &self.track_dense) else {
                continue;
            };
            // Tracking already holds this pose: a reference that needs a large correction
            // disagrees with it (drift, or a false minimum) and is left to loop closure.
            let shift = (seed.inverse() * r.pose).translation.vector.norm();
            if dense_ok(&r, &self.cfg.dense)
                && self.overlap(k, r.inlier_ratio) >= f.keyframe_min_overlap
                && shift <= f.keyframe_surprise_translation
            {
                return Some((k.id, r.pose, r.inlier_ratio));
            }
        }
        None
    }

    /// An alignment's overlap with keyframe `kf`, read against the most `kf` allows
    /// (`FrontendConfig::overlap_of_samplable`): the share of what could match that did.
    fn overlap(&self, kf: &KeyFrame, inlier_ratio: f64) -> f64 {
        if !self.cfg.frontend.overlap_of_samplable {
            return inlier_ratio;
        }
        let ceiling = match self.ceiling.get() {
            Some((id, c)) if id == kf.id => c,
            _ => {
                let c = kf
                    .dense
                    .as_ref()
                    .map_or(1.0, |p| self_overlap(p, &self.track_dense));
                self.ceiling.set(Some((kf.id, c)));
                c
            }
        };
        (inlier_ratio / ceiling.max(f64::EPSILON)).min(1.0)
    }

    /// Scenes of boxes and planes have symmetric minima (a cabinet turned by 90 degrees fits
    /// well): a motion relative to the keyframe beyond what the camera can do is refused.
    fn plausible(&self, rel: &Pose) -> bool {
        rel.translation.vector.norm() <= self.cfg.frontend.max_keyframe_translation
            && rel.rotation.angle().to_degrees() <= self.cfg.frontend.max_keyframe_rotation_deg
    }

    fn features<'a>(
        &mut self,
        frame: &RgbdFrame,
        depth: &DepthImage,
        slot: &'a mut Option<Features>,
    ) -> Result<&'a Features> {
        if slot.is_none() {
            *slot = Some(
                self.extractor
                    .extract(&frame.color, depth, &self.intrinsics)?,
            );
        }
        slot.as_ref()
            .ok_or_else(|| SlamError::NotEnough("features".into()))
    }

    /// Dense alignment against the newest keyframe from the predicted poses, then from a
    /// feature RANSAC seed; returns `T_world_cam`.
    fn track_keyframe(
        &mut self,
        frame: &RgbdFrame,
        depth: &DepthImage,
        pyr: &Pyramid,
        features: &mut Option<Features>,
        predicted: &[Pose],
    ) -> Result<Option<(Pose, DenseResult)>> {
        let Some(kf) = self.reference_keyframe().cloned() else {
            return Ok(None);
        };
        let Some(target) = kf.dense.clone() else {
            return Ok(None);
        };
        // Seeds: the predictions, then the keyframe's own pose. Dense alignment has local
        // minima, so a seed is only taken at once when it is clearly good; otherwise the best
        // overlap over all seeds wins.
        let mut seeds: Vec<Pose> = predicted.iter().map(|p| kf.pose.inverse() * p).collect();
        seeds.push(Pose::identity());
        let mut best: Option<DenseResult> = None;
        for seed in seeds {
            let Ok(r) = align(pyr, &target, &seed, &self.track_dense) else {
                continue;
            };
            if !dense_ok(&r, &self.cfg.dense) || !self.plausible(&r.pose) {
                continue;
            }
            let sure = self.overlap(&kf, r.inlier_ratio) >= self.cfg.frontend.confident_overlap;
            if best
                .as_ref()
                .is_none_or(|b| r.inlier_ratio > b.inlier_ratio)
            {
                best = Some(r);
            }
            if sure {
                break;
            }
        }
        if let Some(r) = best {
            return Ok(Some((kf.pose * r.pose, r)));
        }
        self.align_by_features(frame, depth, pyr, features, &kf)
    }

    /// RANSAC over descriptor matches with `kf` seeds a dense alignment.
    fn align_by_features(
        &mut self,
        frame: &RgbdFrame,
        depth: &DepthImage,
        pyr: &Pyramid,
        features: &mut Option<Features>,
        kf: &KeyFrame,
    ) -> Result<Option<(Pose, DenseResult)>> {
        let Some(target) = kf.dense.as_ref() else {
            return Ok(None);
        };
        let mut kf = kf.clone();
        // Its features may still be deferred (the backend has not sent them back yet).
        self.complete_keyframe(&mut kf)?;
        let f = self.features(frame, depth, features)?;
        let m = match_descriptors(
            &f.descriptors,
            &kf.features.descriptors,
            self.cfg.features.ratio,
            self.cfg.features.mutual,
        )?;
        let src: Vec<_> = m.iter().map(|&(q, _)| f.points[q]).collect();
        let dst: Vec<_> = m.iter().map(|&(_, t)| kf.features.points[t]).collect();
        let Ok(fit) = ransac(&src, &dst, &self.cfg.ransac) else {
            return Ok(None);
        };
        let plausible = |r: &DenseResult| -> bool {
            let d = fit.pose.inverse() * r.pose;
            d.translation.vector.norm() <= self.cfg.frontend.max_keyframe_translation
                && d.rotation.angle().to_degrees() <= self.cfg.frontend.max_keyframe_rotation_deg
        };
        Ok(align(pyr, target, &fit.pose, &self.cfg.dense)
            .ok()
            .filter(|r| dense_ok(r, &self.cfg.dense) && plausible(r))
            .map(|r| (kf.pose * r.pose, r)))
    }

    /// Tries the recent keyframes from the pose the motion model extrapolates since tracking
    /// was lost and at their own poses, then the keyframes with the most descriptor matches
    /// (RANSAC-seeded).
    fn relocalise(
        &mut self,
        frame: &RgbdFrame,
        depth: &DepthImage,
        pyr: &Pyramid,
        features: &mut Option<Features>,
        now: Stamp,
    ) -> Result<Option<(Pose, DenseResult)>> {
        let recent: Vec<KeyFrame> = self
            .keyframes
            .recent(self.cfg.frontend.local_map_keyframes)
            .iter()
            .rev()
            .cloned()
            .collect();
        let extrapolated = self.lost_since.map(|p| self.motion.predict(&p, now));
        for kf in &recent {
            let Some(target) = kf.dense.as_ref() else {
                continue;
            };
            let seeds = extrapolated
                .map(|p| kf.pose.inverse() * p)
                .into_iter()
                .chain(std::iter::once(Pose::identity()));
            for seed in seeds {
                if let Ok(r) = align(pyr, target, &seed, &self.cfg.dense) {
                    if dense_ok(&r, &self.cfg.dense) && self.plausible(&r.pose) {
                        return Ok(Some((kf.pose * r.pose, r)));
                    }
                }
            }
        }
        let f = self.features(frame, depth, features)?.clone();
        // A map larger than `relocalise_shortlist_above` keyframes votes over the place index's
        // shortlist only; a smaller one over every keyframe (a shortlist of 8 lost 79 of the
        // loop flight's frames against 7).
        let bag = match self.places.vocabulary() {
            Some(v) if self.keyframes.len() > self.cfg.places.relocalise_shortlist_above => {
                Some(v.quantise(&f.descriptors)?)
            }
            _ => None,
        };
        let pool: Vec<&KeyFrame> = self.keyframes.iter().collect();
        let mut votes = Vec::new();
        for kf in shortlist(pool, bag.as_ref(), &self.places, &self.cfg) {
            let m = match_descriptors(
                &f.descriptors,
                &kf.features.descriptors,
                self.cfg.features.ratio,
                self.cfg.features.mutual,
            )?;
            votes.push((m.len(), kf.clone()));
        }
        votes.sort_by_key(|(m, _)| std::cmp::Reverse(*m));
        for (_, kf) in votes
            .into_iter()
            .take(self.cfg.frontend.relocalise_candidates)
        {
            if let Some(r) = self.align_by_features(frame, depth, pyr, features, &kf)? {
                return Ok(Some(r));
            }
        }
        Ok(None)
    }

    fn add_keyframe(
        &mut self,
        frame: &RgbdFrame,
        depth: &DepthImage,
        pose: Pose,
        pyr: Pyramid,
        features: Option<Features>,
    ) -> Result<KeyFrame> {
        // Feature extraction costs about three frames' tracking: unless this frame's features
        // exist already, the backend (or the first one to need them) extracts them.
        let (features, pending) = match features {
            Some(f) => (f, None),
            None if self.cfg.frontend.defer_keyframe_features => (
                Features::empty(),
                Some(Arc::new(KeyFrameSource {
                    color: frame.color.clone(),
                    depth: depth.clone(),
                    intrinsics: self.intrinsics.clone(),
                })),
            ),
            None => (
                self.extractor
                    .extract(&frame.color, depth, &self.intrinsics)?,
                None,
            ),
        };
        let cloud =
            Cloud::from_frame(Some(&frame.color), depth, &self.intrinsics, &self.cfg.cloud)?;
        let anchor = self.reference_keyframe().map(|k| (k.id, k.pose));
        let kf = KeyFrame {
            anchor,
            id: self.keyframes.next_id(),
            seq: frame.seq,
            timestamp_ns: frame.timestamp_ns,
            pose,
            cloud: Arc::new(cloud),
            features: Arc::new(features),
            dense: Some(Arc::new(pyr)),
            pending,
        };
        self.keyframes.push(kf.clone());
        self.reference = None;
        Ok(kf)
    }
}
