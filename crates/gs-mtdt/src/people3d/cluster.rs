//! Euclidean clustering of the voxels above the floor: union-find over the voxel grid (a
//! voxel's neighbours are looked up by key: no kd-tree needed at one point per voxel).

use super::config::ClusterConfig;
use super::voxel::VoxelGrid;

/// Groups the voxels whose height lies in the config's band into connected clusters
/// (indices into `grid.voxels`, ascending; clusters ordered by their first voxel); clusters
/// smaller than `min_voxels` are dropped.
pub fn cluster_voxels(grid: &VoxelGrid, heights: &[f64], cfg: &ClusterConfig) -> Vec<Vec<u32>> {
    let n = grid.voxels.len();
    let candidate: Vec<bool> = heights
        .iter()
        .map(|&h| h > cfg.min_height && h < cfg.max_height)
        .collect();
    let r = cfg.neighbour_radius.max(1);
    // Connectivity is symmetric: each pair needs testing once, so only the offsets after
    // (0, 0, 0) in lexicographic order are looked up (13 of 26 at radius 1).
    let forward: Vec<[i32; 3]> = (-r..=r)
        .flat_map(|dx| (-r..=r).flat_map(move |dy| (-r..=r).map(move |dz| [dx, dy, dz])))
        .filter(|o| *o > [0, 0, 0])
        .collect();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    for i in (0..n).filter(|&i| candidate[i]) {
        let k = grid.voxels[i].key;
        for o in &forward {
            let nk = [k[0] + o[0], k[1] + o[1], k[2] + o[2]];
            if let Some(j) = grid.index.get(&nk) {
                if candidate[j as usize] {
                    union(&mut parent, i as u32, j);
                }
            }
        }
    }
    let mut slot = vec![u32::MAX; n];
    let mut clusters: Vec<Vec<u32>> = Vec::new();
    for i in (0..n).filter(|&i| candidate[i]) {
        let root = find(&mut parent, i as u32) as usize;
        if slot[root] == u32::MAX {
            slot[root] = clusters.len() as u32;
            clusters.push(Vec::new());
        }
        clusters[slot[root] as usize].push(i as u32);
    }
    clusters.retain(|c| c.len() >= cfg.min_voxels);
    clusters
}

/// The root of `i`'s set, halving the path on the way.
fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

/// Joins the sets of `a` and `b` (the smaller root wins, so roots stay deterministic).
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        parent[hi as usize] = lo;
    }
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
    #[test]
    fn a_u_shape_found_from_either_arm_is_one_cluster() {
        // Two columns joined only by a bar at the top: the arms meet far from where either
        // starts, which union-find must still join.
        let mut pts = column(0.0, 3.0, 1.8);
        pts.extend(column(0.6, 3.0, 1.8));
        let mut x = 0.0;
        while x < 0.7 {
            pts.push(CloudPoint {
                p: Vector3::new(x, -1.77, 3.0),
                rgb: [0; 3],
            });
            x += 0.03;
        }
        let grid = VoxelGrid::build(&pts, 0.06);
        let heights: Vec<f64> = grid.voxels.iter().map(|v| -v.centroid.y as f64).collect();
        let clusters = cluster_voxels(&grid, &heights, &ClusterConfig::default());
        assert_eq!(clusters.len(), 1);
        let cfg = ClusterConfig::default();
        let candidates = heights
            .iter()
            .filter(|&&h| h > cfg.min_height && h < cfg.max_height)
            .count();
        assert_eq!(clusters[0].len(), candidates);
        assert!(clusters[0].windows(2).all(|w| w[0] < w[1]), "ascending");
    }
}
