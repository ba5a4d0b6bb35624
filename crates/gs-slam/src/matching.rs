//! Descriptor matching: k-NN with Lowe's ratio test and an optional mutual check. Float
//! descriptors (SIFT) get every distance from one matrix product (faer's GEMM), which serves
//! both directions of the mutual check; binary ones (ORB) go through OpenCV's Hamming matcher.

use crate::features::Descriptors;
use crate::Result;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat as FMat, MatRef, Par};
use opencv::core::{DMatch, Mat, Vector, NORM_HAMMING, NORM_L2};
use opencv::features2d::BFMatcher;
use opencv::prelude::*;

/// Neighbours fetched for the ratio test.
const KNN: i32 = 2;

fn best_matches(query: &Mat, train: &Mat, norm: i32, ratio: f32) -> Result<Vec<Option<usize>>> {
    let matcher = BFMatcher::create(norm, false)?;
    let mut knn = Vector::<Vector<DMatch>>::new();
    matcher.knn_train_match_def(query, train, &mut knn, KNN)?;
    let mut out = vec![None; query.rows().max(0) as usize];
    for m in knn.iter() {
        let Ok(best) = m.get(0) else { continue };
        let pass = match m.get(1) {
            Ok(second) => best.distance < ratio * second.distance,
            Err(_) => true,
        };
        if pass {
            if let Some(slot) = out.get_mut(best.query_idx as usize) {
                *slot = Some(best.train_idx as usize);
            }
        }
    }
    Ok(out)
}

/// Per row, the matched index (if any); for both directions, the reverse only when asked.
type BothWays = (Vec<Option<usize>>, Option<Vec<Option<usize>>>);

/// Squared L2 distances between every row of `q` and of `t` (row-major, `cols` wide):
/// `|q|^2 + |t|^2 - 2 q.t`, the products in one GEMM. Column-major, `q` rows by `t` rows.
fn squared_distances(q: &[f32], t: &[f32], cols: usize) -> FMat<f32> {
    let (nq, nt) = (q.len() / cols, t.len() / cols);
    let qm = MatRef::from_row_major_slice(&q[..nq * cols], nq, cols);
    let tm = MatRef::from_row_major_slice(&t[..nt * cols], nt, cols);
    let mut d = FMat::<f32>::zeros(nq, nt);
    matmul(&mut d, Accum::Replace, qm, tm.transpose(), -2.0, Par::Seq);
    let norms = |x: &[f32]| -> Vec<f32> {
        x.chunks_exact(cols)
            .map(|r| r.iter().map(|v| v * v).sum())
            .collect()
    };
    let (qn, tn) = (norms(q), norms(t));
    for (j, tj) in tn.iter().enumerate() {
        for (i, qi) in qn.iter().enumerate() {
            // Rounding can leave a tiny negative for near-identical rows.
            d[(i, j)] = (d[(i, j)] + qi + tj).max(0.0);
        }
    }
    d
}

/// The two nearest seen so far (squared distances) and the index of the first.
#[derive(Clone, Copy)]
struct TwoNearest {
    best: Option<usize>,
    first: f32,
    second: f32,
}

impl TwoNearest {
    const EMPTY: Self = Self {
        best: None,
        first: f32::INFINITY,
        second: f32::INFINITY,
    };

    fn offer(&mut self, k: usize, v: f32) {
        if v < self.first {
            (self.second, self.first, self.best) = (self.first, v, Some(k));
        } else if v < self.second {
            self.second = v;
        }
    }

    /// The nearest when it passes the ratio test: d1 < r d2 on distances is d1^2 < r^2 d2^2 on
    /// squared ones; without a second it passes (as OpenCV's k-NN gives one neighbour).
    fn pass(&self, ratio: f32) -> Option<usize> {
        self.best
            .filter(|_| self.second.is_infinite() || self.first < ratio * ratio * self.second)
    }
}

/// Float rows matched both ways from one distance matrix.
fn float_matches(q: &[f32], t: &[f32], cols: usize, ratio: f32, mutual: bool) -> BothWays {
    let d = squared_distances(q, t, cols);
    // One pass down the columns (contiguous) feeds both directions.
    let mut rows = vec![TwoNearest::EMPTY; d.nrows()];
    let mut cols_best = vec![TwoNearest::EMPTY; d.ncols()];
    for (j, col) in cols_best.iter_mut().enumerate() {
        for (i, row) in rows.iter_mut().enumerate() {
            let v = d[(i, j)];
            row.offer(j, v);
            col.offer(i, v);
        }
    }
    let fwd = rows.iter().map(|r| r.pass(ratio)).collect();
    let back = mutual.then(|| cols_best.iter().map(|c| c.pass(ratio)).collect());
    (fwd, back)
}

/// Matches `query` against `train`: pairs (query index, train index).
pub fn match_descriptors(
    query: &Descriptors,
    train: &Descriptors,
    ratio: f32,
    mutual: bool,
) -> Result<Vec<(usize, usize)>> {
    if query.is_empty() || train.is_empty() {
        return Ok(Vec::new());
    }
    let (fwd, back) = match (query, train) {
        (Descriptors::Float { cols, data: q }, Descriptors::Float { cols: tc, data: t })
            if cols == tc && *cols > 0 =>
        {
            float_matches(q, t, *cols, ratio, mutual)
        }
        _ => opencv_matches(query, train, ratio, mutual)?,
    };
    Ok(pairs(&fwd, back.as_deref()))
}

/// Forward matches kept where the reverse one (when given) points back: (query, train).
fn pairs(fwd: &[Option<usize>], back: Option<&[Option<usize>]>) -> Vec<(usize, usize)> {
    fwd.iter()
        .enumerate()
        .filter_map(|(qi, ti)| {
            let ti = (*ti)?;
            match back {
                Some(b) if b.get(ti).copied().flatten() != Some(qi) => None,
                _ => Some((qi, ti)),
            }
        })
        .collect()
}

/// For each row of `q`, the index of the nearest row of `t` (L2; both row-major, `cols` wide,
/// `t` not empty).
pub fn nearest_rows(q: &[f32], t: &[f32], cols: usize) -> Vec<usize> {
    let d = squared_distances(q, t, cols);
    let mut best = vec![(0usize, f32::INFINITY); d.nrows()];
    for j in 0..d.ncols() {
        for (i, b) in best.iter_mut().enumerate() {
            if d[(i, j)] < b.1 {
                *b = (j, d[(i, j)]);
            }
        }
    }
    best.into_iter().map(|(j, _)| j).collect()
}

/// Both directions through OpenCV's brute-force matcher (binary descriptors; float ones of
/// different widths, which it refuses with a clear error).
fn opencv_matches(
    query: &Descriptors,
    train: &Descriptors,
    ratio: f32,
    mutual: bool,
) -> Result<BothWays> {
    let norm = match query {
        Descriptors::Binary { .. } => NORM_HAMMING,
        Descriptors::Float { .. } => NORM_L2,
    };
    let (q, t) = (query.to_mat()?, train.to_mat()?);
    let fwd = best_matches(&q, &t, norm, ratio)?;
    let back = if mutual {
        Some(best_matches(&t, &q, norm, ratio)?)
    } else {
        None
    };
    Ok((fwd, back))
}

/// Matched 3D points: (query points, train points), index-aligned.
pub type PointPairs = (Vec<nalgebra::Point3<f64>>, Vec<nalgebra::Point3<f64>>);

/// Matches two feature sets and returns the 3D points of the pairs (query, train).
pub fn matched_points(
    query: &crate::features::Features,
    train: &crate::features::Features,
    cfg: &crate::config::FeatureConfig,
) -> Result<PointPairs> {
    let m = match_descriptors(
        &query.descriptors,
        &train.descriptors,
        cfg.ratio,
        cfg.mutual,
    )?;
    Ok(m.iter()
        .map(|&(q, t)| (query.points[q], train.points[t]))
        .unzip())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_sets_match_one_to_one_and_ambiguous_ones_are_dropped() {
        let mut data = Vec::new();
        for i in 0..10u8 {
            data.extend(std::iter::repeat_n(i.wrapping_mul(37), 32));
        }
        let a = Descriptors::Binary {
            cols: 32,
            data: data.clone(),
        };
        let m = match_descriptors(&a, &a, 0.8, true).expect("match");
        assert_eq!(m.len(), 10);
        assert!(m.iter().all(|(q, t)| q == t));
        // Two identical train rows: the ratio test cannot tell them apart.
        let mut twin = data[..32].to_vec();
        twin.extend_from_slice(&data[..32]);
        let b = Descriptors::Binary {
            cols: 32,
            data: twin,
        };
        let one = Descriptors::Binary {
            cols: 32,
            data: data[..32].to_vec(),
        };
        assert!(match_descriptors(&one, &b, 0.8, false)
            .expect("match")
            .is_empty());
    }

    /// The GEMM path gives what OpenCV's brute-force L2 matcher gives, both ways.
    #[test]
    fn float_matches_agree_with_opencv() {
        // Deterministic SIFT-like rows: non-negative, 0-255, half of the train rows noisy
        // copies of query rows.
        let cols = 128;
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) % 256) as f32
        };
        let q: Vec<f32> = (0..300 * cols).map(|_| next()).collect();
        let mut t: Vec<f32> = Vec::new();
        for r in 0..400 {
            for c in 0..cols {
                let noise = next() * 0.1;
                t.push(if r % 2 == 0 && r / 2 < 300 {
                    q[(r / 2) * cols + c] + noise
                } else {
                    next()
                });
            }
        }
        let (a, b) = (
            Descriptors::Float { cols, data: q },
            Descriptors::Float { cols, data: t },
        );
        for mutual in [false, true] {
            let ours = match_descriptors(&a, &b, 0.8, mutual).expect("ours");
            let (fwd, back) = opencv_matches(&a, &b, 0.8, mutual).expect("opencv");
            let theirs = pairs(&fwd, back.as_deref());
            assert!(ours.len() >= 150, "{} matches", ours.len());
            assert_eq!(ours, theirs, "mutual {mutual}");
        }
    }
}
