//! Where the occupancy grid lies in the world, so a client can draw world points (the
//! trajectory, people) on its PNG: pixel (col, row) of world point p is
//! (floor(p·x_axis / cell) − origin[0], floor(p·y_axis / cell) − origin[1]). gs-slam's
//! `occupancy` reports the placement with the cells; this is its JSON form.

use gs_slam::map::OccupancyGrid;
use serde::Serialize;
use utoipa::ToSchema;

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

impl From<&OccupancyGrid> for GridFrame {
    fn from(g: &OccupancyGrid) -> Self {
        Self {
            cell: g.cell,
            x_axis: g.x_axis,
            y_axis: g.y_axis,
            origin: g.origin,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gs_core::{KeyFrameId, Pose};
    use gs_slam::cloud::Cloud;
    use gs_slam::features::Features;
    use gs_slam::keyframes::{KeyFrame, KeyFrames};
    use gs_slam::map::{fuse_keyframes, occupancy};
    use gs_slam::SlamConfig;
    use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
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
            let f = GridFrame::from(&grid);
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
        }
    }
}
