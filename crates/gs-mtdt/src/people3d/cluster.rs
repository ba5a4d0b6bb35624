//! Euclidean clustering of the voxels above the floor, by flood fill over the voxel grid
//! (a voxel's neighbours are looked up by key: no kd-tree needed at one point per voxel).

use super::config::ClusterConfig;
use super::voxel::VoxelGrid;

/// Groups the voxels whose height lies in the config's band into connected clusters
/// (indices into `grid.voxels`); clusters smaller than `min_voxels` are dropped.
pub fn cluster_voxels(grid: &VoxelGrid, heights: &[f64], cfg: &ClusterConfig) -> Vec<Vec<u32>> {
    let n = grid.voxels.len();
    let candidate: Vec<bool> = heights
        .iter()
        .map(|&h| h > cfg.min_height && h < cfg.max_height)
        .collect();
    let mut seen = vec![false; n];
    let mut clusters = Vec::new();
    let mut stack = Vec::new();
    let r = cfg.neighbour_radius.max(1);
    for start in 0..n {
        if seen[start] || !candidate[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start as u32);
        let mut members = Vec::new();
        while let Some(i) = stack.pop() {
            members.push(i);
            let k = grid.voxels[i as usize].key;
            for dx in -r..=r {
                for dy in -r..=r {
                    for dz in -r..=r {
                        let nk = [k[0] + dx, k[1] + dy, k[2] + dz];
                        if let Some(&j) = grid.index.get(&nk) {
                            let ju = j as usize;
                            if !seen[ju] && candidate[ju] {
                                seen[ju] = true;
                                stack.push(j);
                            }
                        }
                    }
                }
            }
        }
        if members.len() >= cfg.min_voxels {
            clusters.push(members);
        }
    }
    clusters
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::people3d::cloud::CloudPoint;
    use nalgebra::Vector3;

    fn column(x: f32, z: f32, top: f32) -> Vec<CloudPoint> {
        let mut v = Vec::new();
        let mut y = 0.0;
        while y < top {
            for dx in [0.0, 0.05, 0.1] {
                v.push(CloudPoint {
                    p: Vector3::new(x + dx, -y, z),
                    rgb: [0; 3],
                });
            }
            y += 0.03;
        }
        v
    }

    #[test]
    fn separate_objects_become_separate_clusters_and_floor_is_skipped() {
        let mut pts = column(0.0, 3.0, 1.8);
        pts.extend(column(1.0, 3.0, 1.6));
        // Floor points at height 0 join nothing.
        for i in 0..50 {
            pts.push(CloudPoint {
                p: Vector3::new(i as f32 * 0.05 - 1.0, 0.0, 2.5),
                rgb: [0; 3],
            });
        }
        // A speck too small to be anything.
        pts.push(CloudPoint {
            p: Vector3::new(3.0, -1.0, 3.0),
            rgb: [0; 3],
        });
        let grid = VoxelGrid::build(&pts, 0.06);
        // Camera frame y down, floor at y = 0: height = -y.
        let heights: Vec<f64> = grid.voxels.iter().map(|v| -v.centroid.y as f64).collect();
        let clusters = cluster_voxels(&grid, &heights, &ClusterConfig::default());
        assert_eq!(clusters.len(), 2);
        for c in &clusters {
            let xs: Vec<f32> = c
                .iter()
                .map(|&i| grid.voxels[i as usize].centroid.x)
                .collect();
            let spread = xs.iter().cloned().fold(f32::MIN, f32::max)
                - xs.iter().cloned().fold(f32::MAX, f32::min);
            assert!(spread < 0.3, "a cluster spans both objects");
        }
    }
}
