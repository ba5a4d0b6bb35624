//! Where a find was: its filtered position over the last seconds, so a sighting that comes
//! late (a drone whose stream lags: a slow link, a replay) is compared with where the person
//! was when it was taken, not where they have walked to since.

use nalgebra::Vector3;
use std::collections::VecDeque;

/// A find's past positions, oldest first (time in seconds, position).
#[derive(Debug, Clone, Default)]
pub(crate) struct Trail(VecDeque<(f64, Vector3<f64>)>);

impl Trail {
    /// A trail that starts at `at` at `t_s`.
    pub(crate) fn starting(t_s: f64, at: Vector3<f64>) -> Self {
        Self(VecDeque::from([(t_s, at)]))
    }

    /// Keeps the position `at` of `t_s` (the find's newest): positions closer than `step_s`
    /// to the last kept one replace it, and those older than `keep_s` go.
    pub(crate) fn record(&mut self, t_s: f64, at: Vector3<f64>, keep_s: f64, step_s: f64) {
        match self.0.back_mut() {
            Some(last) if t_s - last.0 < step_s => last.1 = at,
            _ => self.0.push_back((t_s, at)),
        }
        while self.0.front().is_some_and(|(t0, _)| t_s - t0 > keep_s) {
            self.0.pop_front();
        }
    }

    /// The kept (time, position) nearest in time to `t_s`; the earlier one on a tie.
    fn closest(&self, t_s: f64) -> Option<&(f64, Vector3<f64>)> {
        let i = self.0.partition_point(|(t, _)| *t < t_s);
        [i.checked_sub(1), Some(i)]
            .into_iter()
            .flatten()
            .filter_map(|k| self.0.get(k))
            .min_by(|a, b| (a.0 - t_s).abs().total_cmp(&(b.0 - t_s).abs()))
    }

    /// The kept position nearest in time to `t_s` (none kept: `None`).
    pub(crate) fn nearest(&self, t_s: f64) -> Option<Vector3<f64>> {
        self.closest(t_s).map(|(_, p)| *p)
    }

    /// The kept position nearest in time to `t_s` if kept within `tol_s` of it.
    pub(crate) fn near(&self, t_s: f64, tol_s: f64) -> Option<Vector3<f64>> {
        self.closest(t_s)
            .filter(|(t, _)| (t - t_s).abs() <= tol_s)
            .map(|(_, p)| *p)
    }

    /// When the newest kept position was taken (none kept: `None`).
    pub(crate) fn newest_s(&self) -> Option<f64> {
        self.0.back().map(|(t, _)| *t)
    }

    /// Takes in `other`'s positions (two finds turned out one person), in time order.
    pub(crate) fn absorb(&mut self, other: Trail) {
        self.0.extend(other.0);
        self.0.make_contiguous().sort_by(|a, b| a.0.total_cmp(&b.0));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trail_gives_the_position_nearest_a_time_within_what_it_keeps() {
        let at = |x: f64| Vector3::new(x, 0.0, 0.0);
        let mut t = Trail::starting(0.0, at(0.0));
        // Every 0.1 s for 2 s, kept every 0.5 s at least, over the last second.
        for i in 1..=20 {
            let s = i as f64 * 0.1;
            t.record(s, at(s), 1.0, 0.5);
        }
        // The last kept point moves with the newest position.
        assert_eq!(t.nearest(2.0), Some(at(2.0)));
        assert_eq!(t.nearest(10.0), Some(at(2.0)));
        // Older than a second is gone: the oldest kept stands for it.
        let oldest = t.nearest(-5.0).expect("kept");
        assert!(oldest.x >= 1.0 - 1e-9, "{oldest}");
        let mut other = Trail::starting(1.7, at(-3.0));
        other.record(1.75, at(-3.1), 1.0, 0.5);
        t.absorb(other);
        assert_eq!(t.nearest(1.72), Some(at(-3.1)));
        assert_eq!(Trail::default().nearest(0.0), None);
        assert_eq!(t.near(1.72, 0.05), Some(at(-3.1)));
        assert_eq!(t.near(1.4, 0.05), None);
        assert_eq!(t.newest_s(), Some(2.0));
    }
}
