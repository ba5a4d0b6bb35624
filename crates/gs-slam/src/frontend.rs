//! Tracking on the frame path: frame-to-model GICP against the fused local map of recent
//! keyframes, seeded by the motion model and by feature RANSAC; keyframe selection by motion
//! and overlap; tracking loss detected by fitness and recovered by relocalising.

use crate::cloud::{fuse, Cloud};
use crate::config::SlamConfig;
use crate::features::{FeatureExtractor, Features};
use crate::icp::{gicp_anchored, Anchors, IcpResult};
use crate::keyframes::{KeyFrame, KeyFrames};
use crate::matching::{match_descriptors, matched_points};
use crate::rigid::ransac;
use crate::{Result, SlamError};
use gs_core::{Intrinsics, KeyFrameId, Pose, RgbdFrame};
use serde::{Deserialize, Serialize};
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

/// The tracking frontend.
pub struct Frontend {
    cfg: SlamConfig,
    intrinsics: Intrinsics,
    extractor: FeatureExtractor,
    keyframes: KeyFrames,
    model: Option<Cloud>,
    last_pose: Option<Pose>,
    velocity: Pose,
}

impl Frontend {
    /// A frontend for one camera.
    pub fn new(cfg: &SlamConfig, intrinsics: &Intrinsics) -> Result<Self> {
        intrinsics.validate()?;
        Ok(Self {
            cfg: cfg.clone(),
            intrinsics: intrinsics.clone(),
            extractor: FeatureExtractor::new(&cfg.features)?,
            keyframes: KeyFrames::default(),
            model: None,
            last_pose: None,
            velocity: Pose::identity(),
        })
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
        let cloud =
            Cloud::from_frame(Some(&frame.color), depth, &self.intrinsics, &self.cfg.cloud)?;
        let features = self
            .extractor
            .extract(&frame.color, depth, &self.intrinsics)?;
        if self.keyframes.is_empty() {
            let pose = frame.pose_hint.unwrap_or_else(Pose::identity);
            let kf = self.add_keyframe(frame, pose, cloud, features)?;
            self.last_pose = Some(pose);
            return Ok(TrackOutput {
                pose: Some(pose),
                state: TrackingState::Initialised,
                reference: Some((kf.id, Pose::identity())),
                new_keyframe: Some(kf),
                fitness: 1.0,
            });
        }
        let tracked = match self.last_pose {
            Some(last) => self.track_model(&cloud, &features, &[last * self.velocity, last])?,
            None => None,
        };
        let (res, state) = match tracked {
            Some(r) => (r, TrackingState::Tracking),
            None => match self.relocalise(&cloud, &features)? {
                Some(r) => (r, TrackingState::Relocalised),
                None => {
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
        let pose = res.pose;
        if let Some(last) = self.last_pose {
            self.velocity = last.inverse() * pose;
        } else {
            self.velocity = Pose::identity();
        }
        self.last_pose = Some(pose);
        let last_kf = self
            .keyframes
            .last()
            .ok_or_else(|| SlamError::NotEnough("no keyframe".into()))?;
        let rel = last_kf.pose.inverse() * pose;
        let moved = rel.translation.vector.norm() > self.cfg.frontend.keyframe_translation
            || rel.rotation.angle().to_degrees() > self.cfg.frontend.keyframe_rotation_deg
            || res.fitness < self.cfg.frontend.keyframe_min_overlap;
        let last_id = last_kf.id;
        if moved || state == TrackingState::Relocalised {
            let kf = self.add_keyframe(frame, pose, cloud, features)?;
            return Ok(TrackOutput {
                pose: Some(pose),
                state,
                reference: Some((kf.id, Pose::identity())),
                new_keyframe: Some(kf),
                fitness: res.fitness,
            });
        }
        Ok(TrackOutput {
            pose: Some(pose),
            state,
            reference: Some((last_id, rel)),
            new_keyframe: None,
            fitness: res.fitness,
        })
    }

    /// Applies optimised keyframe poses from the backend and moves the live pose with them.
    pub fn apply_optimised(&mut self, poses: &[(KeyFrameId, Pose)]) -> Result<()> {
        let Some(last) = self.keyframes.last().map(|k| (k.id, k.pose)) else {
            return Ok(());
        };
        for (id, p) in poses {
            self.keyframes.set_pose(*id, *p);
        }
        if let (Some(live), Some(now)) = (self.last_pose, self.keyframes.get(last.0)) {
            // Keep the live pose rigidly attached to the newest keyframe.
            self.last_pose = Some(now.pose * last.1.inverse() * live);
        }
        self.rebuild_model()
    }

    fn accept(&self, r: &IcpResult) -> bool {
        r.fitness >= self.cfg.frontend.min_fitness && r.rmse <= self.cfg.frontend.max_rmse
    }

    fn better(a: Option<IcpResult>, b: IcpResult) -> Option<IcpResult> {
        match a {
            Some(a) if a.fitness >= b.fitness => Some(a),
            _ => Some(b),
        }
    }

    /// Frame-to-model GICP from the motion-model prediction and from feature RANSAC.
    fn track_model(
        &self,
        cloud: &Cloud,
        features: &Features,
        predicted: &[Pose],
    ) -> Result<Option<IcpResult>> {
        let Some(model) = &self.model else {
            return Ok(None);
        };
        let mut seeds = predicted.to_vec();
        // Match each local keyframe on its own: the same landmark in several keyframes would
        // fail the ratio test against a concatenated map.
        let (mut src, mut dst) = (Vec::new(), Vec::new());
        for k in self.keyframes.recent(self.cfg.frontend.local_map_keyframes) {
            let (s, d) = matched_points(features, &k.features, &self.cfg.features)?;
            src.extend(s);
            dst.extend(d.iter().map(|p| k.pose * p));
        }
        let (mut a_src, mut a_dst) = (Vec::new(), Vec::new());
        if let Ok(fit) = ransac(&src, &dst, &self.cfg.ransac) {
            seeds.push(fit.pose);
            (a_src, a_dst) = fit.inlier_points(&src, &dst);
        }
        let anchors = Anchors {
            source: &a_src,
            target: &a_dst,
            weight: self.cfg.icp.feature_weight,
        };
        let mut best = None;
        for seed in seeds {
            if let Ok(r) = gicp_anchored(cloud, model, &seed, &anchors, &self.cfg.icp) {
                if self.accept(&r) {
                    best = Self::better(best, r);
                }
            }
        }
        Ok(best)
    }

    /// Tries the keyframes with the most descriptor matches: RANSAC seed, then GICP.
    fn relocalise(&self, cloud: &Cloud, features: &Features) -> Result<Option<IcpResult>> {
        let mut votes = Vec::new();
        for kf in self.keyframes.iter() {
            let m = match_descriptors(
                &features.descriptors,
                &kf.features.descriptors,
                self.cfg.features.ratio,
                self.cfg.features.mutual,
            )?;
            votes.push((m, kf));
        }
        votes.sort_by_key(|(m, _)| std::cmp::Reverse(m.len()));
        // Texture-poor views: also try the model from the recent keyframes' own poses.
        let recent: Vec<Pose> = self
            .keyframes
            .recent(self.cfg.frontend.local_map_keyframes)
            .iter()
            .rev()
            .map(|k| k.pose)
            .collect();
        if let Some(r) = self.track_model(cloud, features, &recent)? {
            return Ok(Some(r));
        }
        for (m, kf) in votes
            .into_iter()
            .take(self.cfg.frontend.relocalise_candidates)
        {
            let src: Vec<_> = m.iter().map(|&(q, _)| features.points[q]).collect();
            let dst: Vec<_> = m.iter().map(|&(_, t)| kf.features.points[t]).collect();
            let Ok(fit) = ransac(&src, &dst, &self.cfg.ransac) else {
                continue;
            };
            let (a_src, a_dst) = fit.inlier_points(&src, &dst);
            let anchors = Anchors {
                source: &a_src,
                target: &a_dst,
                weight: self.cfg.icp.feature_weight,
            };
            let Ok(mut r) = gicp_anchored(cloud, &kf.cloud, &fit.pose, &anchors, &self.cfg.icp)
            else {
                continue;
            };
            if self.accept(&r) {
                r.pose = kf.pose * r.pose;
                return Ok(Some(r));
            }
        }
        Ok(None)
    }

    fn add_keyframe(
        &mut self,
        frame: &RgbdFrame,
        pose: Pose,
        cloud: Cloud,
        features: Features,
    ) -> Result<KeyFrame> {
        let anchor = self.keyframes.last().map(|k| k.pose);
        let kf = KeyFrame {
            anchor,
            id: self.keyframes.next_id(),
            seq: frame.seq,
            timestamp_ns: frame.timestamp_ns,
            pose,
            cloud: Arc::new(cloud),
            features: Arc::new(features),
        };
        self.keyframes.push(kf.clone());
        self.rebuild_model()?;
        Ok(kf)
    }

    /// Fuses the recent keyframes into the world-frame model the next frames track against.
    fn rebuild_model(&mut self) -> Result<()> {
        let recent = self.keyframes.recent(self.cfg.frontend.local_map_keyframes);
        let parts: Vec<(&Cloud, Pose)> =
            recent.iter().map(|k| (k.cloud.as_ref(), k.pose)).collect();
        self.model = Some(fuse(&parts, self.cfg.cloud.voxel, &self.cfg.cloud)?);
        Ok(())
    }
}
