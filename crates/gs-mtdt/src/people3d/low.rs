//! People who are not standing (issue 13 item 5): clusters too low for a standing person
//! (a person sitting on the ground, lying, crouching) are kept only when the pose network
//! finds a body in them. The network costs ~65 ms a crop, so each low place is checked once
//! and then again now and then, within a credit of checks per frame; between checks a place
//! keeps its verdict, followed from frame to frame by the nearest low proposal.

use super::proposal::Proposal;
use super::Plane;
use crate::posture::{classify, Posture, PostureConfig};
use crate::skeleton::{PoseNet, Skeleton};
use crate::skeleton_depth::{lift, LiftConfig};
use crate::Result;
use gs_core::{cv::color_to_bgr_mat, ColorImage, DepthImage, Intrinsics};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Parameters of the low-people path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LowPeopleConfig {
    /// Look for sitting and lying people at all (it also needs a pose network).
    pub enabled: bool,
    /// Lowest top above the floor of a low person, metres (a person lying on their back is
    /// 0.2-0.3 m thick; the clusters start at 0.12 m).
    pub min_height: f64,
    /// Narrowest footprint, metres.
    pub min_width: f64,
    /// Widest footprint, metres (a person lying stretched out, arms up).
    pub max_width: f64,
    /// A low place keeps its verdict while a low proposal's centroid stays this close to it
    /// from one frame to the next, metres.
    pub place_radius: f64,
    /// A place not seen for this many frames is forgotten.
    pub forget_frames: u64,
    /// A place found to be a person is checked again after this many frames.
    pub recheck_person_frames: u64,
    /// A place found to be no person is checked again after this many frames, doubled
    /// after each further miss (a person the network missed once is not given up on; a
    /// chair costs less and less) up to `max_recheck_other_frames`.
    pub recheck_other_frames: u64,
    /// See `recheck_other_frames`.
    pub max_recheck_other_frames: u64,
    /// A place found to be a person keeps that verdict through this many checks in a row
    /// that find no body (the network misses a person now and then: a turned head, blur).
    pub keep_through_misses: u32,
    /// Checks earned per frame (0.05 = one every 20 frames: at 30 fps ~0.1 of a core).
    pub checks_per_frame: f64,
    /// Most checks saved up (several places appearing at once get checked on the frames
    /// that follow).
    pub max_credit: f64,
    /// Most checks on one frame (bounds the frame's latency: each is a network pass).
    pub max_checks_per_frame: usize,
    /// Fewest keypoints for a body.
    pub min_keypoints: usize,
    /// Detection confidence given to a place the network found a body in.
    pub confidence: f64,
    /// A standing-height person whose top is this high above the floor is taken to stand (a
    /// seated adult's head is at most ~1.35 m up), metres.
    pub standing_above: f64,
    /// The posture rules.
    pub posture: PostureConfig,
    /// The lift of keypoints to 3D.
    pub lift: LiftConfig,
}

impl Default for LowPeopleConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            min_height: 0.2,
            min_width: 0.3,
            max_width: 2.4,
            place_radius: 0.4,
            forget_frames: 15,
            recheck_person_frames: 90,
            recheck_other_frames: 20,
            max_recheck_other_frames: 80,
            keep_through_misses: 2,
            checks_per_frame: 0.05,
            max_credit: 4.0,
            max_checks_per_frame: 1,
            min_keypoints: 6,
            confidence: 0.8,
            standing_above: 1.45,
            posture: PostureConfig::default(),
            lift: LiftConfig::default(),
        }
    }
}

/// What the network made of a low place.
#[derive(Debug, Clone, PartialEq)]
pub struct LowVerdict {
    /// The body's posture.
    pub posture: Posture,
    /// From the proposal's centroid to the head, camera frame, metres.
    pub head_offset: Vector3<f64>,
}

#[derive(Debug, Clone)]
struct Place {
    centroid: Vector3<f64>,
    seen: u64,
    checked: Option<u64>,
    verdict: Option<LowVerdict>,
    /// Checks in a row that found no body.
    misses: u32,
}

/// The low-people path of one camera.
pub struct LowPeople {
    cfg: LowPeopleConfig,
    net: Option<PoseNet>,
    places: Vec<Place>,
    frame: u64,
    credit: f64,
    /// Checks run so far (each one pose-network pass).
    pub checks: u64,
}

impl std::fmt::Debug for LowPeople {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LowPeople")
            .field("net", &self.net.is_some())
            .field("places", &self.places.len())
            .field("checks", &self.checks)
            .finish()
    }
}

impl LowPeople {
    /// The path without a network (it finds no one until [`LowPeople::set_net`]).
    pub fn new(cfg: LowPeopleConfig) -> Self {
        Self {
            credit: cfg.max_credit,
            cfg,
            net: None,
            places: Vec::new(),
            frame: 0,
            checks: 0,
        }
    }

    /// Whether low proposals are worth making (enabled, with a network).
    pub fn active(&self) -> bool {
        self.cfg.enabled && self.net.is_some()
    }

    /// Gives the path its pose network (`None` turns it off).
    pub fn set_net(&mut self, net: Option<PoseNet>) {
        self.net = net;
        self.places.clear();
    }

    /// The configuration in use.
    pub fn config(&self) -> &LowPeopleConfig {
        &self.cfg
    }

    /// The verdicts of this frame's low proposals: `Some` for each one that is a person.
    pub fn judge(
        &mut self,
        props: &[Proposal],
        color: Option<&ColorImage>,
        depth: &DepthImage,
        k: &Intrinsics,
        plane: &Plane,
    ) -> Result<Vec<Option<LowVerdict>>> {
        self.frame += 1;
        self.credit = (self.credit + self.cfg.checks_per_frame).min(self.cfg.max_credit);
        let frame = self.frame;
        let forget = self.cfg.forget_frames;
        self.places
            .retain(|p| frame.saturating_sub(p.seen) <= forget);
        let slots = self.follow(props);
        let mut due: Vec<(u64, usize)> = slots
            .iter()
            .enumerate()
            .filter_map(|(j, &s)| {
                let p = self.places.get(s)?;
                let wait = if p.verdict.is_some() {
                    self.cfg.recheck_person_frames
                } else {
                    let doubled = self
                        .cfg
                        .recheck_other_frames
                        .saturating_mul(1u64 << p.misses.saturating_sub(1).min(16));
                    doubled.min(self.cfg.max_recheck_other_frames)
                };
                match p.checked {
                    None => Some((0, j)),
                    Some(c) if frame.saturating_sub(c) >= wait => Some((c, j)),
                    Some(_) => None,
                }
            })
            .collect();
        // Never-checked places first, then the longest unchecked.
        due.sort();
        // The frame is converted only when a check will run (not while due places wait for
        // credit).
        let can_check = !due.is_empty() && self.net.is_some() && self.credit >= 1.0;
        if let (Some(img), true) = (color, can_check) {
            let bgr = color_to_bgr_mat(img)?;
            for (_, j) in due.into_iter().take(self.cfg.max_checks_per_frame) {
                if self.credit < 1.0 {
                    break;
                }
                self.credit -= 1.0;
                self.checks += 1;
                let verdict = self.check(&bgr, &props[j], depth, k, plane)?;
                if let Some(p) = self.places.get_mut(slots[j]) {
                    p.checked = Some(frame);
                    p.misses = if verdict.is_some() {
                        0
                    } else {
                        p.misses.saturating_add(1)
                    };
                    if verdict.is_some() || p.misses > self.cfg.keep_through_misses {
                        p.verdict = verdict;
                    }
                }
            }
        }
        Ok(slots
            .iter()
            .map(|&s| self.places.get(s).and_then(|p| p.verdict.clone()))
            .collect())
    }

    /// Matches each proposal to the nearest free place (or a new one) and moves the place
    /// there; returns each proposal's place id.
    fn follow(&mut self, props: &[Proposal]) -> Vec<usize> {
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (j, prop) in props.iter().enumerate() {
            for (i, p) in self.places.iter().enumerate() {
                let d = (p.centroid - prop.centroid).norm();
                if d <= self.cfg.place_radius {
                    pairs.push((d, j, i));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut of_prop = vec![None; props.len()];
        let mut taken = vec![false; self.places.len()];
        for (_, j, i) in pairs {
            if of_prop[j].is_none() && !taken[i] {
                of_prop[j] = Some(i);
                taken[i] = true;
            }
        }
        let frame = self.frame;
        let mut ids = Vec::with_capacity(props.len());
        for (j, prop) in props.iter().enumerate() {
            let i = match of_prop[j] {
                Some(i) => i,
                None => {
                    self.places.push(Place {
                        centroid: prop.centroid,
                        seen: frame,
                        checked: None,
                        verdict: None,
                        misses: 0,
                    });
                    self.places.len() - 1
                }
            };
            let p = &mut self.places[i];
            p.centroid = prop.centroid;
            p.seen = frame;
            ids.push(i);
        }
        ids
    }

    /// One pose-network pass on a low proposal.
    fn check(
        &mut self,
        bgr: &opencv::core::Mat,
        prop: &Proposal,
        depth: &DepthImage,
        k: &Intrinsics,
        plane: &Plane,
    ) -> Result<Option<LowVerdict>> {
        let Some(net) = self.net.as_mut() else {
            return Ok(None);
        };
        let Some(mut sk) = net.estimate(bgr, &prop.bbox)? else {
            return Ok(None);
        };
        if sk.keypoints.len() < self.cfg.min_keypoints {
            return Ok(None);
        }
        if depth.width == k.width && depth.height == k.height {
            lift(&mut sk, depth, k, &self.cfg.lift);
        }
        let posture = classify(&sk, Some(plane.n), &self.cfg.posture);
        let head = head_of(&sk).unwrap_or(prop.head);
        Ok(Some(LowVerdict {
            posture,
            head_offset: head - prop.centroid,
        }))
    }
}

/// The head in 3D: the mean of the lifted face keypoints, else the neck.
fn head_of(sk: &Skeleton) -> Option<Vector3<f64>> {
    let face: Vec<Vector3<f64>> = ["nose", "right_eye", "left_eye", "right_ear", "left_ear"]
        .iter()
        .filter_map(|n| sk.get(n).and_then(|kp| kp.xyz))
        .map(Vector3::from)
        .collect();
    if !face.is_empty() {
        return Some(face.iter().sum::<Vector3<f64>>() / face.len() as f64);
    }
    sk.get("neck").and_then(|kp| kp.xyz).map(Vector3::from)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gs_core::BBox;

    fn prop(x: f64) -> Proposal {
        let c = Vector3::new(x, 1.0, 3.0);
        Proposal {
            voxels: Vec::new(),
            head: c,
            top: c,
            centroid: c,
            foot: c,
            height: 0.3,
            width: 1.6,
            bbox: BBox::new(10.0, 10.0, 100.0, 30.0),
            head_box: BBox::new(10.0, 10.0, 10.0, 10.0),
        }
    }

    #[test]
    fn places_follow_their_proposal_and_are_forgotten_when_gone() {
        let cfg = LowPeopleConfig::default();
        let mut low = LowPeople::new(cfg.clone());
        assert!(!low.active(), "no network, not active");
        let depth = DepthImage::new(4, 4, vec![0; 16], 0.001).expect("depth");
        let k = Intrinsics::kinect();
        let plane = Plane::from_coeffs([0.0, -1.0, 0.0, 1.5]).expect("plane");
        // A proposal moving 0.1 m a frame stays one place; one far away is another.
        for i in 0..5 {
            let v = low
                .judge(&[prop(i as f64 * 0.1), prop(5.0)], None, &depth, &k, &plane)
                .expect("judge");
            assert_eq!(v, vec![None, None], "no network, no verdict");
            assert_eq!(low.places.len(), 2);
        }
        assert!((low.places[0].centroid.x - 0.4).abs() < 1e-12);
        // Gone for longer than forget_frames: forgotten.
        for _ in 0..=cfg.forget_frames + 1 {
            low.judge(&[], None, &depth, &k, &plane).expect("judge");
        }
        assert!(low.places.is_empty());
        assert_eq!(low.checks, 0);
    }
}
