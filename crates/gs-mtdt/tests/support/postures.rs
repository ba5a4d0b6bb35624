//! Postures scored on the simulator's posture scenes: each visible person's skeleton estimated
//! on their ground-truth box, lifted with the frame's depth, classified with gravity from the
//! true camera pose (and, for comparison, in the image alone), against their true posture.

use gs_core::cv::color_to_bgr_mat;
use gs_mtdt::head_pose::{head_pose, yaw_deg, HeadPoseConfig};
use gs_mtdt::posture::{classify, Posture, PostureConfig};
use gs_mtdt::skeleton::PoseNet;
use gs_mtdt::skeleton_depth::{lift, LiftConfig};
use gs_sim::{SimConfig, Simulator};
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// People less visible than this, or shorter in the image, are not scored.
const MIN_VISIBILITY: f64 = 0.6;
/// See [`MIN_VISIBILITY`], pixels.
const MIN_HEIGHT_PX: f64 = 48.0;

/// Counts of (true posture, classified posture).
#[derive(Debug, Default)]
pub struct Score {
    /// With 3D keypoints and gravity.
    pub with_gravity: BTreeMap<(&'static str, &'static str), usize>,
    /// In the image alone.
    pub image_only: BTreeMap<(&'static str, &'static str), usize>,
    /// People scored (visible enough).
    pub people: usize,
    /// Of them, with a skeleton.
    pub skeletons: usize,
    /// Head centre errors, metres, of the people with a head pose.
    pub head_m: Vec<f64>,
    /// Yaw errors, degrees (people not lying, with a yaw).
    pub yaw_deg: Vec<f64>,
    /// Pitch errors, degrees (with a pitch).
    pub pitch_deg: Vec<f64>,
    /// Yaw errors of the heads whose nose was found (the ears' line alone cannot tell a face
    /// from the back of a head).
    pub yaw_nose_deg: Vec<f64>,
}

/// Median and RMS of `v`.
pub fn median_rms(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let rms = (s.iter().map(|x| x * x).sum::<f64>() / s.len() as f64).sqrt();
    (s[s.len() / 2], rms)
}

impl Score {
    /// Share of scored people classified right (no skeleton counts as wrong).
    pub fn accuracy(m: &BTreeMap<(&'static str, &'static str), usize>, people: usize) -> f64 {
        let right: usize = m.iter().filter(|((t, c), _)| t == c).map(|(_, n)| n).sum();
        right as f64 / people.max(1) as f64
    }

    /// Right / scored per true posture.
    pub fn per_posture(
        m: &BTreeMap<(&'static str, &'static str), usize>,
    ) -> BTreeMap<&'static str, (usize, usize)> {
        let mut out: BTreeMap<&'static str, (usize, usize)> = BTreeMap::new();
        for ((t, c), n) in m {
            let e = out.entry(t).or_default();
            e.1 += n;
            if t == c {
                e.0 += n;
            }
        }
        out
    }
}

fn truth_name(p: gs_sim::Posture) -> &'static str {
    p.as_str()
}

/// Scores every `step`-th frame of `cfg`.
pub fn score(net: &mut PoseNet, cfg: SimConfig, step: usize) -> Score {
    let sim = Simulator::new(cfg).expect("simulator");
    let k = sim.config().intrinsics.clone();
    let pc = PostureConfig::default();
    let hc = HeadPoseConfig::default();
    let mut s = Score::default();
    for i in (0..sim.len()).step_by(step.max(1)) {
        let f = sim.render(i).expect("render");
        let bgr = color_to_bgr_mat(&f.frame.color).expect("bgr");
        let up = f.pose.rotation.inverse() * Vector3::z();
        for p in &f.people {
            let Some(b) = p.bbox else { continue };
            if p.visibility < MIN_VISIBILITY || b.h.max(b.w) < MIN_HEIGHT_PX {
                continue;
            }
            s.people += 1;
            let truth = truth_name(p.posture);
            let (g, im) = match net.estimate(&bgr, &b).expect("estimate") {
                Some(mut sk) => {
                    s.skeletons += 1;
                    if let Some(d) = &f.frame.depth {
                        lift(&mut sk, d, &k, &LiftConfig::default());
                    }
                    if let Some(h) = head_pose(&sk, up, &hc) {
                        let truth_head = Vector3::from(p.head_cam);
                        s.head_m
                            .push((Vector3::from(h.position) - truth_head).norm());
                        let face = f.pose.rotation.inverse() * Vector3::from(p.face_world);
                        if let (Some(got), Some(want)) =
                            (h.yaw_deg, yaw_deg(&truth_head, &face, &up))
                        {
                            let err = (got - want + 540.0).rem_euclid(360.0) - 180.0;
                            s.yaw_deg.push(err);
                            if h.pitch_deg.is_some() {
                                s.yaw_nose_deg.push(err);
                            }
                            if std::env::var_os("HEAD_DEBUG").is_some() {
                                let names: Vec<&str> = sk
                                    .keypoints
                                    .iter()
                                    .filter(|k| k.xyz.is_some())
                                    .map(|k| k.name.as_str())
                                    .collect();
                                eprintln!("frame {i} person {} {truth}: yaw {got:.0} want {want:.0}; head {:?} truth {:?} {names:?}", p.id, h.position, p.head_cam);
                            }
                        }
                        if let Some(got) = h.pitch_deg {
                            let want = face.dot(&up).clamp(-1.0, 1.0).asin().to_degrees();
                            s.pitch_deg.push(got - want);
                        }
                    }
                    let g = classify(&sk, Some(up), &pc);
                    if std::env::var_os("POSTURE_DEBUG").is_some() && g.as_str() != truth {
                        let names: Vec<String> = sk
                            .keypoints
                            .iter()
                            .map(|k| format!("{}:{:.2}", k.name, k.confidence))
                            .collect();
                        eprintln!(
                            "frame {i} person {} {truth} -> {g:?} {:?} {b:?} {names:?}",
                            p.id, sk.turn
                        );
                    }
                    (g, classify(&sk, None, &pc))
                }
                None => {
                    if std::env::var_os("POSTURE_DEBUG").is_some() {
                        eprintln!("frame {i} person {} {truth}: no skeleton {b:?}", p.id);
                    }
                    (Posture::Unknown, Posture::Unknown)
                }
            };
            *s.with_gravity.entry((truth, g.as_str())).or_default() += 1;
            *s.image_only.entry((truth, im.as_str())).or_default() += 1;
        }
    }
    s
}
