//! The backend, fed keyframe by keyframe (off the frame path): multi-edge odometry to several
//! previous keyframes (dense RGB-D alignment, GICP for keyframes without images), loop closure,
//! pose-graph optimisation.

use crate::config::SlamConfig;
use crate::dense::align;
use crate::features::{FeatureExtractor, Features};
use crate::frontend::dense_ok;
use crate::icp::{gicp_anchored, renormalise, Anchors};
use crate::keyframes::{KeyFrame, KeyFrames};
use crate::loop_closure::{candidates, verify};
use crate::matching::matched_points;
use crate::pose_graph::{optimise, Edge, EdgeKind};
use crate::rigid::ransac;
use crate::Result;
use gs_core::{KeyFrameId, Pose};
use nalgebra::Matrix6;
use std::sync::Arc;

/// Information of the fallback edge that keeps the graph connected when no alignment works.
const FALLBACK_INFORMATION: f64 = 1.0;

/// What one keyframe changed.
#[derive(Debug, Clone, Default)]
pub struct BackendUpdate {
    /// New edges (ids of `from` and `to` keyframes, with kind).
    pub edges: Vec<Edge>,
    /// Loops closed by this keyframe.
    pub loops: usize,
    /// Optimised poses of every keyframe, when the graph was optimised.
    pub optimised: Option<Vec<(KeyFrameId, Pose)>>,
    /// The features the backend extracted for a keyframe the frontend deferred them for.
    pub features: Option<(KeyFrameId, Arc<Features>)>,
}

/// Pose graph over keyframes.
pub struct Backend {
    cfg: SlamConfig,
    keyframes: KeyFrames,
    edges: Vec<Edge>,
    loops: usize,
    /// Made on the first deferred keyframe (OpenCV objects are created on the thread that uses
    /// them).
    extractor: Option<FeatureExtractor>,
}

impl Backend {
    /// An empty backend.
    pub fn new(cfg: &SlamConfig) -> Self {
        Self {
            cfg: cfg.clone(),
            keyframes: KeyFrames::default(),
            edges: Vec::new(),
            loops: 0,
            extractor: None,
        }
    }

    /// The keyframes at their optimised poses.
    pub fn keyframes(&self) -> &KeyFrames {
        &self.keyframes
    }

    /// All edges so far.
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// Loops closed so far.
    pub fn loops(&self) -> usize {
        self.loops
    }

    /// Adds a keyframe from the frontend: edges, loop search, optimisation.
    pub fn add_keyframe(&mut self, kf: KeyFrame) -> Result<BackendUpdate> {
        let mut kf = kf;
        // The frontend's pose is relative to its (possibly older) view of the map: re-anchor on
        // the previous keyframe's optimised pose.
        if let Some(prev) = self.keyframes.last() {
            if let Some(prev_front) = kf.anchor.take() {
                kf.pose = renormalise(&(prev.pose * prev_front.inverse() * kf.pose));
            }
        }
        let idx = self.keyframes.len();
        let mut update = BackendUpdate::default();
        if kf.pending.is_some() {
            let ex = match self.extractor.as_mut() {
                Some(ex) => ex,
                None => self
                    .extractor
                    .insert(FeatureExtractor::new(&self.cfg.features)?),
            };
            if kf.complete(ex)? {
                update.features = Some((kf.id, kf.features.clone()));
            }
        }
        for prev in self.keyframes.recent(self.cfg.backend.odometry_edges) {
            if let (Some(a), Some(b)) = (&kf.dense, &prev.dense) {
                let init = prev.pose.inverse() * kf.pose;
                if let Ok(r) = align(a, b, &init, &self.cfg.dense) {
                    let d = init.inverse() * r.pose;
                    // The frontend's estimate is good to centimetres: an edge far from it
                    // fell into a symmetric false minimum.
                    let near = d.translation.vector.norm() <= self.cfg.backend.edge_max_translation
                        && d.rotation.angle().to_degrees()
                            <= self.cfg.backend.edge_max_rotation_deg;
                    if dense_ok(&r, &self.cfg.dense) && near {
                        update.edges.push(Edge {
                            from: prev.id.0 as usize,
                            to: idx,
                            measurement: r.pose,
                            information: r.information,
                            kind: EdgeKind::Odometry,
                        });
                    }
                }
                continue;
            }
            let mut init = prev.pose.inverse() * kf.pose;
            let (src, dst) = matched_points(&kf.features, &prev.features, &self.cfg.features)?;
            let (mut a_src, mut a_dst) = (Vec::new(), Vec::new());
            if let Ok(fit) = ransac(&src, &dst, &self.cfg.ransac) {
                (a_src, a_dst) = fit.inlier_points(&src, &dst);
                // Trust the estimate unless the features disagree with it clearly.
                if (fit.pose.inverse() * init).translation.vector.norm()
                    > self.cfg.ransac.inlier_threshold
                {
                    init = fit.pose;
                }
            }
            let anchors = Anchors {
                source: &a_src,
                target: &a_dst,
                weight: self.cfg.icp.feature_weight,
            };
            if let Ok(r) = gicp_anchored(&kf.cloud, &prev.cloud, &init, &anchors, &self.cfg.icp) {
                if r.fitness >= self.cfg.frontend.min_fitness
                    && r.rmse <= self.cfg.frontend.max_rmse
                {
                    update.edges.push(Edge {
                        from: prev.id.0 as usize,
                        to: idx,
                        measurement: r.pose,
                        information: r.information,
                        kind: EdgeKind::Odometry,
                    });
                }
            }
        }
        if update.edges.is_empty() {
            if let Some(prev) = self.keyframes.last() {
                update.edges.push(Edge {
                    from: prev.id.0 as usize,
                    to: idx,
                    measurement: prev.pose.inverse() * kf.pose,
                    information: Matrix6::identity() * FALLBACK_INFORMATION,
                    kind: EdgeKind::Odometry,
                });
            }
        }
        let cands = if self.cfg.backend.loop_closure {
            candidates(&kf, &self.keyframes, &self.cfg)?
        } else {
            Vec::new()
        };
        for c in cands {
            let Some(old) = self.keyframes.get(c.id) else {
                continue;
            };
            if let Some(r) = verify(&kf, old, &c.matches, &self.cfg) {
                update.edges.push(Edge {
                    from: c.id.0 as usize,
                    to: idx,
                    measurement: r.pose,
                    information: r.information,
                    kind: EdgeKind::Loop,
                });
                update.loops += 1;
            }
        }
        self.loops += update.loops;
        self.keyframes.push(kf);
        self.edges.extend(update.edges.iter().cloned());
        if idx > 0 {
            update.optimised = Some(self.optimise()?);
        }
        Ok(update)
    }

    /// Optimises the whole graph; returns every keyframe's new pose.
    pub fn optimise(&mut self) -> Result<Vec<(KeyFrameId, Pose)>> {
        let mut nodes: Vec<Pose> = self.keyframes.iter().map(|k| k.pose).collect();
        optimise(&mut nodes, &self.edges, &self.cfg.pose_graph)?;
        let ids: Vec<KeyFrameId> = self.keyframes.iter().map(|k| k.id).collect();
        let out: Vec<(KeyFrameId, Pose)> = ids.into_iter().zip(nodes).collect();
        for (id, p) in &out {
            self.keyframes.set_pose(*id, *p);
        }
        Ok(out)
    }
}
