//! Minimum-cost assignment with forbidden pairs, as py-motmetrics solves it with scipy:
//! forbidden pairs get a cost so large that the solver prefers any number of allowed pairs,
//! the rectangular problem is solved, and pairs that landed on a forbidden cost are dropped.
//! The solver is Jonker-Volgenant (`lapjv` crate) on the matrix padded to a square.

use crate::{EvalError, Result};

/// Row-major cost matrix; `None` marks a pair that must not be assigned.
#[derive(Debug, Clone, PartialEq)]
pub struct CostMatrix {
    rows: usize,
    cols: usize,
    costs: Vec<Option<f64>>,
}

impl CostMatrix {
    /// A `rows` x `cols` matrix with every pair forbidden.
    pub fn forbidden(rows: usize, cols: usize) -> Self {
        Self {
            rows,
            cols,
            costs: vec![None; rows * cols],
        }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The cost of pair (r, c), `None` when forbidden.
    pub fn get(&self, r: usize, c: usize) -> Option<f64> {
        self.costs[r * self.cols + c]
    }

    /// Sets the cost of pair (r, c); non-finite costs mean forbidden.
    pub fn set(&mut self, r: usize, c: usize, cost: Option<f64>) {
        self.costs[r * self.cols + c] = cost.filter(|v| v.is_finite());
    }

    /// Forbids every pair of row `r`.
    pub fn forbid_row(&mut self, r: usize) {
        for c in 0..self.cols {
            self.costs[r * self.cols + c] = None;
        }
    }

    /// Forbids every pair of column `c`.
    pub fn forbid_col(&mut self, c: usize) {
        for r in 0..self.rows {
            self.costs[r * self.cols + c] = None;
        }
    }
}

/// Solves the assignment; returns the allowed (row, col) pairs of a minimum-cost assignment that
/// first maximises the number of allowed pairs, sorted by row.
pub fn solve(m: &CostMatrix) -> Result<Vec<(usize, usize)>> {
    let allowed_max = m
        .costs
        .iter()
        .flatten()
        .map(|v| v.abs())
        .fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.max(v))));
    let Some(max_abs) = allowed_max else {
        return Ok(Vec::new());
    };
    // motmetrics' add_expensive_edges: l = 2 r c + 1 with c = max|cost| + 1, so that one forbidden
    // pair costs more than any full assignment of allowed ones.
    let c = max_abs + 1.0;
    let r = m.rows.min(m.cols) as f64;
    let large = 2.0 * r * c + 1.0;
    let n = m.rows.max(m.cols);
    // Padding rows/cols cost 0: they absorb the surplus side without changing the optimum.
    let mut square = ndarray::Array2::<f64>::zeros((n, n));
    for i in 0..m.rows {
        for j in 0..m.cols {
            square[(i, j)] = m.get(i, j).unwrap_or(large);
        }
    }
    let (row_to_col, _) =
        lapjv::lapjv(&square).map_err(|e| EvalError::Assignment(format!("{e:?}")))?;
    Ok(row_to_col
        .iter()
        .enumerate()
        .filter(|&(i, &j)| i < m.rows && j < m.cols && m.get(i, j).is_some())
        .map(|(i, &j)| (i, j))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Brute force over all injective maps of the smaller side: (number of allowed pairs, cost).
    fn brute(m: &CostMatrix) -> (usize, f64) {
        fn rec(
            m: &CostMatrix,
            r: usize,
            used: &mut Vec<bool>,
            best: &mut (usize, f64),
            acc: (usize, f64),
        ) {
            if r == m.rows() {
                if acc.0 > best.0 || (acc.0 == best.0 && acc.1 < best.1 - 1e-12) {
                    *best = acc;
                }
                return;
            }
            rec(m, r + 1, used, best, acc); // row left unassigned
            for c in 0..m.cols() {
                if let (false, Some(v)) = (used[c], m.get(r, c)) {
                    used[c] = true;
                    rec(m, r + 1, used, best, (acc.0 + 1, acc.1 + v));
                    used[c] = false;
                }
            }
        }
        let mut best = (0, 0.0);
        rec(m, 0, &mut vec![false; m.cols()], &mut best, (0, 0.0));
        best
    }

    #[test]
    fn matches_brute_force_on_random_matrices_with_forbidden_pairs() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..300 {
            let rows = rng.random_range(0..6);
            let cols = rng.random_range(0..6);
            let mut m = CostMatrix::forbidden(rows, cols);
            for r in 0..rows {
                for c in 0..cols {
                    if rng.random_bool(0.6) {
                        m.set(r, c, Some(rng.random_range(0.0..0.5)));
                    }
                }
            }
            let pairs = solve(&m).expect("solvable");
            let cost: f64 = pairs
                .iter()
                .map(|&(r, c)| m.get(r, c).expect("allowed"))
                .sum();
            let (n, best) = brute(&m);
            assert_eq!(pairs.len(), n, "{m:?}");
            assert!((cost - best).abs() < 1e-9, "{cost} vs {best} for {m:?}");
        }
    }

    #[test]
    fn prefers_more_pairs_over_lower_cost() {
        // Taking (0,0) alone is cheapest, but (0,1) + (1,0) assigns two pairs.
        let mut m = CostMatrix::forbidden(2, 2);
        m.set(0, 0, Some(0.0));
        m.set(0, 1, Some(0.4));
        m.set(1, 0, Some(0.4));
        assert_eq!(solve(&m).expect("ok"), vec![(0, 1), (1, 0)]);
        assert!(solve(&CostMatrix::forbidden(3, 2)).expect("ok").is_empty());
    }
}
