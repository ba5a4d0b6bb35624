//! The newest live results of a session's stages, for the acks, and the SLAM poses by seq that
//! the 3D stage joins its frames with.

use super::stage::LiveResults;
use crate::proto;
use std::collections::VecDeque;
use std::sync::{Mutex, MutexGuard};

/// How many recent SLAM poses are kept for the join by seq: enough for a 3D stage that is a
/// few seconds ahead of or behind SLAM at 30 fps.
pub const POSE_HISTORY: usize = 256;

/// Which parts of [`LiveResults`] a stage produces (the others are left to their owners).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LiveParts {
    /// 2D tracks.
    pub tracks: bool,
    /// 3D people.
    pub people: bool,
    /// Pose, tracking state and keyframe flag.
    pub pose: bool,
}

impl LiveParts {
    /// Produces nothing live.
    pub const NONE: LiveParts = LiveParts {
        tracks: false,
        people: false,
        pose: false,
    };
    /// The 2D stage's part.
    pub const TRACKS: LiveParts = LiveParts {
        tracks: true,
        people: false,
        pose: false,
    };
    /// The 3D stage's part.
    pub const PEOPLE: LiveParts = LiveParts {
        tracks: false,
        people: true,
        pose: false,
    };
    /// The SLAM stage's part.
    pub const POSE: LiveParts = LiveParts {
        tracks: false,
        people: false,
        pose: true,
    };
}

/// The newest results, each with the seq it belongs to (0 = none yet).
#[derive(Debug, Clone, Default)]
pub struct LiveSnapshot {
    /// The results.
    pub live: LiveResults,
    /// Seq of `live.tracks`.
    pub tracks_seq: u64,
    /// Seq of `live.people`.
    pub people_seq: u64,
    /// Seq of `live.pose`, `live.tracking` and `live.keyframe`.
    pub pose_seq: u64,
}

/// A SLAM pose with the seq of its frame.
pub type SeqPose = (u64, proto::Pose);

/// What SLAM made of one frame, for a stage that joins its results with SLAM's by seq.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SlamResult {
    /// Tracked: the camera pose (T_world_cam).
    Tracked(proto::Pose),
    /// Processed, not tracked.
    Lost,
    /// Not processed yet.
    Pending,
    /// Never will be: SLAM went past it (skipped it) or it is older than the history kept.
    Never,
}

#[derive(Debug, Default)]
struct Inner {
    now: LiveSnapshot,
    /// (seq, pose) of the newest SLAM results, oldest first; `None` = tracked but lost.
    poses: VecDeque<(u64, Option<proto::Pose>)>,
    /// The session's SLAM stage was turned off: nothing more will come.
    slam_off: bool,
}

/// Shared by the stage runners (writers) and the store writer (reader, for the acks).
#[derive(Debug, Default)]
pub struct LiveBoard {
    inner: Mutex<Inner>,
}

impl LiveBoard {
    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Takes the `parts` of a stage's results for frame `seq`; an older seq than the one held
    /// (a late result) does not replace a newer one.
    pub fn update(&self, seq: u64, parts: LiveParts, live: &LiveResults) {
        let mut g = self.lock();
        if parts.tracks && seq >= g.now.tracks_seq {
            g.now.live.tracks = live.tracks.clone();
            g.now.tracks_seq = seq;
        }
        if parts.people && seq >= g.now.people_seq {
            g.now.live.people = live.people.clone();
            g.now.people_seq = seq;
        }
        if parts.pose {
            if seq >= g.now.pose_seq {
                g.now.live.pose = live.pose;
                g.now.live.tracking = live.tracking;
                g.now.live.keyframe = live.keyframe;
                g.now.pose_seq = seq;
            }
            g.poses.push_back((seq, live.pose));
            while g.poses.len() > POSE_HISTORY {
                g.poses.pop_front();
            }
        }
    }

    /// The newest results now.
    pub fn snapshot(&self) -> LiveSnapshot {
        self.lock().now.clone()
    }

    /// What SLAM made of frame `seq`: its pose, lost, not there yet, or never (skipped, or
    /// older than the history kept).
    pub fn slam_result(&self, seq: u64) -> SlamResult {
        let g = self.lock();
        match g.poses.iter().rev().find(|(s, _)| *s == seq) {
            Some((_, Some(p))) => SlamResult::Tracked(*p),
            Some((_, None)) => SlamResult::Lost,
            None if g.poses.back().is_some_and(|(newest, _)| *newest > seq) => SlamResult::Never,
            // SLAM is gone: as good as lost (people placed at the drone, the pose held).
            None if g.slam_off => SlamResult::Lost,
            None => SlamResult::Pending,
        }
    }

    /// The tracked SLAM poses around frame `seq`: the newest at or before it and the oldest
    /// after it, with their seqs (what a frame SLAM skipped is interpolated from).
    pub fn tracked_around(&self, seq: u64) -> (Option<SeqPose>, Option<SeqPose>) {
        let g = self.lock();
        let tracked = || g.poses.iter().filter_map(|(s, p)| p.map(|p| (*s, p)));
        (
            tracked().rev().find(|(s, _)| *s <= seq),
            tracked().find(|(s, _)| *s > seq),
        )
    }

    /// The session's SLAM stage was turned off: frames it has not processed count as lost
    /// (what waits for their poses stops waiting).
    pub fn slam_stopped(&self) {
        self.lock().slam_off = true;
    }

    /// The SLAM pose of frame `seq`, when SLAM has processed that frame and tracked it.
    pub fn pose_of(&self, seq: u64) -> Option<proto::Pose> {
        self.lock()
            .poses
            .iter()
            .rev()
            .find(|(s, _)| *s == seq)
            .and_then(|(_, p)| *p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f64) -> proto::Pose {
        proto::Pose {
            tx: x,
            qw: 1.0,
            ..Default::default()
        }
    }

    #[test]
    fn each_part_keeps_its_own_newest_seq() {
        let b = LiveBoard::default();
        let mut l = LiveResults {
            pose: Some(pose(1.0)),
            tracks: vec![proto::Track2D::default()],
            ..Default::default()
        };
        b.update(5, LiveParts::POSE, &l);
        b.update(3, LiveParts::TRACKS, &l);
        // A late pose result (seq 4 < 5) is kept for the join but not shown as newest.
        l.pose = Some(pose(2.0));
        b.update(4, LiveParts::POSE, &l);
        let s = b.snapshot();
        assert_eq!((s.pose_seq, s.tracks_seq, s.people_seq), (5, 3, 0));
        assert_eq!(s.live.pose.map(|p| p.tx), Some(1.0));
        assert_eq!(s.live.tracks.len(), 1);
        assert!(s.live.people.is_empty());
        assert_eq!(b.pose_of(4).map(|p| p.tx), Some(2.0));
        assert_eq!(b.pose_of(5).map(|p| p.tx), Some(1.0));
        assert!(b.pose_of(6).is_none());
    }

    #[test]
    fn slam_results_tell_pending_from_lost_and_skipped() {
        let b = LiveBoard::default();
        assert_eq!(b.slam_result(1), SlamResult::Pending);
        let mut l = LiveResults {
            pose: Some(pose(1.0)),
            ..Default::default()
        };
        b.update(2, LiveParts::POSE, &l);
        l.pose = None;
        b.update(4, LiveParts::POSE, &l);
        assert_eq!(b.slam_result(2), SlamResult::Tracked(pose(1.0)));
        assert_eq!(b.slam_result(4), SlamResult::Lost);
        // SLAM went past 1 and 3 (the newest-wins skip): they never come.
        assert_eq!(b.slam_result(1), SlamResult::Never);
        assert_eq!(b.slam_result(3), SlamResult::Never);
        assert_eq!(b.slam_result(5), SlamResult::Pending);
        // Around the skipped 3: tracked 2 before it; 4 was lost, nothing tracked after.
        assert_eq!(b.tracked_around(3), (Some((2, pose(1.0))), None));
        l.pose = Some(pose(6.0));
        b.update(6, LiveParts::POSE, &l);
        assert_eq!(b.tracked_around(3).1, Some((6, pose(6.0))));
        assert_eq!(b.tracked_around(1), (None, Some((2, pose(1.0)))));
        // A SLAM stage turned off: what it has not processed counts as lost.
        b.slam_stopped();
        assert_eq!(b.slam_result(7), SlamResult::Lost);
        assert_eq!(b.slam_result(2), SlamResult::Tracked(pose(1.0)));
    }

    #[test]
    fn pose_history_is_bounded() {
        let b = LiveBoard::default();
        let mut l = LiveResults::default();
        for seq in 1..=(POSE_HISTORY as u64 + 10) {
            l.pose = Some(pose(seq as f64));
            b.update(seq, LiveParts::POSE, &l);
        }
        assert!(b.pose_of(1).is_none());
        assert!(b.pose_of(POSE_HISTORY as u64 + 10).is_some());
    }
}
