//! Loop closure: candidates by appearance (descriptor votes over a shortlist of the keyframes
//! that look alike, crate::places) and by geometry (keyframes whose estimated pose is near,
//! which finds loops in texture-poor scenes), verified by RANSAC-seeded and pose-seeded GICP.

use crate::config::SlamConfig;
use crate::dense::align;
use crate::icp::{gicp_anchored, Anchors, IcpResult};
use crate::keyframes::{KeyFrame, KeyFrames};
use crate::matching::match_descriptors;
use crate::places::{BagOfWords, PlaceIndex};
use crate::rigid::ransac;
use crate::Result;
use gs_core::KeyFrameId;

/// A candidate and the descriptor matches it had (empty for geometric candidates).
#[derive(Debug, Clone)]
pub struct Candidate {
    /// The old keyframe.
    pub id: KeyFrameId,
    /// Matches (query = new keyframe, train = candidate).
    pub matches: Vec<(usize, usize)>,
}

/// The keyframes among `pool` worth a full descriptor match against a query with words
/// `bag`: the `cfg.places.shortlist` best scored by `places`, or all of them while there is
/// no vocabulary (or no shortlist is configured).
pub fn shortlist<'a>(
    pool: Vec<&'a KeyFrame>,
    bag: Option<&BagOfWords>,
    places: &PlaceIndex,
    cfg: &SlamConfig,
) -> Vec<&'a KeyFrame> {
    let n = cfg.places.shortlist;
    let Some(bag) = bag.filter(|_| n > 0 && places.vocabulary().is_some()) else {
        return pool;
    };
    if pool.len() <= n {
        return pool;
    }
    let ids: std::collections::HashSet<KeyFrameId> = pool.iter().map(|k| k.id).collect();
    let ranked = places.rank(bag, n, |id| ids.contains(&id));
    ranked
        .iter()
        .filter_map(|(id, _)| pool.iter().find(|k| k.id == *id).copied())
        .collect()
}

/// Candidates for `kf` (with words `bag`, when the index has a vocabulary) among keyframes at
/// least `loop_min_separation` older.
pub fn candidates(
    kf: &KeyFrame,
    bag: Option<&BagOfWords>,
    keyframes: &KeyFrames,
    places: &PlaceIndex,
    cfg: &SlamConfig,
) -> Result<Vec<Candidate>> {
    let b = &cfg.backend;
    let old: Vec<&KeyFrame> = keyframes
        .iter()
        .filter(|o| o.id.0 + (b.loop_min_separation as u64) <= kf.id.0)
        .collect();
    let mut near: Vec<(f64, &KeyFrame)> = old
        .iter()
        .filter_map(|o| {
            let rel = o.pose.inverse() * kf.pose;
            let d = rel.translation.vector.norm();
            (d <= b.loop_search_radius && rel.rotation.angle().to_degrees() <= b.loop_max_angle_deg)
                .then_some((d, *o))
        })
        .collect();
    near.sort_by(|a, c| a.0.total_cmp(&c.0));
    let mut out: Vec<Candidate> = Vec::new();
    for (_, o) in near.into_iter().take(b.loop_max_candidates) {
        let matches = match_descriptors(
            &kf.features.descriptors,
            &o.features.descriptors,
            cfg.features.ratio,
            cfg.features.mutual,
        )?;
        out.push(Candidate { id: o.id, matches });
    }
    let mut voted = Vec::new();
    let pool: Vec<&KeyFrame> = old
        .into_iter()
        .filter(|o| !out.iter().any(|c| c.id == o.id))
        .collect();
    for o in shortlist(pool, bag, places, cfg) {
        let matches = match_descriptors(
            &kf.features.descriptors,
            &o.features.descriptors,
            cfg.features.ratio,
            cfg.features.mutual,
        )?;
        if matches.len() >= b.loop_min_votes {
            voted.push(Candidate { id: o.id, matches });
        }
    }
    voted.sort_by_key(|c| std::cmp::Reverse(c.matches.len()));
    out.extend(voted.into_iter().take(b.loop_max_candidates));
    Ok(out)
}

/// Verifies a candidate: dense alignment (GICP for keyframes without images) from the RANSAC
/// pose and from the estimated relative pose;
/// returns `T_candidate_kf` when the alignment is tight enough.
pub fn verify(
    kf: &KeyFrame,
    cand: &KeyFrame,
    matches: &[(usize, usize)],
    cfg: &SlamConfig,
) -> Option<IcpResult> {
    let mut seeds = vec![cand.pose.inverse() * kf.pose];
    let src: Vec<_> = matches
        .iter()
        .map(|&(q, _)| kf.features.points[q])
        .collect();
    let dst: Vec<_> = matches
        .iter()
        .map(|&(_, t)| cand.features.points[t])
        .collect();
    let (mut a_src, mut a_dst) = (Vec::new(), Vec::new());
    if let Ok(fit) = ransac(&src, &dst, &cfg.ransac) {
        seeds.push(fit.pose);
        (a_src, a_dst) = fit.inlier_points(&src, &dst);
    }
    if let (Some(a), Some(b)) = (&kf.dense, &cand.dense) {
        let best = seeds
            .iter()
            .filter_map(|s| align(a, b, s, &cfg.dense).ok())
            .filter(|r| {
                r.inlier_ratio >= cfg.backend.loop_min_fitness
                    && r.depth_rmse <= cfg.backend.loop_max_rmse
                    && r.intensity_rmse <= cfg.dense.max_intensity_rmse
            })
            .max_by(|x, y| x.inlier_ratio.total_cmp(&y.inlier_ratio))?;
        return Some(IcpResult {
            pose: best.pose,
            fitness: best.inlier_ratio,
            rmse: best.depth_rmse,
            correspondences: best.correspondences,
            information: best.information,
        });
    }
    let anchors = Anchors {
        source: &a_src,
        target: &a_dst,
        weight: cfg.icp.feature_weight,
    };
    seeds
        .into_iter()
        .filter_map(|s| gicp_anchored(&kf.cloud, &cand.cloud, &s, &anchors, &cfg.icp).ok())
        .filter(|r| {
            r.fitness >= cfg.backend.loop_min_fitness && r.rmse <= cfg.backend.loop_max_rmse
        })
        .max_by(|a, b| a.fitness.total_cmp(&b.fitness))
}
