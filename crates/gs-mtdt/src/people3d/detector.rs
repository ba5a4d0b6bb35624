//! The detection chain of one frame: depth -> cloud -> voxels -> ground -> clusters ->
//! head subclusters -> proposals -> cues -> fused confidence.

use super::appearance::Appearance;
use super::cloud::{depth_to_cloud, RayTable};
use super::cluster::cluster_voxels;
use super::config::People3dConfig;
use super::cues::face::FaceCue;
use super::cues::hog::HogCue;
use super::cues::motion::MotionCue;
use super::cues::shape::head_shoulder_score;
use super::cues::skin;
use super::cues::{Cue, CueValues, CUE_COUNT};
use super::fusion::{self, fuse, weights};
use super::ground::{GroundTracker, Plane};
use super::low::LowPeople;
use super::proposal::{floats_over_free_space, make_proposal, Proposal};
use super::subcluster::split_by_heads;
use super::voxel::VoxelGrid;
use crate::posture::Posture;
use crate::skeleton::PoseNet;
use crate::Result;
use gs_core::{BBox, ColorImage, DepthImage, Intrinsics};
use nalgebra::Vector3;

/// One detected person, camera frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PersonDetection {
    /// Head centre, metres.
    pub head: Vector3<f64>,
    /// Centroid of the person's points, metres.
    pub centroid: Vector3<f64>,
    /// Height above the floor, metres.
    pub height: f64,
    /// Box in the colour image.
    pub bbox: BBox,
    /// Fused probability of being a person.
    pub confidence: f64,
    /// Each observed cue's l.
    pub cues: CueValues,
    /// Colour histogram of the person's points.
    pub appearance: Appearance,
    /// Standing, sitting or lying, where known: a low person's from the pose network, a
    /// standing-height person's from the height (`None` when neither tells).
    pub posture: Option<Posture>,
}

/// The outcome of one frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameDetections {
    /// The floor used, if one was found.
    pub ground: Option<Plane>,
    /// People at or above the fusion's min confidence.
    pub people: Vec<PersonDetection>,
    /// Geometric proposals evaluated (before the confidence cut).
    pub proposals: usize,
    /// Heads of person-height proposals shown not to be people (nothing stands below them:
    /// coat stands, lamps), camera frame: the tracker keeps new tracks there tentative.
    pub non_people: Vec<Vector3<f64>>,
}

/// The 3D people detector; keeps the floor, the motion voxels and the camera's rays
/// between frames.
#[derive(Debug)]
pub struct PeopleDetector {
    cfg: People3dConfig,
    rays: Option<RayTable>,
    ground: GroundTracker,
    fixed_ground: Option<Plane>,
    hog: Option<HogCue>,
    face: Option<FaceCue>,
    motion: MotionCue,
    weights: [f64; CUE_COUNT],
    low: LowPeople,
}

impl PeopleDetector {
    /// Loads the cue models the config enables.
    pub fn new(cfg: People3dConfig) -> Result<Self> {
        let hog = if cfg.cues.hog.enabled {
            Some(HogCue::new(cfg.cues.hog.clone())?)
        } else {
            None
        };
        let face = if cfg.cues.face.enabled {
            Some(FaceCue::new(cfg.cues.face.clone())?)
        } else {
            None
        };
        Ok(Self {
            rays: None,
            ground: GroundTracker::new(cfg.ground.clone()),
            fixed_ground: None,
            hog,
            face,
            motion: MotionCue::new(cfg.cues.motion.clone()),
            weights: weights(&cfg.cues),
            low: LowPeople::new(cfg.low.clone()),
            cfg,
        })
    }

    /// Gives the detector a pose network for sitting and lying people (`None`: standing
    /// people only, as without one).
    pub fn set_pose_net(&mut self, net: Option<PoseNet>) {
        self.low.set_net(net);
    }

    /// Pose-network passes run on low places so far.
    pub fn low_checks(&self) -> u64 {
        self.low.checks
    }

    /// The configuration in use.
    pub fn config(&self) -> &People3dConfig {
        &self.cfg
    }

    /// Uses `plane` as the floor instead of estimating it (`None` estimates again).
    pub fn set_fixed_ground(&mut self, plane: Option<Plane>) {
        self.fixed_ground = plane;
    }

    /// Detects the people in one registered RGB-D frame.
    pub fn detect(
        &mut self,
        depth: &DepthImage,
        color: Option<&ColorImage>,
        intrinsics: &Intrinsics,
    ) -> Result<FrameDetections> {
        let stride = self.cfg.cloud.stride;
        if !self
            .rays
            .as_ref()
            .is_some_and(|r| r.matches(intrinsics, stride))
        {
            self.rays = Some(RayTable::new(intrinsics, stride));
            self.motion.reset();
        }
        let Some(rays) = self.rays.as_ref() else {
            return Ok(FrameDetections::default());
        };
        let cloud = depth_to_cloud(depth, color, rays, &self.cfg.cloud)?;
        let grid = VoxelGrid::build(&cloud, self.cfg.voxel_size);
        let plane = match self.fixed_ground {
            Some(p) => Some(p),
            None => {
                let pts: Vec<Vector3<f64>> =
                    grid.voxels.iter().map(|v| v.centroid.cast()).collect();
                self.ground.update(&pts)
            }
        };
        let Some(plane) = plane else {
            self.motion.reset();
            return Ok(FrameDetections::default());
        };
        let heights: Vec<f64> = grid
            .voxels
            .iter()
            .map(|v| plane.height_f32(&v.centroid))
            .collect();
        let (e1, e2) = plane.basis();
        let ground_xy: Vec<(f64, f64)> = grid
            .voxels
            .iter()
            .map(|v| {
                let p = v.centroid.cast::<f64>();
                (e1.dot(&p), e2.dot(&p))
            })
            .collect();
        let pc = &self.cfg.proposal;
        let low_active = self.low.active();
        let low_pc = low_active.then(|| self.low_proposal_config());
        let mut proposals: Vec<Proposal> = Vec::new();
        let mut low: Vec<Proposal> = Vec::new();
        let mut non_people = Vec::new();
        for cluster in cluster_voxels(&grid, &heights, &self.cfg.cluster) {
            let parts = split_by_heads(
                &cluster,
                &ground_xy,
                &heights,
                pc.min_height,
                &self.cfg.subcluster,
            );
            if let (true, Some(lpc)) = (parts.is_empty(), &low_pc) {
                // No head at a standing person's height: maybe someone sitting or lying.
                low.extend(make_proposal(
                    &cluster, &grid, &heights, &ground_xy, &plane, intrinsics, lpc,
                ));
                continue;
            }
            for part in parts {
                if let Some(p) =
                    make_proposal(&part, &grid, &heights, &ground_xy, &plane, intrinsics, pc)
                {
                    if floats_over_free_space(
                        &p.voxels, &grid, &heights, &plane, depth, intrinsics, pc,
                    ) {
                        non_people.push(p.head);
                    } else {
                        proposals.push(p);
                    }
                }
            }
        }
        let motion = self.motion_fractions(&proposals, &cloud, &grid);
        let mut people = Vec::new();
        for (prop, moved) in proposals.iter().zip(motion) {
            let mut cues = CueValues::default();
            cues.set(Cue::Motion, self.motion.likelihood(moved));
            cues.set(Cue::Shape, self.shape(prop, &grid, &heights, &ground_xy));
            if let Some(img) = color {
                self.colour_cues(img, prop, &mut cues)?;
            }
            let confidence = fuse(&cues, &self.weights, &self.cfg.fusion);
            if confidence < self.cfg.fusion.min_confidence {
                continue;
            }
            let appearance = appearance_of(prop, &grid);
            people.push(PersonDetection {
                head: prop.head,
                centroid: prop.centroid,
                height: prop.height,
                bbox: prop.bbox,
                confidence,
                cues,
                appearance,
                posture: (prop.height >= self.low.config().standing_above)
                    .then_some(Posture::Standing),
            });
        }
        let verdicts = self.low.judge(&low, color, depth, intrinsics, &plane)?;
        for (prop, verdict) in low.iter().zip(verdicts) {
            let Some(v) = verdict else { continue };
            people.push(PersonDetection {
                head: prop.centroid + v.head_offset,
                centroid: prop.centroid,
                height: prop.height,
                bbox: prop.bbox,
                confidence: self.low.config().confidence,
                cues: CueValues::default(),
                appearance: appearance_of(prop, &grid),
                posture: Some(v.posture),
            });
        }
        Ok(FrameDetections {
            ground: Some(plane),
            people,
            proposals: proposals.len(),
            non_people,
        })
    }

    /// The proposal rules for low people: heights up to a standing person's least, the
    /// low path's footprint.
    fn low_proposal_config(&self) -> super::config::ProposalConfig {
        let l = self.low.config();
        super::config::ProposalConfig {
            min_height: l.min_height,
            max_height: self.cfg.proposal.min_height,
            min_width: l.min_width,
            max_width: l.max_width,
            ..self.cfg.proposal.clone()
        }
    }

    fn motion_fractions(
        &mut self,
        proposals: &[Proposal],
        cloud: &[super::cloud::CloudPoint],
        grid: &VoxelGrid,
    ) -> Vec<Option<f64>> {
        if !self.cfg.cues.motion.enabled {
            return vec![None; proposals.len()];
        }
        let mut owner = vec![u32::MAX; grid.voxels.len()];
        for (j, p) in proposals.iter().enumerate() {
            for &v in &p.voxels {
                owner[v as usize] = j as u32;
            }
        }
        let mut pts = vec![Vec::new(); proposals.len()];
        for (pt, &v) in cloud.iter().zip(&grid.point_voxel) {
            let o = owner[v as usize];
            if o != u32::MAX {
                pts[o as usize].push(pt.p);
            }
        }
        self.motion.changed_fractions(&pts)
    }

    fn shape(
        &self,
        prop: &Proposal,
        grid: &VoxelGrid,
        heights: &[f64],
        ground_xy: &[(f64, f64)],
    ) -> Option<f64> {
        if !self.cfg.cues.shape.enabled {
            return None;
        }
        // The camera stands at the floor origin of the plane basis; across the view ray is
        // the lateral axis.
        let top = prop.height - grid.size as f64 / 2.0;
        let head_i = prop
            .voxels
            .iter()
            .copied()
            .max_by(|a, b| heights[*a as usize].total_cmp(&heights[*b as usize]))?;
        let (hx, hy) = ground_xy[head_i as usize];
        let norm = (hx * hx + hy * hy).sqrt().max(f64::EPSILON);
        let lateral = (-hy / norm, hx / norm);
        let pts: Vec<(f64, f64)> = prop
            .voxels
            .iter()
            .map(|&i| {
                let (x, y) = ground_xy[i as usize];
                let lat = (x - hx) * lateral.0 + (y - hy) * lateral.1;
                (lat, top - heights[i as usize] + grid.size as f64 / 2.0)
            })
            .collect();
        head_shoulder_score(&pts, &self.cfg.cues.shape)
    }

    /// True when the fusion is lazy and the cues still to run cannot change the decision.
    fn decided(&self, cues: &CueValues, pending: &[Cue]) -> bool {
        let f = &self.cfg.fusion;
        f.lazy && fusion::decided(cues, &self.weights, pending, &self.cfg.cues, f)
    }

    fn colour_cues(
        &mut self,
        img: &ColorImage,
        prop: &Proposal,
        cues: &mut CueValues,
    ) -> Result<()> {
        // HOG first (it alone can reject); stop once the rest cannot change the decision.
        if self.decided(cues, &[Cue::Hog, Cue::Face, Cue::Skin]) {
            return Ok(());
        }
        if let Some(hog) = &self.hog {
            let s = hog.score(img, &prop.bbox)?;
            cues.set(Cue::Hog, Some(hog.likelihood(s)));
        }
        if self.decided(cues, &[Cue::Face, Cue::Skin]) {
            return Ok(());
        }
        let mut face_box = None;
        if let Some(face) = &mut self.face {
            face_box = face.detect(img, &prop.head_box)?;
            cues.set(Cue::Face, FaceCue::likelihood(face_box.as_ref()));
        }
        if self.cfg.cues.skin.enabled {
            let region = face_box.unwrap_or(prop.head_box);
            let f = skin::skin_fraction(img, &region, &self.cfg.cues.skin)?;
            cues.set(Cue::Skin, Some(skin::likelihood(f, &self.cfg.cues.skin)));
        }
        Ok(())
    }
}

/// The colour histogram of a proposal's voxels.
fn appearance_of(prop: &Proposal, grid: &VoxelGrid) -> Appearance {
    Appearance::from_colours(prop.voxels.iter().map(|&i| {
        let v = &grid.voxels[i as usize];
        (&v.rgb, v.count as f32)
    }))
}
