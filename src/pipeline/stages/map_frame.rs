//! The camera pose a 3D frame is tracked with while SLAM runs: SLAM's own pose of that frame.
//! The 3D stage detects people at once (camera frame) and holds the frame here until SLAM has
//! made something of it, so the tracker predicts in the map frame and a person standing still
//! stays still while the drone flies. Nothing blocks: a frame SLAM is slow on is tracked with
//! the best pose known once it has waited `MAX_WAIT_FRAMES`.

use crate::pipeline::live::SlamResult;
use crate::pipeline::stages::mtdt3d::pose_of;
use nalgebra::Isometry3;
use std::collections::VecDeque;

/// Frames a detection waits for SLAM's pose of its frame: one second at 30 fps, well above
/// SLAM's bounded input (`pipeline.slam_queue_len`, 8) plus a keyframe's mapping.
pub const MAX_WAIT_FRAMES: u64 = 30;

/// Where the pose a frame was tracked with came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseSource {
    /// SLAM tracked this frame.
    Slam,
    /// SLAM skipped it: between the tracked frames around it, at most `MAX_WAIT_FRAMES`
    /// apart (good enough to place its people on the map).
    Interpolated,
    /// SLAM lost it, or was too slow, or skipped it with a tracked frame on one side only
    /// or far apart: the last or nearest pose known (the drone taken to hold still).
    Held,
}

/// A frame's item, ready to track, with the pose to track it in.
#[derive(Debug)]
pub struct Ready<T> {
    /// The frame.
    pub seq: u64,
    /// What the 3D stage kept of it.
    pub item: T,
    /// T_map_cam to track it in.
    pub pose: Isometry3<f64>,
    /// Where `pose` came from.
    pub source: PoseSource,
}

/// What SLAM says of the frames around one it skipped: the newest tracked pose at or before
/// it and the oldest after it, with their seqs.
pub type Around = (Option<(u64, Isometry3<f64>)>, Option<(u64, Isometry3<f64>)>);

/// Frames waiting for SLAM, oldest first.
#[derive(Debug)]
pub struct MapFrameJoin<T> {
    pending: VecDeque<(u64, T)>,
    /// The last pose a frame was tracked with (identity before SLAM's first: SLAM's map
    /// starts at its first frame's camera).
    last: Isometry3<f64>,
}

impl<T> Default for MapFrameJoin<T> {
    fn default() -> Self {
        Self {
            pending: VecDeque::new(),
            last: Isometry3::identity(),
        }
    }
}

impl<T> MapFrameJoin<T> {
    /// Frames waiting.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// Holds frame `seq`'s item until SLAM's result for it.
    pub fn push(&mut self, seq: u64, item: T) {
        self.pending.push_back((seq, item));
    }

    /// The frames that can be tracked now, oldest first: those SLAM has tracked, lost or gone
    /// past, and (with `flush`, or once `newest` is `MAX_WAIT_FRAMES` ahead) those it has not
    /// reached. `around` interpolates over a frame SLAM skipped.
    pub fn ready(
        &mut self,
        newest: u64,
        slam: impl Fn(u64) -> SlamResult,
        around: impl Fn(u64) -> Around,
        flush: bool,
    ) -> Vec<Ready<T>> {
        let mut out = Vec::new();
        while let Some((seq, _)) = self.pending.front() {
            let seq = *seq;
            let (pose, source) = match slam(seq) {
                SlamResult::Tracked(p) => (pose_of(&p), PoseSource::Slam),
                SlamResult::Lost => (self.last, PoseSource::Held),
                SlamResult::Never => match interpolate(seq, around(seq)) {
                    Some((p, true)) => (p, PoseSource::Interpolated),
                    Some((p, false)) => (p, PoseSource::Held),
                    None => (self.last, PoseSource::Held),
                },
                SlamResult::Pending if flush || newest.saturating_sub(seq) >= MAX_WAIT_FRAMES => {
                    let newest_known = around(seq).0.map(|(_, p)| p);
                    (newest_known.unwrap_or(self.last), PoseSource::Held)
                }
                SlamResult::Pending => break,
            };
            let Some((seq, item)) = self.pending.pop_front() else {
                break;
            };
            self.last = pose;
            out.push(Ready {
                seq,
                item,
                pose,
                source,
            });
        }
        out
    }
}

/// The pose at `seq` between the tracked poses around it (translation linear, rotation
/// slerped by seq), and whether it lies between two at most `MAX_WAIT_FRAMES` apart; the
/// nearer one where only one is known.
fn interpolate(seq: u64, (before, after): Around) -> Option<(Isometry3<f64>, bool)> {
    match (before, after) {
        (Some((a, pa)), Some((b, pb))) if b > a => {
            let t = (seq.saturating_sub(a)) as f64 / (b - a) as f64;
            let close = b - a <= MAX_WAIT_FRAMES;
            Some((pa.lerp_slerp(&pb, t.clamp(0.0, 1.0)), close))
        }
        (Some((_, p)), _) | (None, Some((_, p))) => Some((p, false)),
        (None, None) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::stages::slam_convert::proto_pose;
    use nalgebra::Translation3;

    fn at(x: f64) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::new(x, 0.0, 0.0), Default::default())
    }

    #[test]
    fn a_frame_waits_for_its_slam_pose_and_is_tracked_with_it() {
        let mut j = MapFrameJoin::default();
        j.push(1, "a");
        j.push(2, "b");
        let none = |_: u64| (None, None);
        // SLAM has tracked 1, not 2 yet: only 1 is ready.
        let slam = |s: u64| match s {
            1 => SlamResult::Tracked(proto_pose(&at(1.0))),
            _ => SlamResult::Pending,
        };
        let r = j.ready(2, slam, none, false);
        assert_eq!(r.len(), 1);
        assert_eq!(
            (r[0].seq, r[0].item, r[0].source),
            (1, "a", PoseSource::Slam)
        );
        assert!((r[0].pose.translation.x - 1.0).abs() < 1e-12);
        assert_eq!(j.pending(), 1);
        // Lost: tracked with the last pose used.
        let r = j.ready(3, |_| SlamResult::Lost, none, false);
        assert_eq!((r[0].seq, r[0].source), (2, PoseSource::Held));
        assert!((r[0].pose.translation.x - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_skipped_frame_is_interpolated_and_a_slow_one_waits_only_so_long() {
        let mut j = MapFrameJoin::default();
        j.push(5, ());
        let around = |_: u64| (Some((4, at(4.0))), Some((8, at(8.0))));
        let r = j.ready(9, |_| SlamResult::Never, around, false);
        assert_eq!(r[0].source, PoseSource::Interpolated);
        assert!((r[0].pose.translation.x - 5.0).abs() < 1e-9);
        // Tracked poses far apart, or on one side only: the nearer one, held.
        j.push(6, ());
        let far = |_: u64| {
            (
                Some((4, at(4.0))),
                Some((4 + MAX_WAIT_FRAMES + 1, at(40.0))),
            )
        };
        let r = j.ready(9, |_| SlamResult::Never, far, false);
        assert_eq!(r[0].source, PoseSource::Held);
        j.push(7, ());
        let r = j.ready(
            9,
            |_| SlamResult::Never,
            |_| (Some((4, at(4.0))), None),
            false,
        );
        assert_eq!(r[0].source, PoseSource::Held);
        assert!((r[0].pose.translation.x - 4.0).abs() < 1e-9);
        j.push(10, ());
        assert!(j
            .ready(
                10 + MAX_WAIT_FRAMES - 1,
                |_| SlamResult::Pending,
                around,
                false
            )
            .is_empty());
        let r = j.ready(10 + MAX_WAIT_FRAMES, |_| SlamResult::Pending, around, false);
        assert_eq!(r[0].source, PoseSource::Held);
        // The newest pose SLAM knows before the frame.
        assert!((r[0].pose.translation.x - 4.0).abs() < 1e-9);
        j.push(11, ());
        assert_eq!(j.ready(11, |_| SlamResult::Pending, around, true).len(), 1);
    }
}
