//! Depth image to a voxel-downsampled point cloud with per-point plane covariances (GICP).

use crate::config::CloudConfig;
use crate::{Result, SlamError};
use gs_core::{ColorImage, DepthImage, Intrinsics, Pose};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Matrix3, Point3, Vector3};
use std::collections::HashMap;
use std::num::NonZero;

/// Clouds smaller than this cannot carry plane covariances.
const MIN_CLOUD: usize = 16;

/// A point cloud with colours, plane covariances and a kd-tree over the points.
pub struct Cloud {
    /// Points, metres.
    pub points: Vec<Point3<f64>>,
    /// RGB per point.
    pub colors: Vec<[u8; 3]>,
    /// GICP covariance per point: unit in the local plane, `epsilon` along its normal.
    pub covs: Vec<Matrix3<f64>>,
    tree: ImmutableKdTree<f64, 3>,
}

impl std::fmt::Debug for Cloud {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Cloud({} points)", self.points.len())
    }
}

/// Per voxel: sum of points, sum of colours, count.
type VoxelSum = (Vector3<f64>, [u32; 3], u32);

/// Averages points (and colours) per voxel of edge `voxel`.
pub fn voxel_downsample(
    points: &[Point3<f64>],
    colors: &[[u8; 3]],
    voxel: f64,
) -> (Vec<Point3<f64>>, Vec<[u8; 3]>) {
    let mut cells: HashMap<(i64, i64, i64), VoxelSum> = HashMap::new();
    for (p, c) in points.iter().zip(colors) {
        let key = (
            (p.x / voxel).floor() as i64,
            (p.y / voxel).floor() as i64,
            (p.z / voxel).floor() as i64,
        );
        let e = cells.entry(key).or_insert((Vector3::zeros(), [0; 3], 0));
        e.0 += p.coords;
        for (sum, v) in e.1.iter_mut().zip(c) {
            *sum += *v as u32;
        }
        e.2 += 1;
    }
    let mut keyed: Vec<_> = cells.into_iter().collect();
    // Deterministic order regardless of the hash seed.
    keyed.sort_unstable_by_key(|(k, _)| *k);
    keyed
        .into_iter()
        .map(|(_, (s, c, n))| {
            let nf = n as f64;
            (
                Point3::from(s / nf),
                [(c[0] / n) as u8, (c[1] / n) as u8, (c[2] / n) as u8],
            )
        })
        .unzip()
}

impl Cloud {
    /// Back-projects every `stride`-th valid depth pixel, downsamples, estimates covariances.
    pub fn from_frame(
        color: Option<&ColorImage>,
        depth: &DepthImage,
        k: &Intrinsics,
        cfg: &CloudConfig,
    ) -> Result<Self> {
        if depth.width != k.width || depth.height != k.height {
            return Err(SlamError::InvalidInput(format!(
                "depth {}x{} vs intrinsics {}x{}",
                depth.width, depth.height, k.width, k.height
            )));
        }
        let stride = cfg.stride.max(1) as usize;
        let (mut pts, mut cols) = (Vec::new(), Vec::new());
        for v in (0..depth.height).step_by(stride) {
            for u in (0..depth.width).step_by(stride) {
                let Some(z) = depth.metres(u, v) else {
                    continue;
                };
                let z = z as f64;
                if z < cfg.min_depth || z > cfg.max_depth {
                    continue;
                }
                pts.push(k.back_project(u as f64, v as f64, z));
                cols.push(match color {
                    Some(c) if c.width == depth.width && c.height == depth.height => c.pixel(u, v),
                    _ => [128; 3],
                });
            }
        }
        let (pts, cols) = voxel_downsample(&pts, &cols, cfg.voxel);
        Self::from_points(pts, cols, cfg)
    }

    /// Builds the kd-tree and the plane covariances of already-downsampled points.
    pub fn from_points(
        points: Vec<Point3<f64>>,
        colors: Vec<[u8; 3]>,
        cfg: &CloudConfig,
    ) -> Result<Self> {
        if points.len() < MIN_CLOUD {
            return Err(SlamError::NotEnough(format!(
                "{} cloud points",
                points.len()
            )));
        }
        let raw: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        let tree = ImmutableKdTree::new_from_slice(&raw)
            .map_err(|e| SlamError::KdTree(format!("{e:?}")))?;
        let k = NonZero::new(cfg.covariance_neighbours.max(3)).unwrap_or(NonZero::<usize>::MIN);
        let covs = raw
            .iter()
            .map(|q| {
                let nn = tree
                    .query(q)
                    .nearest_n::<SquaredEuclidean<f64>>(k)
                    .execute();
                let idx: Vec<usize> = nn.iter().map(|r| r.item as usize).collect();
                plane_covariance(&points, &idx, cfg.plane_epsilon)
            })
            .collect();
        Ok(Self {
            points,
            colors,
            covs,
            tree,
        })
    }

    /// Nearest point to `q`: (index, squared distance).
    pub fn nearest(&self, q: &Point3<f64>) -> (usize, f64) {
        let r = self
            .tree
            .query(&[q.x, q.y, q.z])
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        (r.item as usize, r.distance)
    }

    /// The cloud moved by `t` (points and covariances), with a fresh tree.
    pub fn transformed(&self, t: &Pose) -> Result<Self> {
        let r = t.rotation.to_rotation_matrix().into_inner();
        let points: Vec<_> = self.points.iter().map(|p| t * p).collect();
        let raw: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        let tree = ImmutableKdTree::new_from_slice(&raw)
            .map_err(|e| SlamError::KdTree(format!("{e:?}")))?;
        Ok(Self {
            points,
            colors: self.colors.clone(),
            covs: self.covs.iter().map(|c| r * c * r.transpose()).collect(),
            tree,
        })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when empty (never, for a built cloud).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// Fuses clouds given in the world frame by their poses into one downsampled cloud.
pub fn fuse(parts: &[(&Cloud, Pose)], voxel: f64, cfg: &CloudConfig) -> Result<Cloud> {
    let (mut pts, mut cols) = (Vec::new(), Vec::new());
    for (c, pose) in parts {
        pts.extend(c.points.iter().map(|p| pose * p));
        cols.extend_from_slice(&c.colors);
    }
    let (pts, cols) = voxel_downsample(&pts, &cols, voxel);
    Cloud::from_points(pts, cols, cfg)
}

/// Segal's plane covariance: the neighbourhood's frame with variances (1, 1, epsilon).
fn plane_covariance(points: &[Point3<f64>], idx: &[usize], eps: f64) -> Matrix3<f64> {
    let n = idx.len() as f64;
    let mean = idx
        .iter()
        .fold(Vector3::zeros(), |a, &i| a + points[i].coords)
        / n;
    let mut c = Matrix3::zeros();
    for &i in idx {
        let d = points[i].coords - mean;
        c += d * d.transpose();
    }
    let eig = (c / n).symmetric_eigen();
    // The smallest eigenvalue's vector is the normal.
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let mut out = Matrix3::zeros();
    for (rank, &col) in order.iter().enumerate() {
        let v = eig.eigenvectors.column(col);
        let var = if rank == 2 { eps } else { 1.0 };
        out += v * v.transpose() * var;
    }
    out
}
