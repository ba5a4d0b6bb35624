//! The CPU work behind the SLAM endpoints and jobs (run on blocking threads): map products from
//! the stored keyframes at their latest poses, pose-graph re-optimisation over the stored edges,
//! and the trajectory at the latest keyframe poses.

use super::occupancy_frame::GridFrame;
use crate::pipeline::stages::slam::{pose_moved, tum};
use crate::pipeline::stages::slam_codec::{decode_color, decode_depth};
use crate::store::{EdgeRecord, KeyframeImages, KeyframeMeta, KeyframePose, TrajectoryRow};
use gs_core::pose::pose_from_tum;
use gs_core::{Intrinsics, KeyFrameId, Pose};
use gs_slam::cloud::Cloud;
use gs_slam::config::OctreeConfig;
use gs_slam::features::Features;
use gs_slam::keyframes::{KeyFrame, KeyFrames};
use gs_slam::map::{fuse_keyframes, occupancy, to_pcd, to_ply};
use gs_slam::octree::OcTree;
use gs_slam::pose_graph::{optimise, Edge, OptimiseReport};
use gs_slam::SlamConfig;
use nalgebra::Matrix6;
use std::collections::HashMap;
use std::sync::Arc;

/// Camera "down" in the camera frame: without a pose hint the world is the first camera's
/// frame, whose up is -y.
const CAMERA_UP: [f64; 3] = [0.0, -1.0, 0.0];

/// The map products of one map version.
#[derive(Debug, Clone)]
pub struct MapProducts {
    /// ASCII PLY with colours.
    pub ply: Vec<u8>,
    /// ASCII PCD with packed rgb.
    pub pcd: Vec<u8>,
    /// Occupancy grid PNG, or why it could not be made.
    pub occupancy: Result<Vec<u8>, String>,
    /// OctoMap binary octree at the default leaf size, or why it could not be made.
    pub octree: Result<Vec<u8>, String>,
    /// Points in the fused cloud.
    pub points: usize,
    /// Grid size in cells (0 when it failed).
    pub grid: (u32, u32),
    /// Where the grid lies in the world (None when there is no grid).
    pub frame: Option<GridFrame>,
}

/// Map products with the map version they were built from.
pub type VersionedProducts = (u64, MapProducts);

/// A TUM pose as a `Pose`; a stored pose that is not one is a corrupt row.
pub fn pose_of(p: &[f64; 7]) -> crate::Result<Pose> {
    pose_from_tum([p[0], p[1], p[2]], [p[3], p[4], p[5], p[6]])
        .map_err(|e| crate::Error::Internal(format!("stored pose: {e}")))
}

/// Each row's pose at the latest keyframe poses: latest kf pose * T_kf_cam when the row has a
/// reference, the tracked pose otherwise.
pub fn latest_trajectory(
    rows: &[TrajectoryRow],
    keyframes: &[KeyframeMeta],
) -> crate::Result<Vec<Option<[f64; 7]>>> {
    let kfs: HashMap<u64, Pose> = keyframes
        .iter()
        .map(|k| Ok((k.kf_id, pose_of(&k.pose)?)))
        .collect::<crate::Result<_>>()?;
    rows.iter()
        .map(|r| {
            let Some(pose) = r.pose else {
                return Ok(None);
            };
            Ok(Some(
                match r.reference.and_then(|(k, rel)| Some((kfs.get(&k)?, rel))) {
                    Some((kf, rel)) => tum(&(kf * pose_of(&rel)?)),
                    None => pose,
                },
            ))
        })
        .collect()
}

/// The stored keyframes as an arena of clouds at their latest poses (no features).
fn keyframe_arena(
    keyframes: &[KeyframeImages],
    intrinsics: &Intrinsics,
    depth_scale: f32,
    cfg: &SlamConfig,
) -> crate::Result<KeyFrames> {
    let mut arena = KeyFrames::default();
    for k in keyframes {
        let bad = |e: String| crate::Error::Internal(format!("keyframe {}: {e}", k.kf_id));
        let color = decode_color(&k.color_jpeg).map_err(bad)?;
        let depth = decode_depth(&k.depth_png, depth_scale).map_err(bad)?;
        let cloud = Cloud::from_frame(Some(&color), &depth, intrinsics, &cfg.cloud)
            .map_err(|e| bad(e.to_string()))?;
        arena.push(KeyFrame {
            id: KeyFrameId(k.kf_id),
            seq: k.seq,
            timestamp_ns: 0,
            pose: pose_of(&k.pose)?,
            cloud: Arc::new(cloud),
            // The map needs only the clouds.
            features: Arc::new(Features::empty()),
            pending: None,
            anchor: None,
            dense: None,
        });
    }
    Ok(arena)
}

/// The OctoMap binary octree of these keyframes at this leaf size, or why there is none.
fn octree_bt(arena: &KeyFrames, cfg: &OctreeConfig) -> Result<Vec<u8>, String> {
    OcTree::from_keyframes(arena, cfg)
        .and_then(|t| t.to_bt())
        .map_err(|e| e.to_string())
}

/// The octree alone at a leaf size other than the default (not cached: asked for rarely).
pub fn build_octree(
    keyframes: &[KeyframeImages],
    intrinsics: &Intrinsics,
    depth_scale: f32,
    resolution: f64,
) -> crate::Result<Result<Vec<u8>, String>> {
    let cfg = SlamConfig::default();
    let arena = keyframe_arena(keyframes, intrinsics, depth_scale, &cfg)?;
    let octree = OctreeConfig {
        resolution,
        ..cfg.map.octree
    };
    Ok(octree_bt(&arena, &octree))
}

/// Builds the fused cloud (PLY, PCD), the occupancy grid and the octree from stored keyframes.
pub fn build_products(
    keyframes: &[KeyframeImages],
    intrinsics: &Intrinsics,
    depth_scale: f32,
) -> crate::Result<MapProducts> {
    let mut cfg = SlamConfig::default();
    let arena = keyframe_arena(keyframes, intrinsics, depth_scale, &cfg)?;
    if arena
        .iter()
        .next()
        .is_some_and(|k| k.pose == Pose::identity())
    {
        cfg.map.up = CAMERA_UP;
    }
    let map = fuse_keyframes(&arena, &cfg.map);
    let grid = occupancy(&map, &arena, &cfg.map).map_err(|e| e.to_string());
    let size = grid.as_ref().map(|g| (g.width, g.height)).unwrap_or((0, 0));
    let frame = grid.as_ref().ok().map(GridFrame::from);
    let png = grid.and_then(|g| g.to_png().map_err(|e| e.to_string()));
    Ok(MapProducts {
        ply: to_ply(&map),
        pcd: to_pcd(&map),
        occupancy: png,
        octree: octree_bt(&arena, &cfg.map.octree),
        points: map.points.len(),
        grid: size,
        frame,
    })
}

/// What a re-optimisation did.
#[derive(Debug, Clone)]
pub struct Reoptimised {
    /// Keyframe poses that moved (the new map version's poses).
    pub moved: Vec<KeyframePose>,
    /// The optimiser's report.
    pub report: OptimiseReport,
}

/// Optimises the pose graph of the stored edges from the keyframes' latest poses.
pub fn reoptimise(keyframes: &[KeyframeMeta], edges: &[EdgeRecord]) -> crate::Result<Reoptimised> {
    let index: HashMap<u64, usize> = keyframes
        .iter()
        .enumerate()
        .map(|(i, k)| (k.kf_id, i))
        .collect();
    let mut nodes: Vec<Pose> = keyframes
        .iter()
        .map(|k| pose_of(&k.pose))
        .collect::<crate::Result<_>>()?;
    let mut graph = Vec::with_capacity(edges.len());
    for e in edges {
        // An edge to a keyframe whose frame was not stored cannot constrain anything.
        let (Some(&from), Some(&to)) = (index.get(&e.from_kf), index.get(&e.to_kf)) else {
            continue;
        };
        if e.information.len() != 36 {
            return Err(crate::Error::Internal(format!(
                "edge {}->{} has {} information values",
                e.from_kf,
                e.to_kf,
                e.information.len()
            )));
        }
        graph.push(Edge {
            from,
            to,
            measurement: pose_of(&e.relative)?,
            information: Matrix6::from_row_slice(&e.information),
            kind: crate::pipeline::stages::slam::edge_kind_of(e.kind),
        });
    }
    if graph.is_empty() {
        return Err(crate::Error::FailedPrecondition(
            "the session has no pose-graph edges to optimise".into(),
        ));
    }
    let before = nodes.clone();
    let report = optimise(&mut nodes, &graph, &SlamConfig::default().pose_graph)
        .map_err(|e| crate::Error::Internal(format!("pose-graph optimisation: {e}")))?;
    let moved = keyframes
        .iter()
        .zip(before.iter().zip(&nodes))
        .filter(|(_, (a, b))| pose_moved(a, b))
        .map(|(k, (_, p))| KeyframePose {
            kf_id: k.kf_id,
            pose: tum(p),
        })
        .collect();
    Ok(Reoptimised { moved, report })
}
