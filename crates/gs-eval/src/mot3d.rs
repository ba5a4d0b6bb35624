//! CLEAR MOT + IDF1 for people in 3D: a match is a head within 0.5 m (Euclidean), MOTP is the
//! mean distance of matches in metres; detection recall and precision come with it.

use crate::assign::CostMatrix;
use crate::mot::{MotAccumulator, MotMetrics};
use crate::Result;
use nalgebra::Point3;
use std::collections::{BTreeMap, BTreeSet};

/// Parameters of the 3D evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mot3dConfig {
    /// Largest head distance of a match, metres.
    pub max_distance_m: f64,
}

impl Default for Mot3dConfig {
    fn default() -> Self {
        Self {
            max_distance_m: 0.5,
        }
    }
}

/// One person (ground truth or track) in one frame: frame number, id, head position (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point3Row {
    /// Frame index.
    pub frame: i64,
    /// Person or track id.
    pub id: i64,
    /// Head position, metres, in the frame both sides use.
    pub head: Point3<f64>,
}

/// Evaluates tracks against ground truth; every frame present in either list counts.
pub fn evaluate_mot3d(
    gt: &[Point3Row],
    tracks: &[Point3Row],
    cfg: &Mot3dConfig,
) -> Result<MotMetrics> {
    let frames: BTreeSet<i64> = gt.iter().chain(tracks).map(|r| r.frame).collect();
    let mut by_frame: BTreeMap<i64, (Vec<&Point3Row>, Vec<&Point3Row>)> = frames
        .iter()
        .map(|f| (*f, (Vec::new(), Vec::new())))
        .collect();
    for r in gt {
        by_frame.entry(r.frame).or_default().0.push(r);
    }
    for r in tracks {
        by_frame.entry(r.frame).or_default().1.push(r);
    }
    // As motmetrics' 'euc' distance: threshold on the squared distance, then the square root.
    let max_d2 = cfg.max_distance_m * cfg.max_distance_m;
    let mut acc = MotAccumulator::new();
    for (objs, hyps) in by_frame.values() {
        let mut d = CostMatrix::forbidden(objs.len(), hyps.len());
        for (i, o) in objs.iter().enumerate() {
            for (j, h) in hyps.iter().enumerate() {
                let d2 = (o.head - h.head).norm_squared();
                if d2 <= max_d2 {
                    d.set(i, j, Some(d2.sqrt()));
                }
            }
        }
        let oids: Vec<i64> = objs.iter().map(|r| r.id).collect();
        let hids: Vec<i64> = hyps.iter().map(|r| r.id).collect();
        acc.update(&oids, &hids, &d)?;
    }
    acc.metrics()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(frame: i64, id: i64, x: f64, y: f64) -> Point3Row {
        Point3Row {
            frame,
            id,
            head: Point3::new(x, y, 1.7),
        }
    }

    #[test]
    fn perfect_tracks_score_one() {
        let gt: Vec<_> = (1..=5)
            .flat_map(|f| [p(f, 1, f as f64, 0.0), p(f, 2, 0.0, f as f64)])
            .collect();
        let tracks: Vec<_> = gt
            .iter()
            .map(|r| Point3Row {
                id: r.id + 100,
                ..*r
            })
            .collect();
        let m = evaluate_mot3d(&gt, &tracks, &Mot3dConfig::default()).expect("ok");
        assert_eq!((m.mota, m.motp, m.idf1, m.id_switches), (1.0, 0.0, 1.0, 0));
        assert_eq!(
            (m.mostly_tracked, m.frames, m.recall, m.precision),
            (2, 5, 1.0, 1.0)
        );
    }

    #[test]
    fn one_switch_one_false_positive_one_miss() {
        // Person 1 walks along x for 4 frames; track 10 follows it at 0.1 m for frames 1-2,
        // then track 11 takes over (one switch). Frame 4: track 11 is 0.6 m off (miss + FP), and
        // an extra track 12 far away in frame 1 is a second FP.
        let gt: Vec<_> = (1..=4).map(|f| p(f, 1, f as f64, 0.0)).collect();
        let tracks = vec![
            p(1, 10, 1.1, 0.0),
            p(1, 12, 9.0, 9.0),
            p(2, 10, 2.1, 0.0),
            p(3, 11, 3.2, 0.0),
            p(4, 11, 4.6, 0.0),
        ];
        let m = evaluate_mot3d(&gt, &tracks, &Mot3dConfig::default()).expect("ok");
        assert_eq!(
            (m.matches, m.id_switches, m.misses, m.false_positives),
            (2, 1, 1, 2)
        );
        // MOTA = 1 - (1 miss + 1 switch + 2 FP) / 4 objects.
        assert!((m.mota - 0.0).abs() < 1e-12);
        assert!((m.motp - (0.1 + 0.1 + 0.2) / 3.0).abs() < 1e-9);
        // Best id pair: 1-10 for 2 frames; IDF1 = 2*2 / (4 + 5).
        assert_eq!(m.idtp, 2);
        assert!((m.idf1 - 4.0 / 9.0).abs() < 1e-12);
        assert!((m.recall - 0.75).abs() < 1e-12);
        assert!((m.precision - 0.6).abs() < 1e-12);
        assert_eq!(
            (m.mostly_tracked, m.partially_tracked, m.mostly_lost),
            (0, 1, 0)
        );
    }
}
