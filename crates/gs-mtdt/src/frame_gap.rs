//! How many frames of a stream went by between two frames a stage processed, so a tracker
//! can run on the stream's clock when the stage skips frames under load.

/// The most frames one gap counts: a pause longer than this ends every track anyway.
pub const MAX_GAP_FRAMES: u32 = 100_000;

/// One processed frame's place in its stream: sequence number and capture time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StreamPoint {
    /// The drone's sequence number.
    pub seq: u64,
    /// Capture time, nanoseconds (any epoch; only differences count).
    pub timestamp_ns: i64,
}

/// Frames of the stream between `prev` and `cur` that no one processed (0 when adjacent).
///
/// Capture times at `frame_rate` decide when they rise (the physical clock: a drone may number
/// frames it never sent, or send fewer than it declared); otherwise, e.g. clients that send
/// no timestamps, the sequence numbers. A gap of less than half a frame counts as adjacent.
pub fn frames_skipped(prev: StreamPoint, cur: StreamPoint, frame_rate: f64) -> u32 {
    let dt_s = cur.timestamp_ns.saturating_sub(prev.timestamp_ns) as f64 * 1e-9;
    let frames = if dt_s > 0.0 && frame_rate.is_finite() && frame_rate > 0.0 {
        (dt_s * frame_rate).round()
    } else {
        cur.seq.saturating_sub(prev.seq) as f64
    };
    (frames - 1.0).clamp(0.0, f64::from(MAX_GAP_FRAMES)) as u32
}

/// A stage's place in its drone's stream: how many frames went by before each one it takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamClock {
    /// The declared frame rate (0 or non-finite: not declared).
    frame_rate: f64,
    last: Option<StreamPoint>,
}

impl StreamClock {
    /// A clock for a stream declared at `frame_rate` frames a second.
    pub fn new(frame_rate: f64) -> Self {
        Self {
            frame_rate,
            last: None,
        }
    }

    /// Frames skipped between the last frame taken and `here` (0 for the first), which is
    /// taken now.
    pub fn take(&mut self, here: StreamPoint) -> u32 {
        self.last
            .replace(here)
            .map_or(0, |prev| frames_skipped(prev, here, self.frame_rate))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(seq: u64, ms: f64) -> StreamPoint {
        StreamPoint {
            seq,
            timestamp_ns: (ms * 1e6) as i64,
        }
    }

    #[test]
    fn adjacent_frames_skip_none_even_with_jitter() {
        assert_eq!(frames_skipped(at(1, 0.0), at(2, 33.3), 30.0), 0);
        assert_eq!(frames_skipped(at(1, 0.0), at(2, 45.0), 30.0), 0);
        assert_eq!(frames_skipped(at(1, 0.0), at(2, 22.0), 30.0), 0);
    }

    #[test]
    fn capture_times_count_the_frames_between() {
        assert_eq!(frames_skipped(at(1, 0.0), at(4, 100.0), 30.0), 2);
        // A drone that declared 30 fps but sends every third frame numbered one by one.
        assert_eq!(frames_skipped(at(1, 0.0), at(2, 100.0), 30.0), 2);
    }

    #[test]
    fn without_rising_timestamps_the_sequence_numbers_count() {
        let (a, b) = (at(7, 0.0), at(10, 0.0));
        assert_eq!(frames_skipped(a, b, 30.0), 2);
        assert_eq!(frames_skipped(at(7, 50.0), at(10, 10.0), 30.0), 2);
        assert_eq!(frames_skipped(at(1, 0.0), at(3, 66.7), f64::NAN), 1);
    }

    #[test]
    fn a_clock_counts_from_the_frame_it_took_last() {
        let mut c = StreamClock::new(30.0);
        assert_eq!(c.take(at(5, 0.0)), 0);
        assert_eq!(c.take(at(6, 33.3)), 0);
        assert_eq!(c.take(at(9, 133.3)), 2);
    }

    #[test]
    fn huge_or_backward_gaps_are_bounded() {
        let far = StreamPoint {
            seq: u64::MAX,
            timestamp_ns: i64::MAX,
        };
        let start = StreamPoint {
            seq: 0,
            timestamp_ns: i64::MIN,
        };
        assert_eq!(frames_skipped(start, far, 30.0), MAX_GAP_FRAMES);
        assert_eq!(frames_skipped(at(9, 0.0), at(3, 0.0), 30.0), 0);
    }
}
