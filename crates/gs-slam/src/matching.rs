//! Descriptor matching: k-NN with Lowe's ratio test and an optional mutual check.

use crate::features::Descriptors;
use crate::Result;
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
    Ok(fwd
        .iter()
        .enumerate()
        .filter_map(|(qi, ti)| {
            let ti = (*ti)?;
            match &back {
                Some(b) if b.get(ti).copied().flatten() != Some(qi) => None,
                _ => Some((qi, ti)),
            }
        })
        .collect())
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
}
