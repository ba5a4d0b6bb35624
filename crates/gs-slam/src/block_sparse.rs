//! Block-sparse normal equations of a pose graph (6x6 blocks, one block row per free node),
//! solved by faer's sparse Cholesky. A pose graph's Hessian has one block per node and one per
//! edge: dense storage would grow with the square of the keyframes, the factor (with faer's
//! fill-reducing ordering) about linearly along a trajectory.

use faer::prelude::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::Side;
use nalgebra::{DVector, Matrix6, Vector6};
use std::collections::BTreeMap;

/// `H x = -g` with `H` stored as 6x6 blocks.
#[derive(Debug, Clone)]
pub struct BlockSystem {
    nodes: usize,
    blocks: BTreeMap<(usize, usize), Matrix6<f64>>,
    g: DVector<f64>,
}

impl BlockSystem {
    /// An empty system over `nodes` free nodes.
    pub fn new(nodes: usize) -> Self {
        Self {
            nodes,
            blocks: BTreeMap::new(),
            g: DVector::zeros(6 * nodes),
        }
    }

    /// Adds `h` to block (a, b) (node indices of the system).
    pub fn add_block(&mut self, a: usize, b: usize, h: &Matrix6<f64>) {
        *self.blocks.entry((a, b)).or_insert_with(Matrix6::zeros) += h;
    }

    /// Adds `v` to node `a`'s gradient.
    pub fn add_gradient(&mut self, a: usize, v: &Vector6<f64>) {
        let mut r = self.g.rows_mut(6 * a, 6);
        r += v;
    }

    /// Solves `(H + lambda (I + diag H)) x = -g` (Levenberg-Marquardt damping); `None` when the
    /// damped matrix is not positive definite.
    pub fn solve_damped(&self, lambda: f64) -> Option<DVector<f64>> {
        let dim = 6 * self.nodes;
        let mut triplets = Vec::with_capacity(self.blocks.len() * 36);
        for (&(a, b), h) in &self.blocks {
            for c in 0..6 {
                for r in 0..6 {
                    let mut v = h[(r, c)];
                    if a == b && r == c {
                        v += lambda * (1.0 + v);
                    }
                    triplets.push(Triplet::new(6 * a + r, 6 * b + c, v));
                }
            }
        }
        let m = SparseColMat::<usize, f64>::try_new_from_triplets(dim, dim, &triplets).ok()?;
        let llt = m.sp_cholesky(Side::Lower).ok()?;
        let rhs = faer::Mat::<f64>::from_fn(dim, 1, |i, _| -self.g[i]);
        let x = llt.solve(&rhs);
        let out = DVector::from_fn(dim, |i, _| x[(i, 0)]);
        out.iter().all(|v| v.is_finite()).then_some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    #[test]
    fn matches_the_dense_solution_of_a_chain() {
        // A chain 0-1-2 plus a link 0-2: blocks on and off the diagonal.
        let mut s = BlockSystem::new(3);
        let mut dense = DMatrix::<f64>::zeros(18, 18);
        let links = [(0, 1, 2.0), (1, 2, 3.0), (0, 2, 0.5)];
        for (a, b, w) in links {
            let h = Matrix6::from_fn(|r, c| if r == c { 4.0 * w } else { 0.1 * w });
            let off = -Matrix6::identity() * w;
            s.add_block(a, a, &h);
            s.add_block(b, b, &h);
            s.add_block(a, b, &off);
            s.add_block(b, a, &off);
            for (x, y, m) in [(a, a, h), (b, b, h), (a, b, off), (b, a, off)] {
                let mut v = dense.view_mut((6 * x, 6 * y), (6, 6));
                v += m;
            }
        }
        let g = DVector::from_fn(18, |i, _| (i as f64 * 0.37).sin());
        for a in 0..3 {
            s.add_gradient(a, &Vector6::from_iterator(g.rows(6 * a, 6).iter().copied()));
        }
        let lambda = 1e-3;
        let mut damped = dense.clone();
        for i in 0..18 {
            damped[(i, i)] += lambda * (1.0 + dense[(i, i)]);
        }
        let want = damped.cholesky().expect("spd").solve(&(-&g));
        let got = s.solve_damped(lambda).expect("solved");
        assert!((want - got).amax() < 1e-10);
    }

    #[test]
    fn an_indefinite_system_is_refused() {
        let mut s = BlockSystem::new(1);
        s.add_block(0, 0, &(-Matrix6::identity()));
        s.add_gradient(0, &Vector6::repeat(1.0));
        assert!(s.solve_damped(0.0).is_none());
    }
}
