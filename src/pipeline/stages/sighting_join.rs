//! The 3D stage's people placed on Earth once their frame's local pose is known. With SLAM in
//! the session the 3D stage usually runs ahead of it (a few ms a frame against SLAM's tens),
//! so the SLAM pose of a frame often arrives after the 3D stage has finished it: a frame's
//! GNSS fix and people wait here (bounded) until SLAM tracked, lost or skipped that frame,
//! and are then aligned and located in seq order. With pose hints (no SLAM) nothing waits.
//! A person seen with a pose before the drone's map was aligned to its GPS track is placed at
//! the drone (the direction is unknown); once the alignment is fitted, each such track's last
//! sighting is placed again where the person is, so its find moves there.

use super::geo_locate::GeoLocator;
use crate::pipeline::events::SightingEvent;
use crate::pipeline::live::SlamResult;
use gs_core::GeoFix;
use nalgebra::{Isometry3, Vector3};
use std::collections::{HashMap, VecDeque};

/// A frame waits at most this many frames (3 s at 30 fps) for SLAM, e.g. when the SLAM stage
/// was turned off; then its people are placed as without a pose.
pub const MAX_WAIT_FRAMES: u64 = 90;
/// At most this many frames wait (a stalled SLAM cannot grow the queue without bound).
pub const MAX_PENDING: usize = 256;
/// At most this many tracks' provisional sightings are kept for placing again.
pub const MAX_PROVISIONAL: usize = 64;

/// A confirmed person of one frame, to be placed.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The session's 3D track.
    pub track_id: u64,
    /// Head, camera frame, metres.
    pub head_cam: Vector3<f64>,
    /// Box in the colour image.
    pub bbox: Option<gs_core::BBox>,
    /// Detector confidence.
    pub confidence: f64,
    /// The person's latest known posture.
    pub posture: Option<gs_mtdt::posture::Posture>,
}

/// Where a frame's local pose comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LocalPose {
    /// Known now (the drone's pose hint, or none).
    Known(Option<Isometry3<f64>>),
    /// SLAM's pose of the frame, looked up by seq.
    Slam,
}

#[derive(Debug, Clone)]
struct Pending {
    seq: u64,
    timestamp_ns: i64,
    gps: Option<GeoFix>,
    local: LocalPose,
    people: Vec<Candidate>,
}

/// A sighting placed at the drone while the map was not aligned yet, to place again.
#[derive(Debug, Clone)]
struct Provisional {
    seq: u64,
    timestamp_ns: i64,
    pose: Isometry3<f64>,
    person: Candidate,
}

/// The queue of frames waiting for their pose, and the session's geo-referencing.
#[derive(Debug, Clone)]
pub struct SightingJoin {
    locator: GeoLocator,
    pending: VecDeque<Pending>,
    /// By track: its newest sighting placed before the alignment was fitted.
    provisional: HashMap<u64, Provisional>,
    /// The newest frame's timestamp (sightings are dated relative to it).
    newest_ns: i64,
    drone_id: String,
}

impl SightingJoin {
    /// An empty queue over `locator` for `drone_id`'s session.
    pub fn new(locator: GeoLocator, drone_id: String) -> Self {
        Self {
            locator,
            pending: VecDeque::new(),
            provisional: HashMap::new(),
            newest_ns: i64::MIN,
            drone_id,
        }
    }

    /// Frames waiting for their pose.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// Queues frame `seq`'s (taken at `timestamp_ns`) fix and people (frames with neither
    /// are not kept).
    pub fn push(
        &mut self,
        seq: u64,
        timestamp_ns: i64,
        gps: Option<GeoFix>,
        local: LocalPose,
        people: Vec<Candidate>,
    ) {
        self.newest_ns = self.newest_ns.max(timestamp_ns);
        if gps.is_none() && people.is_empty() {
            return;
        }
        self.pending.push_back(Pending {
            seq,
            timestamp_ns,
            gps,
            local,
            people,
        });
    }

    /// Places, in seq order, every queued frame whose pose is settled (`slam` says what SLAM
    /// made of a seq), as of frame `now`; `flush` settles the rest as without a pose.
    pub fn drain(
        &mut self,
        now: u64,
        slam: impl Fn(u64) -> SlamResult,
        flush: bool,
    ) -> Vec<SightingEvent> {
        let mut out = Vec::new();
        while let Some(front) = self.pending.front() {
            let overdue = flush
                || self.pending.len() > MAX_PENDING
                || now.saturating_sub(front.seq) > MAX_WAIT_FRAMES;
            // A frame SLAM skipped (it was behind) while SLAM tracks and the map is aligned:
            // its people are better left out than placed at the drone.
            let mut skipped = false;
            let pose = match front.local {
                LocalPose::Known(p) => p,
                LocalPose::Slam => match slam(front.seq) {
                    SlamResult::Tracked(p) => Some(super::mtdt3d::pose_of(&p)),
                    SlamResult::Never => {
                        skipped = self.locator.fitted();
                        None
                    }
                    SlamResult::Lost => None,
                    SlamResult::Pending if overdue => None,
                    SlamResult::Pending => break,
                },
            };
            let Some(mut f) = self.pending.pop_front() else {
                break;
            };
            if skipped {
                f.people.clear();
            }
            let was_fitted = self.locator.fitted();
            self.locator.observe(f.gps.as_ref(), pose.as_ref());
            let fitted = self.locator.fitted();
            if fitted && !was_fitted {
                self.place_again(&mut out);
            }
            for c in f.people {
                let Some(ev) = self.sighting(f.seq, f.timestamp_ns, &c, pose.as_ref()) else {
                    continue;
                };
                out.push(ev);
                match pose {
                    Some(p) if !fitted => {
                        if self.provisional.len() < MAX_PROVISIONAL
                            || self.provisional.contains_key(&c.track_id)
                        {
                            let v = Provisional {
                                seq: f.seq,
                                timestamp_ns: f.timestamp_ns,
                                pose: p,
                                person: c.clone(),
                            };
                            self.provisional.insert(c.track_id, v);
                        }
                    }
                    _ => {
                        self.provisional.remove(&c.track_id);
                    }
                }
            }
        }
        out
    }

    /// The tracks placed at the drone before the alignment, placed again with it.
    fn place_again(&mut self, out: &mut Vec<SightingEvent>) {
        let mut all: Vec<Provisional> = self.provisional.drain().map(|(_, v)| v).collect();
        all.sort_by_key(|v| v.seq);
        for v in all {
            out.extend(self.sighting(v.seq, v.timestamp_ns, &v.person, Some(&v.pose)));
        }
    }

    fn sighting(
        &self,
        seq: u64,
        timestamp_ns: i64,
        c: &Candidate,
        pose: Option<&Isometry3<f64>>,
    ) -> Option<SightingEvent> {
        let at = self.locator.locate(&c.head_cam, pose)?;
        let age_ns = self.newest_ns.saturating_sub(timestamp_ns).max(0);
        Some(SightingEvent {
            drone_id: self.drone_id.clone(),
            track_id: c.track_id,
            seq,
            at,
            bbox: c.bbox,
            confidence: c.confidence,
            age_s: age_ns as f64 * 1e-9,
            taken_ns: Some(timestamp_ns),
            posture: c.posture,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::stages::slam_convert::proto_pose;
    use gs_geo::{AlignConfig, EnuFrame};
    use nalgebra::{Point3, Translation3, UnitQuaternion};

    fn join() -> SightingJoin {
        SightingJoin::new(GeoLocator::new(AlignConfig::default()), "d".into())
    }

    /// Frame times at 30 fps.
    fn ts(seq: u64) -> i64 {
        seq as i64 * 1_000_000_000 / 30
    }

    fn cand(track_id: u64, head_cam: Vector3<f64>) -> Candidate {
        Candidate {
            track_id,
            head_cam,
            bbox: None,
            confidence: 0.9,
            posture: None,
        }
    }

    /// A camera flying a 10 m circle 20 m up (a full lap in 210 frames), looking down.
    fn cam(seq: u64) -> Isometry3<f64> {
        let a = seq as f64 * 0.03;
        Isometry3::from_parts(
            Translation3::new(10.0 * a.cos(), 10.0 * a.sin(), 20.0),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, a),
        )
    }

    #[test]
    fn people_wait_for_their_frames_slam_pose_and_are_then_placed_precisely() {
        let origin = GeoFix::new(46.5, 7.9, 1000.0).expect("fix");
        let enu = EnuFrame::new(origin);
        let person = Vector3::new(3.0, 4.0, 1.7);
        let mut j = join();
        let mut placed = Vec::new();
        for seq in 1..=120 {
            let c = cam(seq);
            let fix = enu.to_geo(&c.translation.vector).expect("fix");
            let head = (c.inverse() * Point3::from(person)).coords;
            j.push(
                seq,
                ts(seq),
                Some(fix),
                LocalPose::Slam,
                vec![cand(1, head)],
            );
            // SLAM is 10 frames behind the 3D stage.
            let slam_done = seq.saturating_sub(10);
            let got = j.drain(
                seq,
                |s| {
                    if s <= slam_done {
                        SlamResult::Tracked(proto_pose(&cam(s)))
                    } else {
                        SlamResult::Pending
                    }
                },
                false,
            );
            assert!(got.iter().all(|e| e.seq <= slam_done));
            placed.extend(got);
        }
        assert_eq!(j.pending(), 10, "the frames SLAM has not reached wait");
        // 110 frames' sightings, and the one placed at the drone just before the alignment
        // was fitted, placed again with it.
        assert_eq!(placed.len(), 111);
        let last = placed.last().expect("placed");
        let got = enu.to_enu(&GeoFix::new(last.at.lat, last.at.lon, last.at.alt).expect("fix"));
        assert!((got - person).norm() < 0.05, "{got} vs {person}");
        assert!(last.at.sigma_m < 1.0, "{}", last.at.sigma_m);
        // At close the rest are placed without a pose (at the drone, coarse).
        let rest = j.drain(120, |_| SlamResult::Pending, true);
        assert_eq!(rest.len(), 10);
        assert!(rest.iter().all(|e| e.at.sigma_m > 15.0));
        assert_eq!(j.pending(), 0);
    }

    #[test]
    fn people_seen_before_the_map_was_aligned_are_placed_again_once_it_is() {
        let origin = GeoFix::new(46.5, 7.9, 1000.0).expect("fix");
        let enu = EnuFrame::new(origin);
        let person = Vector3::new(3.0, 4.0, 1.7);
        let mut j = join();
        let mut first = Vec::new();
        let mut again = Vec::new();
        for seq in 1..=150 {
            let c = cam(seq);
            let fix = enu.to_geo(&c.translation.vector).expect("fix");
            // Track 7 is seen on the first five frames only, long before the alignment.
            let people = if seq <= 5 {
                vec![cand(7, (c.inverse() * Point3::from(person)).coords)]
            } else {
                vec![]
            };
            j.push(seq, ts(seq), Some(fix), LocalPose::Known(Some(c)), people);
            let got = j.drain(seq, |_| SlamResult::Never, false);
            if seq <= 5 {
                first.extend(got);
            } else {
                again.extend(got);
            }
        }
        assert_eq!(first.len(), 5);
        assert!(
            first.iter().all(|e| e.at.sigma_m > 5.0),
            "placed at the drone first"
        );
        assert_eq!(
            again.len(),
            1,
            "the track's last sighting, placed again: {again:?}"
        );
        let e = &again[0];
        assert_eq!((e.track_id, e.seq), (7, 5));
        let got = enu.to_enu(&GeoFix::new(e.at.lat, e.at.lon, e.at.alt).expect("fix"));
        assert!((got - person).xy().norm() < 0.1, "{got} vs {person}");
        assert!(e.at.sigma_m < 1.0, "{}", e.at.sigma_m);
        // Dated back to its frame: placed on a later frame.
        assert!(e.age_s > 0.5, "{}", e.age_s);
    }

    #[test]
    fn a_skipped_or_lost_frame_is_settled_and_a_stalled_slam_does_not_grow_the_queue() {
        let origin = GeoFix::new(46.5, 7.9, 1000.0).expect("fix");
        let mut j = join();
        j.push(1, ts(1), Some(origin), LocalPose::Slam, vec![]);
        j.push(
            2,
            ts(2),
            Some(origin),
            LocalPose::Slam,
            vec![cand(1, Vector3::z())],
        );
        // Frames with neither fix nor people are not kept.
        j.push(3, ts(3), None, LocalPose::Slam, vec![]);
        assert_eq!(j.pending(), 2);
        let got = j.drain(
            2,
            |s| {
                if s == 1 {
                    SlamResult::Never
                } else {
                    SlamResult::Lost
                }
            },
            false,
        );
        assert_eq!(got.len(), 1);
        assert_eq!(j.pending(), 0);
        // SLAM never answers: frames are settled once overdue, the queue stays bounded.
        for seq in 10..(10 + MAX_WAIT_FRAMES + 50) {
            j.push(
                seq,
                ts(seq),
                Some(origin),
                LocalPose::Slam,
                vec![cand(2, Vector3::z())],
            );
            let _ = j.drain(seq, |_| SlamResult::Pending, false);
            assert!(j.pending() as u64 <= MAX_WAIT_FRAMES + 1);
        }
        // Once the map is aligned, a frame SLAM skipped adds its fix but places no one at the
        // drone (its neighbours SLAM tracked place them precisely).
        let mut m = join();
        let enu = EnuFrame::new(origin);
        for seq in 1..=150 {
            let c = cam(seq);
            let fix = enu.to_geo(&c.translation.vector).expect("fix");
            let head = (c.inverse() * Point3::from(Vector3::new(3.0, 4.0, 1.7))).coords;
            m.push(
                seq,
                ts(seq),
                Some(fix),
                LocalPose::Slam,
                vec![cand(3, head)],
            );
            let got = m.drain(
                seq,
                |s| {
                    if s % 2 == 0 {
                        SlamResult::Tracked(proto_pose(&cam(s)))
                    } else {
                        SlamResult::Never
                    }
                },
                false,
            );
            if seq > 100 {
                assert!(got.iter().all(|e| e.at.sigma_m < 1.0), "{got:?}");
                assert_eq!(got.len(), usize::from(seq % 2 == 0), "frame {seq}");
            }
        }
        // Pose hints are known at once.
        let mut k = join();
        k.push(
            1,
            ts(1),
            Some(origin),
            LocalPose::Known(None),
            vec![cand(1, Vector3::z())],
        );
        assert_eq!(k.drain(1, |_| SlamResult::Pending, false).len(), 1);
    }
}
