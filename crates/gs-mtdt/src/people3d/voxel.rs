//! Voxel grid downsampling (thesis 0.06 m): one point per occupied voxel, at the centroid.

use super::cloud::CloudPoint;
use super::voxel_index::VoxelIndex;
use nalgebra::Vector3;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Integer voxel coordinates.
pub type VoxelKey = [i32; 3];

/// A multiplicative hasher for integer voxel keys: SipHash is several times slower here and
/// the keys come from our own arithmetic, not from an adversary.
#[derive(Default, Clone, Copy)]
pub struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        // The multiply-rotate rounds leave the low bits (hashbrown's bucket index) depending
        // on few input bits; one murmur3 fmix step spreads the high bits down.
        const M: u64 = 0xff51_afd7_ed55_8ccd;
        let h = (self.0 ^ (self.0 >> 33)).wrapping_mul(M);
        h ^ (h >> 33)
    }
    fn write(&mut self, bytes: &[u8]) {
        // A key's three i32 arrive here as 12 bytes: mix them 8 and 4 at a time, not byte by
        // byte (that was a tenth of the whole chain's time).
        let mut words = bytes.chunks_exact(8);
        for w in &mut words {
            let mut b = [0u8; 8];
            b.copy_from_slice(w);
            self.write_u64(u64::from_le_bytes(b));
        }
        let rest = words.remainder();
        if !rest.is_empty() {
            let mut b = [0u8; 8];
            b[..rest.len()].copy_from_slice(rest);
            self.write_u64(u64::from_le_bytes(b));
        }
    }
    fn write_i32(&mut self, i: i32) {
        self.write_u64(i as u32 as u64);
    }
    fn write_u64(&mut self, i: u64) {
        const K: u64 = 0x517c_c1b7_2722_0a95;
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(K);
    }
    fn write_usize(&mut self, i: usize) {
        self.write_u64(i as u64);
    }
}

/// A `HashMap` keyed by voxel with the fast hasher.
pub type KeyMap<V> = HashMap<VoxelKey, V, BuildHasherDefault<KeyHasher>>;

/// The voxel of a point for a cell of `inv_size` = 1 / side.
pub fn key_of(p: &Vector3<f32>, inv_size: f32) -> VoxelKey {
    [
        floor_i32(p.x * inv_size),
        floor_i32(p.y * inv_size),
        floor_i32(p.z * inv_size),
    ]
}

/// `v.floor() as i32` without the libm call `f32::floor` becomes on baseline x86-64 (it
/// was a sixth of the voxel grid's time): truncate, then step down for negative fractions.
#[inline]
fn floor_i32(v: f32) -> i32 {
    let t = v as i32;
    // Saturating: `as` clamps a huge value to i32::MIN, one below it would overflow.
    t.saturating_sub(i32::from((t as f32) > v))
}

/// One occupied voxel.
#[derive(Debug, Clone, PartialEq)]
pub struct Voxel {
    /// Its grid coordinates.
    pub key: VoxelKey,
    /// Centroid of its points, camera frame.
    pub centroid: Vector3<f32>,
    /// Mean colour of its points.
    pub rgb: [u8; 3],
    /// How many points fell in it.
    pub count: u32,
}

/// The downsampled cloud and, per input point, the voxel it fell in.
#[derive(Debug, Clone)]
pub struct VoxelGrid {
    /// Voxel side, metres.
    pub size: f32,
    /// Occupied voxels.
    pub voxels: Vec<Voxel>,
    /// Voxel index by key.
    pub index: VoxelIndex,
    /// For each input point, the index of its voxel.
    pub point_voxel: Vec<u32>,
}

impl VoxelGrid {
    /// Downsamples `points` into voxels of side `size` metres.
    pub fn build(points: &[CloudPoint], size: f64) -> Self {
        let size = size as f32;
        let inv = 1.0 / size;
        let keys: Vec<VoxelKey> = points.iter().map(|pt| key_of(&pt.p, inv)).collect();
        let (index, point_voxel) = VoxelIndex::assign(&keys);
        let mut sums: Vec<([f32; 3], [u32; 3], u32, VoxelKey)> = Vec::new();
        for ((pt, &key), &i) in points.iter().zip(&keys).zip(&point_voxel) {
            // Ids come in order of first appearance: a new one is the next slot.
            if i as usize == sums.len() {
                sums.push(([0.0; 3], [0; 3], 0, key));
            }
            let s = &mut sums[i as usize];
            s.0[0] += pt.p.x;
            s.0[1] += pt.p.y;
            s.0[2] += pt.p.z;
            for c in 0..3 {
                s.1[c] += pt.rgb[c] as u32;
            }
            s.2 += 1;
        }
        let voxels = sums
            .into_iter()
            .map(|(p, c, n, key)| {
                let nf = n as f32;
                Voxel {
                    key,
                    centroid: Vector3::new(p[0] / nf, p[1] / nf, p[2] / nf),
                    rgb: [(c[0] / n) as u8, (c[1] / n) as u8, (c[2] / n) as u8],
                    count: n,
                }
            })
            .collect();
        Self {
            size,
            voxels,
            index,
            point_voxel,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(x: f32, y: f32, z: f32) -> CloudPoint {
        CloudPoint {
            p: Vector3::new(x, y, z),
            rgb: [10, 20, 30],
        }
    }

    #[test]
    fn points_in_one_cell_merge_to_their_centroid() {
        let pts = [
            pt(0.01, 0.01, 0.97),
            pt(0.05, 0.03, 0.99),
            pt(0.2, 0.0, 1.0),
        ];
        let g = VoxelGrid::build(&pts, 0.06);
        assert_eq!(g.voxels.len(), 2);
        let v = &g.voxels[g.point_voxel[0] as usize];
        assert_eq!(v.count, 2);
        assert!((v.centroid - Vector3::new(0.03, 0.02, 0.98)).norm() < 1e-6);
        assert_eq!(v.rgb, [10, 20, 30]);
        assert_eq!(g.point_voxel[0], g.point_voxel[1]);
        assert_ne!(g.point_voxel[0], g.point_voxel[2]);
        // Negative coordinates floor, not truncate.
        assert_eq!(
            key_of(&Vector3::new(-0.01, 0.0, 0.0), 1.0 / 0.06),
            [-1, 0, 0]
        );
        for v in [-2.0f32, -1.5, -0.25, 0.0, 0.25, 1.0, 1.999, 37.5, -37.5] {
            assert_eq!(floor_i32(v), v.floor() as i32, "floor of {v}");
        }
    }
}
