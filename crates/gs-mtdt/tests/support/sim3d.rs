//! Scoring the 3D people chain on a simulated sequence: 3D CLEAR MOT in the world frame
//! (tracks mapped with the true camera pose), false people per frame and where they come
//! from. Shared by the tests and `examples/people3d_eval.rs`.

use gs_eval::mot3d::{evaluate_mot3d, Mot3dConfig, Point3Row};
use gs_eval::MotMetrics;
use gs_mtdt::people3d::{People3d, People3dConfig, TrackState3d, TrackStatus, Visibility};
use gs_sim::{SimConfig, SimFrame, Simulator};
use nalgebra::{Point3, Vector3};
use std::sync::mpsc;
use std::time::Instant;

/// Ground-truth people less visible than this are not expected (as `eval people3d`).
pub const MIN_VISIBILITY: f64 = 0.3;
/// Issue 13's own protocol: people less visible than this are ignored (don't care).
pub const ISSUE_MIN_VISIBILITY: f64 = 0.2;
/// A false person this close to a true one (any visibility) counts as "near a person".
const NEAR_PERSON_M: f64 = 1.0;
/// Rendered frames buffered ahead of the chain (rendering runs on its own thread).
const RENDER_AHEAD: usize = 4;

/// Which tracks count as people served to the operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Served {
    /// Before issue 13: validated and matched this frame (what `eval people3d` counted).
    ValidatedVisible,
    /// Every track the tracker returned that is matched this frame, tentative ones too
    /// (what a consumer ignoring the status would show).
    AnyVisible,
    /// `TrackState3d::confirmed` (issue 13).
    Confirmed,
}

impl Served {
    /// Whether track `t` is served as a person this frame.
    pub fn serves(self, t: &TrackState3d) -> bool {
        match self {
            Served::ValidatedVisible => {
                t.status == TrackStatus::Validated && t.visibility == Visibility::Visible
            }
            Served::AnyVisible => t.visibility == Visibility::Visible,
            Served::Confirmed => t.confirmed,
        }
    }
}

/// The score of one sequence.
#[derive(Debug, Clone)]
pub struct SeqReport {
    /// CLEAR MOT.
    pub mot: MotMetrics,
    /// Frames run.
    pub frames: usize,
    /// False people per frame.
    pub fp_per_frame: f64,
    /// False people where another served track already matches the same true person.
    pub fp_duplicate: usize,
    /// False people within 1 m of a true person seen enough to be expected (a head
    /// estimate more than 0.5 m off, or a piece of that person).
    pub fp_near_person: usize,
    /// False people within 1 m of a person too hidden to be expected (visibility < 0.3):
    /// seen, but not counted as a person by the evaluation.
    pub fp_hidden_person: usize,
    /// False people far from every person (furniture, walls).
    pub fp_object: usize,
    /// Mean chain time per frame, milliseconds (this build; not the speed of record).
    pub ms_per_frame: f64,
    /// Every served head (frame, track id, world head), for diagnosis.
    pub served_rows: Vec<Point3Row>,
    /// Every true person (frame, id, world head) with its visibility, for diagnosis.
    pub truth_rows: Vec<(Point3Row, f64)>,
    /// CLEAR MOT with the MOTChallenge "don't care" rule: a served person on a true person
    /// too hidden to be expected (0 < visibility < 0.3) is neither right nor false.
    pub mot_dont_care: MotMetrics,
    /// CLEAR MOT by issue 13's protocol: people with visibility >= 0.2 expected, served
    /// people on less visible ones (and on no expected one) ignored.
    pub mot_issue: MotMetrics,
    /// World positions (x, y, z) of the false people far from everyone, for diagnosis.
    pub object_fps: Vec<[f64; 3]>,
}

impl SeqReport {
    /// One line for logs and BENCHMARKS.md.
    pub fn line(&self) -> String {
        let m = &self.mot;
        let dc = &self.mot_dont_care;
        let strict = format!(
            "MOTA {:.3} MOTP {:.3} m IDF1 {:.3} switches {} FP {} ({:.3}/frame: dup {} near {} hidden {} object {}) misses {} recall {:.3} precision {:.3} ({} frames, {:.1} ms/frame)",
            m.mota,
            m.motp,
            m.idf1,
            m.id_switches,
            m.false_positives,
            self.fp_per_frame,
            self.fp_duplicate,
            self.fp_near_person,
            self.fp_hidden_person,
            self.fp_object,
            m.misses,
            m.recall,
            m.precision,
            self.frames,
            self.ms_per_frame
        );
        format!(
            "{strict}; don't-care hidden people: MOTA {:.3} FP {} ({:.3}/frame); issue protocol (vis >= 0.2, below ignored): MOTA {:.3} switches {} FP {:.3}/frame MOTP {:.3}",
            dc.mota,
            dc.false_positives,
            dc.false_positives as f64 / self.frames.max(1) as f64,
            self.mot_issue.mota,
            self.mot_issue.id_switches,
            self.mot_issue.false_positives as f64 / self.frames.max(1) as f64,
            self.mot_issue.motp
        )
    }
}

/// Renders the first `frames` frames of `sim` on a worker thread, handing them over in order.
pub fn render_frames(sim: &Simulator, frames: usize, mut each: impl FnMut(usize, SimFrame)) {
    let n = frames.min(sim.len());
    let (tx, rx) = mpsc::sync_channel(RENDER_AHEAD);
    std::thread::scope(|s| {
        s.spawn(move || {
            for i in 0..n {
                let f = sim.render(i).expect("render");
                if tx.send((i, f)).is_err() {
                    break;
                }
            }
        });
        for (i, f) in rx {
            each(i, f);
        }
    });
}

/// Runs `cfg` over the first `frames` frames of `sim_cfg` and scores the tracks `served`.
pub fn score_sequence(
    sim_cfg: SimConfig,
    frames: usize,
    cfg: People3dConfig,
    served: Served,
) -> SeqReport {
    score_sequence_in(sim_cfg, frames, cfg, served, false)
}

/// As [`score_sequence`]; `world` tracks in the world frame given the true camera pose
/// (`People3d::process_in_world`, as with a SLAM pose) instead of the camera frame.
pub fn score_sequence_in(
    sim_cfg: SimConfig,
    frames: usize,
    cfg: People3dConfig,
    served: Served,
    world: bool,
) -> SeqReport {
    score_sequence_with(sim_cfg, frames, cfg, served, world, None)
}

/// As [`score_sequence_in`], with a pose network for sitting and lying people.
pub fn score_sequence_with(
    sim_cfg: SimConfig,
    frames: usize,
    cfg: People3dConfig,
    served: Served,
    world: bool,
    net: Option<gs_mtdt::skeleton::PoseNet>,
) -> SeqReport {
    let sim = Simulator::new(sim_cfg).expect("sim");
    let k = sim.config().intrinsics.clone();
    let mut mtdt = People3d::new(cfg).expect("chain");
    mtdt.set_pose_net(net);
    let (mut gt, mut hyp, mut hyp_dc) = (Vec::new(), Vec::new(), Vec::new());
    let (mut gt_issue, mut hyp_issue) = (Vec::new(), Vec::new());
    let (mut dup, mut near, mut hidden, mut object) = (0, 0, 0, 0);
    let mut object_fps = Vec::new();
    let mut truth_rows = Vec::new();
    let mut ms = 0.0;
    let mut n = 0;
    render_frames(&sim, frames, |i, f| {
        let depth = f.frame.depth.as_ref().expect("depth");
        let t0 = Instant::now();
        let (_, tracks) = if world {
            mtdt.process_in_world(depth, Some(&f.frame.color), &k, &f.pose)
        } else {
            mtdt.process(depth, Some(&f.frame.color), &k)
        }
        .expect("chain");
        ms += t0.elapsed().as_secs_f64() * 1e3;
        n += 1;
        let heads: Vec<(i64, Point3<f64>)> = tracks
            .iter()
            .filter(|t| served.serves(t))
            .map(|t| {
                let head = Point3::from(t.head);
                (t.id.0 as i64, if world { head } else { f.pose * head })
            })
            .collect();
        let truth: Vec<(i64, Point3<f64>, f64)> = f
            .people
            .iter()
            .map(|p| (p.id as i64, Point3::from(p.head_world), p.visibility))
            .collect();
        let (d, nr, hd, o) = classify(&heads, &truth);
        let cares = cared_for(&heads, &truth, MIN_VISIBILITY);
        for ((id, head), _) in heads
            .iter()
            .zip(cared_for(&heads, &truth, ISSUE_MIN_VISIBILITY))
            .filter(|(_, c)| *c)
        {
            hyp_issue.push(Point3Row {
                frame: i as i64,
                id: *id,
                head: *head,
            });
        }
        for (id, head, vis) in &truth {
            if *vis >= ISSUE_MIN_VISIBILITY {
                gt_issue.push(Point3Row {
                    frame: i as i64,
                    id: *id,
                    head: *head,
                });
            }
        }
        for ((id, head), _) in heads.iter().zip(&cares).filter(|(_, c)| **c) {
            hyp_dc.push(Point3Row {
                frame: i as i64,
                id: *id,
                head: *head,
            });
        }
        dup += d;
        near += nr;
        hidden += hd;
        object += o.len();
        object_fps.extend(o);
        for (id, head) in heads {
            hyp.push(Point3Row {
                frame: i as i64,
                id,
                head,
            });
        }
        for (id, head, vis) in truth {
            truth_rows.push((
                Point3Row {
                    frame: i as i64,
                    id,
                    head,
                },
                vis,
            ));
            if vis >= MIN_VISIBILITY {
                gt.push(Point3Row {
                    frame: i as i64,
                    id,
                    head,
                });
            }
        }
    });
    let mot = evaluate_mot3d(&gt, &hyp, &Mot3dConfig::default()).expect("metrics");
    let mot_dont_care = evaluate_mot3d(&gt, &hyp_dc, &Mot3dConfig::default()).expect("metrics");
    let mot_issue =
        evaluate_mot3d(&gt_issue, &hyp_issue, &Mot3dConfig::default()).expect("metrics");
    SeqReport {
        fp_per_frame: mot.false_positives as f64 / n.max(1) as f64,
        mot,
        mot_dont_care,
        mot_issue,
        frames: n,
        fp_duplicate: dup,
        fp_near_person: near,
        fp_hidden_person: hidden,
        fp_object: object,
        ms_per_frame: ms / n.max(1) as f64,
        served_rows: hyp,
        truth_rows,
        object_fps,
    }
}

/// Per served head, false when it lies on a person too hidden to be expected (visibility
/// under `min_vis`) and on no expected one (the MOTChallenge "don't care" rule).
fn cared_for(
    heads: &[(i64, Point3<f64>)],
    truth: &[(i64, Point3<f64>, f64)],
    min_vis: f64,
) -> Vec<bool> {
    let max = Mot3dConfig::default().max_distance_m;
    heads
        .iter()
        .map(|(_, h)| {
            let near = |keep: &dyn Fn(f64) -> bool| {
                truth
                    .iter()
                    .any(|(_, t, vis)| keep(*vis) && (h - t).norm() <= max)
            };
            near(&|v| v >= min_vis) || !near(&|v| v > 0.0 && v < min_vis)
        })
        .collect()
}

/// Counts one frame's false people by cause (a greedy nearest match, for diagnosis only:
/// the MOT figures come from the evaluator's own assignment).
fn classify(
    heads: &[(i64, Point3<f64>)],
    truth: &[(i64, Point3<f64>, f64)],
) -> (usize, usize, usize, Vec<[f64; 3]>) {
    let max = Mot3dConfig::default().max_distance_m;
    let mut taken = vec![false; truth.len()];
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (hi, (_, h)) in heads.iter().enumerate() {
        for (ti, (_, t, vis)) in truth.iter().enumerate() {
            let d = (h - t).norm();
            if *vis >= MIN_VISIBILITY && d <= max {
                pairs.push((d, hi, ti));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut matched = vec![false; heads.len()];
    for (_, hi, ti) in pairs {
        if !matched[hi] && !taken[ti] {
            matched[hi] = true;
            taken[ti] = true;
        }
    }
    let (mut dup, mut near, mut hidden, mut object) = (0, 0, 0, Vec::new());
    for (hi, (_, h)) in heads.iter().enumerate() {
        if matched[hi] {
            continue;
        }
        let nearest = truth
            .iter()
            .enumerate()
            .map(|(ti, (_, t, _))| (ti, (h - t).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match nearest {
            Some((ti, d)) if d <= max && taken[ti] => dup += 1,
            Some((ti, d)) if d <= NEAR_PERSON_M && truth[ti].2 < MIN_VISIBILITY => hidden += 1,
            Some((_, d)) if d <= NEAR_PERSON_M => near += 1,
            _ => object.push([h.x, h.y, h.z]),
        }
    }
    (dup, near, hidden, object)
}

/// Frames of a static scene where the chain reports exactly the expected people: each true
/// head within 0.3 m of one detection and no other detection (detector output, per frame).
pub fn frames_with_exact_people(sim_cfg: SimConfig, cfg: People3dConfig) -> (usize, usize) {
    const MATCH_M: f64 = 0.3;
    let sim = Simulator::new(sim_cfg).expect("sim");
    let k = sim.config().intrinsics.clone();
    let mut mtdt = People3d::new(cfg).expect("chain");
    let (mut good, mut n) = (0, 0);
    render_frames(&sim, sim.len(), |_, f| {
        let depth = f.frame.depth.as_ref().expect("depth");
        let (det, _) = mtdt
            .process(depth, Some(&f.frame.color), &k)
            .expect("chain");
        let truth: Vec<Vector3<f64>> = f.people.iter().map(|p| Vector3::from(p.head_cam)).collect();
        let ok = det.people.len() == truth.len()
            && truth.iter().all(|t| {
                det.people
                    .iter()
                    .filter(|p| (p.head - t).norm() < MATCH_M)
                    .count()
                    == 1
            });
        if !ok {
            eprintln!(
                "frame {n}: {} people, heads {:?}",
                det.people.len(),
                det.people.iter().map(|p| p.head).collect::<Vec<_>>()
            );
        }
        good += ok as usize;
        n += 1;
    });
    (good, n)
}
