//! Voxel index by key: a dense array over the frame's bounding box of voxels (one array
//! read per lookup; the clustering's neighbour lookups made hashing a third of the chain's
//! time), or a hash map when that box would be too large.

use super::voxel::{KeyMap, VoxelKey};

/// Largest dense box, cells (16 MiB of u32). A 640x480 depth frame cut at 6.5 m spans
/// about 1.4 M cells of 6 cm; only a far `max_depth` or a tiny voxel falls back to hashing.
pub const MAX_DENSE_CELLS: usize = 1 << 22;

/// Where each occupied voxel's index is found.
#[derive(Debug, Clone)]
pub enum VoxelIndex {
    /// Cells of the box `origin .. origin + dims`, x fastest; 0 = empty, else index + 1.
    Dense {
        /// Smallest key of the box.
        origin: VoxelKey,
        /// Cells along x, y, z.
        dims: [usize; 3],
        /// The cells.
        cells: Vec<u32>,
    },
    /// A hash map, for boxes larger than [`MAX_DENSE_CELLS`].
    Sparse(KeyMap<u32>),
}

impl VoxelIndex {
    /// Indexes `keys`: each distinct key gets the next id in order of first appearance.
    /// Returns the index and each key's id.
    pub fn assign(keys: &[VoxelKey]) -> (Self, Vec<u32>) {
        let (mut lo, mut hi) = ([i32::MAX; 3], [i32::MIN; 3]);
        for k in keys {
            for a in 0..3 {
                lo[a] = lo[a].min(k[a]);
                hi[a] = hi[a].max(k[a]);
            }
        }
        let dims = [0, 1, 2].map(|a| (hi[a] as i64 - lo[a] as i64 + 1).max(0) as usize);
        let cells = dims
            .iter()
            .try_fold(1usize, |acc, &d| acc.checked_mul(d))
            .filter(|&n| n <= MAX_DENSE_CELLS);
        let mut next = 0u32;
        let mut ids = Vec::with_capacity(keys.len());
        let index = match cells {
            Some(n) => {
                let mut cells = vec![0u32; n];
                for k in keys {
                    // Every key lies in the box of all keys.
                    let c = &mut cells[Self::offset(&lo, &dims, k)];
                    if *c == 0 {
                        next += 1;
                        *c = next;
                    }
                    ids.push(*c - 1);
                }
                Self::Dense {
                    origin: lo,
                    dims,
                    cells,
                }
            }
            None => {
                let mut map = KeyMap::default();
                for k in keys {
                    let id = *map.entry(*k).or_insert(next);
                    if id == next {
                        next += 1;
                    }
                    ids.push(id);
                }
                Self::Sparse(map)
            }
        };
        (index, ids)
    }

    /// The cell of a key known to lie in the box.
    #[inline]
    fn offset(origin: &VoxelKey, dims: &[usize; 3], k: &VoxelKey) -> usize {
        let at = |a: usize| (k[a] as i64 - origin[a] as i64) as usize;
        (at(2) * dims[1] + at(1)) * dims[0] + at(0)
    }

    /// The id of `key`, if it was indexed.
    #[inline]
    pub fn get(&self, key: &VoxelKey) -> Option<u32> {
        match self {
            Self::Dense {
                origin,
                dims,
                cells,
            } => {
                let inside = (0..3).all(|a| {
                    let d = key[a] as i64 - origin[a] as i64;
                    d >= 0 && d < dims[a] as i64
                });
                if !inside {
                    return None;
                }
                cells[Self::offset(origin, dims, key)].checked_sub(1)
            }
            Self::Sparse(m) => m.get(key).copied(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_and_sparse_indices_agree() {
        let keys: [VoxelKey; 4] = [[-3, 0, 7], [2, -1, 7], [-3, 0, 8], [2, -1, 7]];
        let (dense, ids) = VoxelIndex::assign(&keys);
        assert!(matches!(dense, VoxelIndex::Dense { .. }));
        // The repeated key keeps its first id.
        assert_eq!(ids, vec![0, 1, 2, 1]);
        let mut far = keys.to_vec();
        far.push([1 << 20, 1 << 20, 1 << 20]);
        let (sparse, far_ids) = VoxelIndex::assign(&far);
        assert!(matches!(sparse, VoxelIndex::Sparse(_)));
        assert_eq!(far_ids, vec![0, 1, 2, 1, 3]);
        for idx in [&dense, &sparse] {
            assert_eq!(idx.get(&[-3, 0, 8]), Some(2));
            assert_eq!(idx.get(&[-3, -1, 8]), None);
            assert_eq!(idx.get(&[9, 9, -9]), None);
        }
        let (empty, none) = VoxelIndex::assign(&[]);
        assert!(none.is_empty());
        assert_eq!(empty.get(&[0, 0, 0]), None);
    }
}
