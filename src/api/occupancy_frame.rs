//! Where the occupancy grid lies in the world, so a client can draw world points (the
//! trajectory, people) on its PNG: pixel (col, row) of world point p is
//! (p·x_axis / cell − origin[0], p·y_axis / cell − origin[1]).
//!
//! gs-slam's `occupancy` returns the cells only; this recomputes its frame from the same
//! inputs and the same rules (horizontal axes from `up`, obstacle band around the mean camera
//! height, a margin of cells), and is trusted only when it gives the grid's exact size.

use gs_slam::config::MapConfig;
use gs_slam::keyframes::KeyFrames;
use gs_slam::map::ColoredCloud;
use nalgebra::Vector3;
use serde::Serialize;
use utoipa::ToSchema;

/// Cells of margin around the map (gs-slam's `GRID_MARGIN`; a change there shows up as a
/// size mismatch, and the frame is then withheld rather than wrong).
const GRID_MARGIN: i64 = 2;
/// Seed axis for the horizontal basis unless `up` is almost along x (gs-slam's rule).
const SEED_SWITCH: f64 = 0.9;

/// The world frame of an occupancy grid.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct GridFrame {
    /// Cell edge, metres.
    pub cell: f64,
    /// World direction of the image's columns (unit vector).
    pub x_axis: [f64; 3],
    /// World direction of the image's rows (unit vector, downwards in the image).
    pub y_axis: [f64; 3],
    /// Cell index of the image's top-left cell along each axis.
    pub origin: [i64; 2],
}

fn horizontal_axes(up: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let seed = if up.x.abs() < SEED_SWITCH {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let a = (seed - up * up.dot(&seed)).normalize();
    (a, up.cross(&a))
}

/// The frame of the grid `occupancy(map, keyframes, cfg)` made, whose size is `size`; None
/// when it cannot be recomputed exactly.
pub fn grid_frame(
    map: &ColoredCloud,
    keyframes: &KeyFrames,
    cfg: &MapConfig,
    size: (u32, u32),
) -> Option<GridFrame> {
    let up = Vector3::from(cfg.up);
    if up.norm() < f64::EPSILON || cfg.cell <= 0.0 {
        return None;
    }
    let up = up.normalize();
    let (ax, ay) = horizontal_axes(&up);
    let cams: Vec<Vector3<f64>> = keyframes
        .iter()
        .map(|k| k.pose.translation.vector)
        .collect();
    if cams.is_empty() {
        return None;
    }
    let h = cams.iter().map(|c| c.dot(&up)).sum::<f64>() / cams.len() as f64;
    let to_cell = |v: &Vector3<f64>| {
        (
            (v.dot(&ax) / cfg.cell).floor() as i64,
            (v.dot(&ay) / cfg.cell).floor() as i64,
        )
    };
    let cells: Vec<(i64, i64)> = map
        .points
        .iter()
        .map(|p| p.coords)
        .filter(|p| {
            let z = p.dot(&up);
            z >= h - cfg.band_below && z <= h + cfg.band_above
        })
        .chain(cams.iter().copied())
        .map(|v| to_cell(&v))
        .collect();
    let (min_x, max_x) = min_max(cells.iter().map(|c| c.0))?;
    let (min_y, max_y) = min_max(cells.iter().map(|c| c.1))?;
    let (w, hgt) = (
        max_x - min_x + 1 + 2 * GRID_MARGIN,
        max_y - min_y + 1 + 2 * GRID_MARGIN,
    );
    if (w, hgt) != (i64::from(size.0), i64::from(size.1)) {
        tracing::warn!(
            ?size,
            computed = ?(w, hgt),
            "occupancy grid frame does not match the grid; not served"
        );
        return None;
    }
    Some(GridFrame {
        cell: cfg.cell,
        x_axis: ax.into(),
        y_axis: ay.into(),
        origin: [min_x - GRID_MARGIN, min_y - GRID_MARGIN],
    })
}

fn min_max(v: impl Iterator<Item = i64> + Clone) -> Option<(i64, i64)> {
    Some((v.clone().min()?, v.max()?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use gs_core::{KeyFrameId, Pose};
    use gs_slam::cloud::Cloud;
    use gs_slam::features::Features;
    use gs_slam::keyframes::KeyFrame;
    use gs_slam::map::{fuse_keyframes, occupancy};
    use gs_slam::SlamConfig;
    use nalgebra::{Point3, Translation3, UnitQuaternion};
    use std::sync::Arc;

    /// Occupied and free grey values of gs-slam's grid.
    const OCCUPIED: u8 = 0;
    const FREE: u8 = 255;

    /// A keyframe at `pose` seeing a wall 3 m ahead along world +x, 2 m wide.
    fn keyframe(pose: Pose, up: Vector3<f64>) -> KeyFrame {
        let side = up.cross(&Vector3::x());
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..5 {
                let w = Vector3::new(3.0, 0.0, 0.0)
                    + side * (-1.0 + 0.05 * f64::from(i))
                    + up * (-0.1 + 0.05 * f64::from(j));
                pts.push(pose.inverse() * Point3::from(w));
            }
        }
        let cols = vec![[200, 200, 200]; pts.len()];
        let cloud = Cloud::from_points(pts, cols, &SlamConfig::default().cloud).expect("cloud");
        KeyFrame {
            id: KeyFrameId(0),
            seq: 0,
            timestamp_ns: 0,
            pose,
            cloud: Arc::new(cloud),
            features: Arc::new(Features::empty()),
            pending: None,
            anchor: None,
            dense: None,
        }
    }

    fn pixel(f: &GridFrame, p: &Vector3<f64>) -> (i64, i64) {
        let (ax, ay) = (Vector3::from(f.x_axis), Vector3::from(f.y_axis));
        (
            (p.dot(&ax) / f.cell).floor() as i64 - f.origin[0],
            (p.dot(&ay) / f.cell).floor() as i64 - f.origin[1],
        )
    }

    #[test]
    fn world_points_land_on_their_cells_of_the_real_grid() {
        for up in [[0.0, 0.0, 1.0], [0.0, -1.0, 0.0]] {
            let mut cfg = SlamConfig::default().map;
            cfg.up = up;
            let upv = Vector3::from(up);
            let mut kfs = KeyFrames::default();
            for x in [0.0, 1.0] {
                let pose =
                    Pose::from_parts(Translation3::new(x, 0.0, 0.0), UnitQuaternion::identity());
                kfs.push(keyframe(pose, upv));
            }
            let map = fuse_keyframes(&kfs, &cfg);
            let grid = occupancy(&map, &kfs, &cfg).expect("grid");
            let f = grid_frame(&map, &kfs, &cfg, (grid.width, grid.height)).expect("frame");
            let at = |p: &Vector3<f64>| {
                let (c, r) = pixel(&f, p);
                assert!(c >= 0 && r >= 0 && c < grid.width as i64 && r < grid.height as i64);
                grid.cells[(r * i64::from(grid.width) + c) as usize]
            };
            for p in &map.points {
                assert_eq!(at(&p.coords), OCCUPIED, "wall point {p} (up {up:?})");
            }
            for k in kfs.iter() {
                assert_eq!(at(&k.pose.translation.vector), FREE, "camera (up {up:?})");
            }
            // A size that is not the grid's gives no frame instead of a wrong one.
            assert!(grid_frame(&map, &kfs, &cfg, (grid.width + 1, grid.height)).is_none());
        }
    }
}
