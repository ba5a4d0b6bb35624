//! Sitting and lying people through the whole 3D chain (detector with the pose network,
//! tracker): per true posture, how often a visible person is served (a confirmed track's
//! head within 0.5 m, world frame through the true camera pose) and labelled right.

use super::sim3d::render_frames;
use gs_mtdt::people3d::{People3d, People3dConfig};
use gs_mtdt::posture::Posture;
use gs_mtdt::skeleton::PoseNet;
use gs_sim::{SimConfig, Simulator};
use nalgebra::Point3;
use std::collections::BTreeMap;

/// People less visible than this are not expected.
const MIN_VISIBILITY: f64 = 0.3;
/// A served head this close to a true one is that person, metres.
const MATCH_M: f64 = 0.5;
/// A false person farther than this from everyone is an object, metres.
const NEAR_M: f64 = 1.0;

/// Per true posture: person-frames expected, served, served with the right posture.
#[derive(Debug, Default, Clone)]
pub struct LowScore {
    /// (expected, served, labelled right) per true posture.
    pub by_posture: BTreeMap<&'static str, (usize, usize, usize)>,
    /// Confirmed tracks matched to no expected person, all frames.
    pub false_people: usize,
    /// Of them, on a person too little in view to be expected (visibility < 0.3, within
    /// 0.5 m): a real person, not counted either way by MOTChallenge's rule.
    pub on_barely_visible: usize,
    /// Of them, far (> 1 m) from every person: objects taken for people.
    pub objects: usize,
    /// Frames run.
    pub frames: usize,
    /// Pose-network passes on low places.
    pub checks: u64,
}

impl LowScore {
    /// Served / expected of one true posture.
    pub fn recall(&self, posture: &str) -> f64 {
        let (n, s, _) = self.by_posture.get(posture).copied().unwrap_or_default();
        s as f64 / n.max(1) as f64
    }

    /// Labelled right / served of one true posture.
    pub fn labelled(&self, posture: &str) -> f64 {
        let (_, s, r) = self.by_posture.get(posture).copied().unwrap_or_default();
        r as f64 / s.max(1) as f64
    }

    /// One line for logs and BENCHMARKS.md.
    pub fn line(&self) -> String {
        let mut out = String::new();
        for (p, (n, s, r)) in &self.by_posture {
            out += &format!(
                "{p}: served {s}/{n} ({:.3}), labelled {r}/{s} ({:.3}); ",
                *s as f64 / (*n).max(1) as f64,
                *r as f64 / (*s).max(1) as f64
            );
        }
        out + &format!(
            "false people {} ({:.3}/frame; {} on barely visible people, {} objects), {} checks in {} frames",
            self.false_people,
            self.false_people as f64 / self.frames.max(1) as f64,
            self.on_barely_visible,
            self.objects,
            self.checks,
            self.frames
        )
    }
}

fn truth_name(p: gs_sim::Posture) -> &'static str {
    match p {
        gs_sim::Posture::Standing => "standing",
        gs_sim::Posture::Sitting => "sitting",
        gs_sim::Posture::Lying => "lying",
    }
}

/// Runs the chain with `net` over `sim_cfg` `loops` times in a row (the posture scenes'
/// camera paths end where they start; tracking in the world frame of the true pose, as with
/// SLAM) and scores each pass.
pub fn score(sim_cfg: SimConfig, loops: usize, net: Option<PoseNet>) -> Vec<LowScore> {
    let sim = Simulator::new(sim_cfg).expect("sim");
    let k = sim.config().intrinsics.clone();
    let mut chain = People3d::new(People3dConfig::default()).expect("chain");
    chain.set_pose_net(net);
    let mut out = Vec::new();
    for _ in 0..loops {
        let mut s = pass(&sim, &k, &mut chain);
        s.checks =
            chain.detector.low_checks() - out.iter().map(|o: &LowScore| o.checks).sum::<u64>();
        out.push(s);
    }
    out
}

fn pass(sim: &Simulator, k: &gs_core::Intrinsics, chain: &mut People3d) -> LowScore {
    let mut score = LowScore::default();
    render_frames(sim, sim.len(), |_, f| {
        let depth = f.frame.depth.as_ref().expect("depth");
        let (det, tracks) = chain
            .process_in_world(depth, Some(&f.frame.color), k, &f.pose)
            .expect("chain");
        score.frames += 1;
        let served: Vec<(Point3<f64>, Option<Posture>)> = tracks
            .iter()
            .filter(|t| t.confirmed)
            .map(|t| {
                let posture = t.detection.and_then(|d| det.people[d].posture);
                (Point3::from(t.head), posture)
            })
            .collect();
        let mut taken = vec![false; served.len()];
        for p in f.people.iter().filter(|p| p.visibility >= MIN_VISIBILITY) {
            let name = truth_name(p.posture);
            let e = score.by_posture.entry(name).or_default();
            e.0 += 1;
            let truth = Point3::from(p.head_world);
            let best = served
                .iter()
                .enumerate()
                .filter(|(i, (h, _))| !taken[*i] && (h - truth).norm() <= MATCH_M)
                .min_by(|a, b| (a.1 .0 - truth).norm().total_cmp(&(b.1 .0 - truth).norm()));
            if let Some((i, (_, posture))) = best {
                taken[i] = true;
                e.1 += 1;
                e.2 += usize::from(posture.map(|q| q.as_str()) == Some(name));
            }
        }
        score.false_people += taken.iter().filter(|t| !**t).count();
        for (h, _) in served
            .iter()
            .zip(&taken)
            .filter(|(_, t)| !**t)
            .map(|(s, _)| s)
        {
            let d = |keep: &dyn Fn(f64) -> bool| {
                f.people
                    .iter()
                    .filter(|p| keep(p.visibility))
                    .map(|p| (Point3::from(p.head_world) - h).norm())
                    .fold(f64::MAX, f64::min)
            };
            if d(&|v| v < MIN_VISIBILITY) <= MATCH_M {
                score.on_barely_visible += 1;
            } else if d(&|_| true) > NEAR_M {
                score.objects += 1;
            }
        }
    });
    score
}
