//! CLEAR MOT + IDF1 on 2D boxes with the MOTChallenge 2015 conventions of py-motmetrics'
//! `eval_motchallenge`: ground-truth rows with confidence (the "consider" flag) below 1 are
//! dropped, distance 1 - IoU with pairs above 0.5 forbidden, every frame that appears in either
//! file (dropped rows included, as motmetrics' frame index keeps them) counts as a frame.

use crate::assign::CostMatrix;
use crate::mot::{MotAccumulator, MotMetrics};
use crate::readers::MotRow;
use crate::Result;
use gs_core::BBox;
use std::collections::{BTreeMap, BTreeSet};

/// Parameters of the 2D evaluation (defaults: MOTChallenge 2015).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mot2dConfig {
    /// Minimum IoU of a match.
    pub min_iou: f64,
    /// Ground-truth rows with a lower confidence are ignored (motmetrics' `min_confidence=1`).
    pub gt_min_confidence: f64,
    /// Result rows with a lower confidence are ignored (motmetrics' default -1).
    pub result_min_confidence: f64,
}

impl Default for Mot2dConfig {
    fn default() -> Self {
        Self {
            min_iou: 0.5,
            gt_min_confidence: 1.0,
            result_min_confidence: -1.0,
        }
    }
}

/// IoU computed operation for operation as motmetrics' `boxiou`, including its shift of the
/// top-left corner by (-1, -1) for the Matlab convention, so that rounding (and hence which
/// pairs sit exactly on the threshold) is identical.
pub fn motmetrics_iou(a: &BBox, b: &BBox) -> f64 {
    let corners = |r: &BBox| {
        let (x, y) = (r.x - 1.0, r.y - 1.0);
        ([x, y], [x + r.w, y + r.h])
    };
    let (amin, amax) = corners(a);
    let (bmin, bmax) = corners(b);
    let mut i_vol = 1.0;
    let mut a_vol = 1.0;
    let mut b_vol = 1.0;
    for k in 0..2 {
        i_vol *= (amax[k].min(bmax[k]) - amin[k].max(bmin[k])).max(0.0);
        a_vol *= (amax[k] - amin[k]).max(0.0);
        b_vol *= (bmax[k] - bmin[k]).max(0.0);
    }
    if i_vol == 0.0 {
        0.0
    } else {
        i_vol / (a_vol + b_vol - i_vol)
    }
}

/// Evaluates tracker output `res` against ground truth `gt`; `motp` is the mean IoU of matches.
pub fn evaluate_mot_challenge(
    gt: &[MotRow],
    res: &[MotRow],
    cfg: &Mot2dConfig,
) -> Result<MotMetrics> {
    let frames: BTreeSet<i64> = gt.iter().chain(res).map(|r| r.frame).collect();
    let mut by_frame: BTreeMap<i64, (Vec<&MotRow>, Vec<&MotRow>)> = frames
        .iter()
        .map(|f| (*f, (Vec::new(), Vec::new())))
        .collect();
    for r in gt.iter().filter(|r| r.confidence >= cfg.gt_min_confidence) {
        by_frame.entry(r.frame).or_default().0.push(r);
    }
    for r in res
        .iter()
        .filter(|r| r.confidence >= cfg.result_min_confidence)
    {
        by_frame.entry(r.frame).or_default().1.push(r);
    }
    let max_distance = 1.0 - cfg.min_iou;
    let mut acc = MotAccumulator::new();
    for (objs, hyps) in by_frame.values() {
        let mut d = CostMatrix::forbidden(objs.len(), hyps.len());
        for (i, o) in objs.iter().enumerate() {
            for (j, h) in hyps.iter().enumerate() {
                let dist = 1.0 - motmetrics_iou(&o.bbox, &h.bbox);
                if dist <= max_distance {
                    d.set(i, j, Some(dist));
                }
            }
        }
        let oids: Vec<i64> = objs.iter().map(|r| r.id).collect();
        let hids: Vec<i64> = hyps.iter().map(|r| r.id).collect();
        acc.update(&oids, &hids, &d)?;
    }
    let mut m = acc.metrics()?;
    m.motp = 1.0 - m.motp;
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(frame: i64, id: i64, x: f64, conf: f64) -> MotRow {
        MotRow {
            frame,
            id,
            bbox: BBox::new(x, 0.0, 10.0, 10.0),
            confidence: conf,
            extra: [-1.0; 3],
        }
    }

    #[test]
    fn iou_threshold_and_ignored_rows() {
        assert!(
            (motmetrics_iou(
                &BBox::new(0.0, 0.0, 10.0, 10.0),
                &BBox::new(5.0, 0.0, 10.0, 10.0)
            ) - 1.0 / 3.0)
                .abs()
                < 1e-12
        );
        // Frame 1: exact match. Frame 2: IoU 1/3 -> miss + FP. Frame 3: only an ignored gt row,
        // so the hypothesis there is a FP and the frame still counts.
        let gt = [
            row(1, 1, 0.0, 1.0),
            row(2, 1, 0.0, 1.0),
            row(3, 1, 0.0, 0.0),
        ];
        let res = [
            row(1, 5, 0.0, 1.0),
            row(2, 5, 5.0, 1.0),
            row(3, 5, 0.0, 1.0),
        ];
        let m = evaluate_mot_challenge(&gt, &res, &Mot2dConfig::default()).expect("ok");
        assert_eq!(
            (m.matches, m.misses, m.false_positives, m.frames),
            (1, 1, 2, 3)
        );
        assert!((m.mota - (1.0 - 3.0 / 2.0)).abs() < 1e-12);
        assert!((m.motp - 1.0).abs() < 1e-12);
        assert_eq!((m.idtp, m.idfn, m.idfp), (1, 1, 2));
    }
}
