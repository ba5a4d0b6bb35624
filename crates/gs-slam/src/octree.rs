//! The map as an OctoMap occupancy octree (Hornung et al. 2013), written in OctoMap's binary
//! format (`.bt`, maximum-likelihood free / occupied): the 3D map a navigation stack reads, as
//! the thesis concludes (Ch. 6). Each keyframe's cloud is inserted as a scan: cells along the
//! ray from the camera to a point are free, the point's cell occupied, with OctoMap's
//! log-odds update and clamping; the tree is pruned before it is written.

use crate::config::OctreeConfig;
use crate::keyframes::KeyFrames;
use crate::{Result, SlamError};
use nalgebra::Vector3;
use std::collections::{HashMap, HashSet};

/// OctoMap's fixed tree depth: keys are 16-bit per axis.
const TREE_DEPTH: u32 = 16;
/// Key of the cell whose lower corner is the world origin (OctoMap's `tree_max_val`).
const KEY_OFFSET: i64 = 1 << (TREE_DEPTH - 1);

/// A cell key (OctoMap's `OcTreeKey`).
type Key = [u16; 3];

/// An occupancy octree at one resolution.
#[derive(Debug, Clone)]
pub struct OcTree {
    resolution: f64,
    cfg: OctreeConfig,
    /// Log-odds per leaf cell at full depth.
    cells: HashMap<Key, f32>,
}

/// A node of the pruned tree while it is written.
enum Node {
    Leaf(bool),
    Inner(Box<[Option<Node>; 8]>),
}

impl OcTree {
    /// An empty tree; the resolution must be positive and finite.
    pub fn new(cfg: &OctreeConfig) -> Result<Self> {
        if !(cfg.resolution.is_finite() && cfg.resolution > 0.0) {
            return Err(SlamError::InvalidInput(format!(
                "octree resolution {} is not a positive length",
                cfg.resolution
            )));
        }
        Ok(Self {
            resolution: cfg.resolution,
            cfg: cfg.clone(),
            cells: HashMap::new(),
        })
    }

    /// The tree of every keyframe's cloud at its pose.
    pub fn from_keyframes(keyframes: &KeyFrames, cfg: &OctreeConfig) -> Result<Self> {
        let mut tree = Self::new(cfg)?;
        for kf in keyframes.iter() {
            let origin = kf.pose.translation.vector;
            let points: Vec<Vector3<f64>> = kf
                .cloud
                .points
                .iter()
                .map(|p| (kf.pose * p).coords)
                .collect();
            tree.insert_scan(&origin, &points);
        }
        Ok(tree)
    }

    /// Cell edge, metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Cells known at full depth.
    pub fn known_cells(&self) -> usize {
        self.cells.len()
    }

    /// Whether the cell holding `p` is occupied (None: unknown).
    pub fn occupied(&self, p: &Vector3<f64>) -> Option<bool> {
        let k = self.key(p)?;
        self.cells.get(&k).map(|l| *l > self.cfg.occupied_log_odds)
    }

    fn key(&self, p: &Vector3<f64>) -> Option<Key> {
        let mut k = [0u16; 3];
        for (i, c) in p.iter().enumerate() {
            let v = (c / self.resolution).floor();
            if !v.is_finite() {
                return None;
            }
            k[i] = u16::try_from(v as i64 + KEY_OFFSET).ok()?;
        }
        Some(k)
    }

    /// Inserts one scan as OctoMap's `insertPointCloud` does: each cell is updated once per
    /// scan, a cell that is some point's endpoint counts as a hit even if another ray crosses
    /// it; rays longer than the maximum range clear space up to it and mark nothing.
    pub fn insert_scan(&mut self, origin: &Vector3<f64>, points: &[Vector3<f64>]) {
        let mut hits: HashSet<Key> = HashSet::new();
        let mut misses: HashSet<Key> = HashSet::new();
        for p in points {
            let d = p - origin;
            let len = d.norm();
            if !len.is_finite() || len < f64::EPSILON {
                continue;
            }
            let (end, hit) = if len > self.cfg.max_range {
                (origin + d * (self.cfg.max_range / len), false)
            } else {
                (*p, true)
            };
            self.ray_keys(origin, &end, &mut misses);
            if hit {
                if let Some(k) = self.key(&end) {
                    hits.insert(k);
                }
            }
        }
        let (lo, hi) = (self.cfg.clamp_min_log_odds, self.cfg.clamp_max_log_odds);
        for k in misses.difference(&hits) {
            let l = self.cells.entry(*k).or_insert(0.0);
            *l = (*l + self.cfg.miss_log_odds).clamp(lo, hi);
        }
        for k in hits {
            let l = self.cells.entry(k).or_insert(0.0);
            *l = (*l + self.cfg.hit_log_odds).clamp(lo, hi);
        }
    }

    /// The cells a ray crosses before its end cell (Amanatides & Woo's traversal, as
    /// OctoMap's `computeRayKeys`).
    fn ray_keys(&self, origin: &Vector3<f64>, end: &Vector3<f64>, out: &mut HashSet<Key>) {
        let (Some(start), Some(stop)) = (self.key(origin), self.key(end)) else {
            return;
        };
        let d = end - origin;
        let len = d.norm();
        let dir = d / len;
        let res = self.resolution;
        let mut cur = start;
        let mut step = [0i32; 3];
        let mut t_max = [f64::INFINITY; 3];
        let mut t_delta = [f64::INFINITY; 3];
        for i in 0..3 {
            if dir[i] > 0.0 {
                step[i] = 1;
            } else if dir[i] < 0.0 {
                step[i] = -1;
            }
            if step[i] != 0 {
                let border =
                    (f64::from(cur[i]) - KEY_OFFSET as f64 + f64::from(step[i].max(0))) * res;
                t_max[i] = (border - origin[i]) / dir[i];
                t_delta[i] = res / dir[i].abs();
            }
        }
        // A ray crosses at most this many cells; a bound keeps a bad key from looping.
        let max_steps = stop
            .iter()
            .zip(&start)
            .map(|(a, b)| a.abs_diff(*b) as usize)
            .sum::<usize>()
            + 3;
        for _ in 0..max_steps {
            if cur == stop {
                return;
            }
            out.insert(cur);
            let i = (0..3)
                .min_by(|a, b| t_max[*a].total_cmp(&t_max[*b]))
                .unwrap_or(0);
            if t_max[i] > len {
                return;
            }
            let next = i64::from(cur[i]) + i64::from(step[i]);
            let Ok(next) = u16::try_from(next) else {
                return;
            };
            cur[i] = next;
            t_max[i] += t_delta[i];
        }
    }

    /// The pruned tree's root: eight equal leaves become one leaf of their parent.
    fn build(&self) -> Option<Node> {
        let mut level: HashMap<Key, Node> = self
            .cells
            .iter()
            .map(|(k, l)| (*k, Node::Leaf(*l > self.cfg.occupied_log_odds)))
            .collect();
        if level.is_empty() {
            return None;
        }
        for depth in 0..TREE_DEPTH {
            let mut parents: HashMap<Key, [Option<Node>; 8]> = HashMap::new();
            for (k, node) in level {
                let child =
                    usize::from(k[0] & 1) | usize::from(k[1] & 1) << 1 | usize::from(k[2] & 1) << 2;
                let pk = [k[0] >> 1, k[1] >> 1, k[2] >> 1];
                parents.entry(pk).or_default()[child] = Some(node);
            }
            let root = depth + 1 == TREE_DEPTH;
            level = parents
                .into_iter()
                .map(|(k, children)| (k, merge(children, !root)))
                .collect();
        }
        level.into_values().next()
    }

    /// The tree in OctoMap's binary format (`OcTree::writeBinary`), readable by octomap's
    /// tools and libraries; an empty tree is an error.
    pub fn to_bt(&self) -> Result<Vec<u8>> {
        let root = self
            .build()
            .ok_or_else(|| SlamError::NotEnough("the octree has no known cells".into()))?;
        let mut data = Vec::new();
        let mut count = 1usize;
        write_node(&root, &mut data, &mut count);
        let mut out = format!(
            "# Octomap OcTree binary file\nid OcTree\nsize {count}\nres {}\ndata\n",
            self.resolution
        )
        .into_bytes();
        out.extend_from_slice(&data);
        Ok(out)
    }
}

/// A parent of these children, pruned to a leaf when all eight are equal leaves.
fn merge(children: [Option<Node>; 8], prune: bool) -> Node {
    if prune {
        let first = match &children[0] {
            Some(Node::Leaf(o)) => Some(*o),
            _ => None,
        };
        if let Some(o) = first {
            if children
                .iter()
                .all(|c| matches!(c, Some(Node::Leaf(x)) if *x == o))
            {
                return Node::Leaf(o);
            }
        }
    }
    Node::Inner(Box::new(children))
}

/// Writes an inner node's two child-state bytes, then its inner children depth first; counts
/// the nodes written.
fn write_node(node: &Node, out: &mut Vec<u8>, count: &mut usize) {
    let Node::Inner(children) = node else {
        return;
    };
    let mut bits = [0u8; 2];
    for (i, c) in children.iter().enumerate() {
        // Two bits per child: 00 absent, 01 free leaf, 10 occupied leaf, 11 inner.
        let code: u8 = match c {
            None => 0b00,
            Some(Node::Leaf(false)) => 0b01,
            Some(Node::Leaf(true)) => 0b10,
            Some(Node::Inner(_)) => 0b11,
        };
        bits[i / 4] |= code << ((i % 4) * 2);
        *count += usize::from(c.is_some());
    }
    out.extend_from_slice(&bits);
    for c in children.iter().flatten() {
        write_node(c, out, count);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> OctreeConfig {
        OctreeConfig {
            resolution: 0.1,
            ..OctreeConfig::default()
        }
    }

    #[test]
    fn a_ray_frees_its_path_and_marks_its_end() {
        let mut t = OcTree::new(&cfg()).expect("tree");
        let o = Vector3::new(0.05, 0.05, 0.05);
        t.insert_scan(&o, &[Vector3::new(1.05, 0.05, 0.05)]);
        for x in 0..10 {
            let p = Vector3::new(0.05 + 0.1 * f64::from(x), 0.05, 0.05);
            assert_eq!(t.occupied(&p), Some(false), "cell {x}");
        }
        assert_eq!(t.occupied(&Vector3::new(1.05, 0.05, 0.05)), Some(true));
        assert_eq!(t.occupied(&Vector3::new(0.05, 0.55, 0.05)), None);
    }

    #[test]
    fn equal_siblings_are_pruned_and_counted() {
        let mut t = OcTree::new(&cfg()).expect("tree");
        // Eight occupied cells of one parent: one leaf one level up.
        let pts: Vec<Vector3<f64>> = (0..8)
            .map(|i| {
                Vector3::new(
                    0.05 + 0.1 * f64::from(i & 1),
                    0.05 + 0.1 * f64::from((i >> 1) & 1),
                    0.05 + 0.1 * f64::from((i >> 2) & 1),
                )
            })
            .collect();
        t.cells = pts
            .iter()
            .filter_map(|p| t.key(p))
            .map(|k| (k, 1.0))
            .collect();
        let bt = t.to_bt().expect("bt");
        let text = String::from_utf8_lossy(&bt);
        // Root and 14 inner nodes down to the pruned leaf, and the leaf.
        assert!(text.contains("size 16\n"), "{text}");
        assert!(OcTree::new(&cfg()).expect("tree").to_bt().is_err());
    }

    #[test]
    fn a_bad_resolution_is_refused() {
        for r in [0.0, -1.0, f64::NAN] {
            let c = OctreeConfig {
                resolution: r,
                ..OctreeConfig::default()
            };
            assert!(OcTree::new(&c).is_err());
        }
    }
}
