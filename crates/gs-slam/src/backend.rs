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
use crate::places::PlaceIndex;
use crate::pose_graph::{optimise_from, Edge, EdgeKind};
use crate::rigid::ransac;
use crate::Result;
use gs_core::{KeyFrameId, Pose};
use nalgebra::Matrix6;
use std::sync::Arc;
use std::time::Instant;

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
    /// The place index's vocabulary and the keyframes newly indexed (for the frontend's
    /// relocalisation; merge with [`PlaceIndex::merge`]).
    pub places: PlaceIndex,
    /// Where the time went.
    pub timing: BackendTiming,
}

/// Seconds one keyframe spent in each part of the backend (wall clock).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BackendTiming {
    /// Deferred feature extraction.
    pub features: f64,
    /// Odometry edges to the previous keyframes.
    pub odometry: f64,
    /// Loop candidates (descriptor votes and proximity).
    pub loop_search: f64,
    /// Geometric verification of the candidates.
    pub loop_verify: f64,
    /// Place index: the new keyframe's words (learning the vocabulary once).
    pub places: f64,
    /// Pose-graph optimisation.
    pub optimise: f64,
}

impl BackendTiming {
    /// All parts together.
    pub fn total(&self) -> f64 {
        self.features
            + self.odometry
            + self.loop_search
            + self.loop_verify
            + self.places
            + self.optimise
    }
}

/// Seconds since `t`, restarting it.
fn lap(t: &mut Instant) -> f64 {
    let now = Instant::now();
    let s = now.duration_since(*t).as_secs_f64();
    *t = now;
    s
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
    /// Bags of words of the keyframes (loop candidate shortlist).
    places: PlaceIndex,
    /// Keyframes mapped in a hurry without features since the last one with them (`None`
    /// before the first with them).
    bare_run: Option<usize>,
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
            places: PlaceIndex::default(),
            bare_run: None,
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
        self.add_keyframe_in(kf, false)
    }

    /// [`Backend::add_keyframe`]; `hurry` when more keyframes wait behind this one: a keyframe
    /// whose features were deferred is then mapped without them (odometry edges only: no
    /// place words, no loop search), except every `busy_features_every`-th, so loops can
    /// still close. Extraction is most of a keyframe's cost (SIFT, 115 of 176 ms on the
    /// open-air yard) and a backend that falls behind stalls the frontend.
    pub fn add_keyframe_in(&mut self, kf: KeyFrame, hurry: bool) -> Result<BackendUpdate> {
        let mut kf = kf;
        // The frontend's pose is relative to its (possibly older) view of the map: re-anchor on
        // the optimised pose of the keyframe it was tracked against (the newest, or an older
        // one tracking came back to).
        let anchor = kf.anchor.take();
        if let Some((id, front)) = anchor {
            if let Some(reference) = self.keyframes.get(id) {
                kf.pose = renormalise(&(reference.pose * front.inverse() * kf.pose));
            }
        }
        let idx = self.keyframes.len();
        let mut update = BackendUpdate::default();
        let mut t = Instant::now();
        let every = self.cfg.threading.busy_features_every;
        let bare = hurry && kf.pending.is_some() && self.bare_run.is_some_and(|n| n + 1 < every);
        if bare {
            // The images are dropped here and, through the update, in the frontend's copy.
            kf.pending = None;
            update.features = Some((kf.id, kf.features.clone()));
            self.bare_run = self.bare_run.map(|n| n + 1);
        } else if kf.pending.is_some() {
            self.bare_run = Some(0);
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
        update.timing.features = lap(&mut t);
        // The newest keyframes, and the one tracking came back to when it is older.
        let recent = self.keyframes.recent(self.cfg.backend.odometry_edges);
        let older = anchor
            .and_then(|(id, _)| self.keyframes.get(id))
            .filter(|r| recent.first().is_none_or(|f| r.id.0 < f.id.0));
        for prev in older.into_iter().chain(recent) {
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
            let reference = anchor.and_then(|(id, _)| self.keyframes.get(id));
            if let Some(prev) = reference.or(self.keyframes.last()) {
                update.edges.push(Edge {
                    from: prev.id.0 as usize,
                    to: idx,
                    measurement: prev.pose.inverse() * kf.pose,
                    information: Matrix6::identity() * FALLBACK_INFORMATION,
                    kind: EdgeKind::Odometry,
                });
            }
        }
        update.timing.odometry = lap(&mut t);
        let bag = match self.places.vocabulary() {
            Some(v) if !bare => Some(Arc::new(v.quantise(&kf.features.descriptors)?)),
            _ => None,
        };
        let cands = if self.cfg.backend.loop_closure && !bare {
            candidates(
                &kf,
                bag.as_deref(),
                &self.keyframes,
                &self.places,
                &self.cfg,
            )?
        } else {
            Vec::new()
        };
        update.timing.loop_search = lap(&mut t);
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
        update.timing.loop_verify = lap(&mut t);
        self.loops += update.loops;
        let id = self.keyframes.push(kf);
        let indexed = match bag {
            Some(b) => {
                self.places.insert(id, b);
                vec![id]
            }
            // Nothing to index.
            None if bare => Vec::new(),
            // Learns the vocabulary once enough keyframes have features, then indexes them all.
            None => self.places.update(&self.keyframes, &self.cfg.places)?,
        };
        update.places = self.places.delta(&indexed);
        update.timing.places = lap(&mut t);
        self.edges.extend(update.edges.iter().cloned());
        if idx > 0 {
            let w = self.cfg.pose_graph.local_window;
            let fixed = if update.loops > 0 || w == 0 {
                1
            } else {
                self.keyframes.len().saturating_sub(w)
            };
            update.optimised = Some(self.optimise_window(fixed)?);
        }
        update.timing.optimise = lap(&mut t);
        Ok(update)
    }

    /// Optimises the whole graph; returns every keyframe's new pose.
    pub fn optimise(&mut self) -> Result<Vec<(KeyFrameId, Pose)>> {
        self.optimise_window(1)
    }

    /// Optimises keyframes `fixed..` with the older ones held; returns every keyframe's pose.
    fn optimise_window(&mut self, fixed: usize) -> Result<Vec<(KeyFrameId, Pose)>> {
        let mut nodes: Vec<Pose> = self.keyframes.iter().map(|k| k.pose).collect();
        optimise_from(&mut nodes, &self.edges, &self.cfg.pose_graph, fixed)?;
        let ids: Vec<KeyFrameId> = self.keyframes.iter().map(|k| k.id).collect();
        let out: Vec<(KeyFrameId, Pose)> = ids.into_iter().zip(nodes).collect();
        for (id, p) in &out {
            self.keyframes.set_pose(*id, *p);
        }
        Ok(out)
    }
}
