//! Skeletons and postures of the 2D stage's people (thesis 5.4.5), within a CPU budget: the
//! pose network costs ~65 ms a person, so each confirmed, visible person gets a fresh
//! skeleton about once a second (oldest first) while the time spent stays under a share of
//! one core for the whole server, split evenly between the sessions estimating skeletons (so
//! four drones cost what one does); a person's posture is carried between their skeletons.
//! Keypoints are lifted to 3D where the frame has depth of the colour image's size.

use gs_core::{cv::color_to_bgr_mat, Intrinsics, RgbdFrame};
use gs_mtdt::head_pose::{head_pose, HeadPose, HeadPoseConfig};
use gs_mtdt::posture::{classify, Posture, PostureConfig};
use gs_mtdt::skeleton::{Keypoint, PoseNet, SkeletonConfig, MODEL_FILE};
use gs_mtdt::skeleton_depth::{lift, LiftConfig};
use gs_mtdt::tracker2d::TrackState as Tracked2d;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Sessions with a loaded pose network now: they share [`SkeletonsConfig::budget`].
static ESTIMATING: AtomicUsize = AtomicUsize::new(0);
/// Environment variable overriding [`SkeletonsConfig::budget`] (share of one core; 0 = off).
pub const BUDGET_ENV: &str = "GS_SKELETON_BUDGET";
/// The budget's default, share of one core for all sessions together.
const DEFAULT_BUDGET: f64 = 0.1;

/// The budget from [`BUDGET_ENV`], else the default; a malformed value is refused with a
/// warning (the default stands).
pub(crate) fn budget_from_env() -> f64 {
    match std::env::var(BUDGET_ENV) {
        Err(_) => DEFAULT_BUDGET,
        Ok(v) => match v.trim().parse::<f64>() {
            Ok(b) if b.is_finite() && (0.0..=16.0).contains(&b) => b,
            _ => {
                tracing::warn!("{BUDGET_ENV}={v:?} is not a share of a core in [0, 16]; using {DEFAULT_BUDGET}");
                DEFAULT_BUDGET
            }
        },
    }
}

/// Parameters of the skeleton step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SkeletonsConfig {
    /// Whether skeletons are estimated at all.
    pub enabled: bool,
    /// A person's skeleton is refreshed after this long, seconds of stream time.
    pub refresh_s: f64,
    /// Share of one core all sessions' skeletons may spend together over stream time (0.1 =
    /// 100 ms a second), split evenly between the sessions.
    pub budget: f64,
    /// Most unspent budget carried forward, seconds (bounds a burst after a quiet spell).
    pub max_credit_s: f64,
    /// People shorter than this in the image are not estimated (the model finds nothing).
    pub min_height_px: f64,
    /// The pose network.
    pub skeleton: SkeletonConfig,
    /// The posture rules.
    pub posture: PostureConfig,
    /// The lift to 3D.
    pub lift: LiftConfig,
    /// The head's pose from the lifted face.
    pub head: HeadPoseConfig,
}

impl Default for SkeletonsConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            refresh_s: 1.0,
            budget: budget_from_env(),
            max_credit_s: 0.1,
            min_height_px: 48.0,
            skeleton: SkeletonConfig {
                model: crate::pipeline::detector2d::models_dir().join(MODEL_FILE),
                ..SkeletonConfig::default()
            },
            posture: PostureConfig::default(),
            lift: LiftConfig::default(),
            head: HeadPoseConfig::default(),
        }
    }
}

/// A skeleton estimated on this frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimated {
    /// Its keypoints, frame pixels (and camera-frame metres where lifted).
    pub keypoints: Vec<Keypoint>,
    /// The posture it shows.
    pub posture: Posture,
    /// The head's location and orientation, when the face had depth.
    pub head_pose: Option<HeadPose>,
}

#[derive(Debug, Clone, Copy)]
struct Last {
    at_s: f64,
    posture: Option<Posture>,
}

/// The step of one session.
pub struct Skeletons {
    cfg: SkeletonsConfig,
    net: Option<PoseNet>,
    intrinsics: Intrinsics,
    frame_rate: f64,
    last: HashMap<u64, Last>,
    credit_s: f64,
    clock: Option<(u64, i64, f64)>,
    /// Skeletons estimated, and frames with a due person left for lack of budget.
    pub estimated: u64,
    /// See [`Skeletons::estimated`].
    pub deferred: u64,
}

impl Skeletons {
    /// The step; without its model (or disabled) it does nothing, with a warning naming the
    /// command that fetches the model.
    pub fn new(cfg: SkeletonsConfig, intrinsics: Intrinsics, frame_rate: f64) -> Self {
        let net = if cfg.enabled && cfg.budget > 0.0 {
            match PoseNet::new(cfg.skeleton.clone()) {
                Ok(n) => {
                    ESTIMATING.fetch_add(1, Ordering::Relaxed);
                    Some(n)
                }
                Err(e) => {
                    tracing::warn!("skeletons and postures are off: {e}");
                    None
                }
            }
        } else {
            None
        };
        Self {
            net,
            intrinsics,
            frame_rate: if frame_rate.is_finite() && frame_rate > 0.0 {
                frame_rate
            } else {
                10.0
            },
            last: HashMap::new(),
            // A first person gets a skeleton at once.
            credit_s: cfg.max_credit_s,
            clock: None,
            estimated: 0,
            deferred: 0,
            cfg,
        }
    }

    /// Whether the pose network is loaded.
    pub fn active(&self) -> bool {
        self.net.is_some()
    }

    /// The person's latest known posture.
    pub fn posture(&self, track_id: u64) -> Option<Posture> {
        self.last.get(&track_id).and_then(|l| l.posture)
    }

    /// Forgets a deleted track.
    pub fn forget(&mut self, track_id: u64) {
        self.last.remove(&track_id);
    }

    /// Stream time of a frame, seconds: its own clock while that runs forward, else the
    /// frame counter at the session's rate (a client's clock is not trusted to be sane).
    fn stream_time(&mut self, frame: &RgbdFrame) -> f64 {
        let now = match self.clock {
            None => 0.0,
            Some((seq, ns, t)) => {
                let by_seq = frame.seq.saturating_sub(seq) as f64 / self.frame_rate;
                // A hostile clock (i64::MIN after i64::MAX) must not overflow.
                let by_clock = frame.timestamp_ns.saturating_sub(ns) as f64 * 1e-9;
                // Up to ten times the counter's step: beyond that the clock jumped.
                let step = if by_clock > 0.0 && by_clock <= 10.0 * by_seq.max(1.0 / self.frame_rate)
                {
                    by_clock
                } else {
                    by_seq
                };
                t + step
            }
        };
        let dt = self.clock.map_or(0.0, |(_, _, t)| now - t);
        self.clock = Some((frame.seq, frame.timestamp_ns, now));
        let share = self.cfg.budget / ESTIMATING.load(Ordering::Relaxed).max(1) as f64;
        self.credit_s = (self.credit_s + dt * share).min(self.cfg.max_credit_s);
        now
    }

    /// Estimates the skeletons due on this frame within the budget; `tracks` are the frame's
    /// confirmed tracks.
    pub fn run(&mut self, frame: &RgbdFrame, tracks: &[&Tracked2d]) -> HashMap<u64, Estimated> {
        let mut out = HashMap::new();
        if self.net.is_none() {
            return out;
        }
        let now = self.stream_time(frame);
        let mut due: Vec<(f64, &Tracked2d)> = tracks
            .iter()
            .filter(|t| t.is_visible() && t.bbox.h >= self.cfg.min_height_px)
            .filter_map(|t| {
                let since = self
                    .last
                    .get(&t.id.0)
                    .map_or(f64::INFINITY, |l| now - l.at_s);
                (since >= self.cfg.refresh_s).then_some((since, *t))
            })
            .collect();
        if due.is_empty() {
            return out;
        }
        if self.credit_s <= 0.0 {
            self.deferred += 1;
            return out;
        }
        due.sort_by(|a, b| b.0.total_cmp(&a.0));
        let bgr = match color_to_bgr_mat(&frame.color) {
            Ok(m) => m,
            Err(e) => {
                tracing::warn!(seq = frame.seq, "skeletons skipped: {e}");
                return out;
            }
        };
        let depth = frame
            .depth
            .as_ref()
            .filter(|d| d.width == frame.color.width && d.height == frame.color.height);
        let up = frame
            .attitude
            .map(|a| a.rotation_enu().inverse() * Vector3::z());
        for (_, t) in due {
            if self.credit_s <= 0.0 {
                self.deferred += 1;
                break;
            }
            let Some(net) = self.net.as_mut() else { break };
            let t0 = Instant::now();
            let result = net.estimate(&bgr, &t.bbox);
            self.credit_s -= t0.elapsed().as_secs_f64();
            let entry = self.last.entry(t.id.0).or_insert(Last {
                at_s: now,
                posture: None,
            });
            entry.at_s = now;
            match result {
                Ok(Some(mut sk)) => {
                    if let Some(d) = depth {
                        lift(&mut sk, d, &self.intrinsics, &self.cfg.lift);
                    }
                    let posture = classify(&sk, up, &self.cfg.posture);
                    // Without the drone's attitude the image's up stands for gravity's.
                    let head_up = up.unwrap_or_else(|| -Vector3::y());
                    let head = depth.and_then(|_| head_pose(&sk, head_up, &self.cfg.head));
                    if posture != Posture::Unknown || entry.posture.is_none() {
                        entry.posture = Some(posture);
                    }
                    self.estimated += 1;
                    out.insert(
                        t.id.0,
                        Estimated {
                            keypoints: sk.keypoints,
                            posture,
                            head_pose: head,
                        },
                    );
                }
                Ok(None) => {}
                Err(e) => tracing::warn!(seq = frame.seq, track = t.id.0, "skeleton: {e}"),
            }
        }
        out
    }
}

impl Drop for Skeletons {
    fn drop(&mut self) {
        if self.net.is_some() {
            ESTIMATING.fetch_sub(1, Ordering::Relaxed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gs_core::ColorImage;

    fn frame(seq: u64, timestamp_ns: i64) -> RgbdFrame {
        RgbdFrame {
            seq,
            timestamp_ns,
            color: ColorImage::new(2, 2, vec![0; 12]).expect("image"),
            depth: None,
            pose_hint: None,
            gps: None,
            attitude: None,
            height_agl: None,
        }
    }

    #[test]
    fn stream_time_follows_the_clock_and_survives_a_hostile_one() {
        let cfg = SkeletonsConfig {
            enabled: false,
            ..SkeletonsConfig::default()
        };
        let mut s = Skeletons::new(cfg, Intrinsics::kinect(), 10.0);
        assert_eq!(s.stream_time(&frame(1, i64::MAX)), 0.0);
        // The clock jumps back to its minimum: the frame counter's step is taken instead.
        let t = s.stream_time(&frame(2, i64::MIN));
        assert!((t - 0.1).abs() < 1e-9, "{t}");
        let t = s.stream_time(&frame(3, i64::MIN + 200_000_000));
        assert!((t - 0.3).abs() < 1e-9, "the clock's 0.2 s: {t}");
    }
}
