//! Two drones' tracks in one find, compared over time. A drone's error is its GNSS position's,
//! shared by everyone it sees and changing from second to second, so two tracks of one person
//! agree on average once seen together for long enough, while two tracks of people 3 m apart
//! that a start-up offset joined go on disagreeing by those 3 m. (This holds while the drones'
//! long-run GNSS biases differ by less than the distance rule.)

use nalgebra::Vector2;
use std::collections::HashMap;

/// A track: its session and its id there.
pub(crate) type TrackKey = (String, u64);

/// The offsets of two tracks seen at the same moments.
#[derive(Debug, Clone)]
struct Tally {
    sum: Vector2<f64>,
    n: u32,
    first_s: f64,
    last_s: f64,
}

/// Per pair of tracks in one find, how far apart they were seen.
#[derive(Debug, Clone, Default)]
pub(crate) struct Disagreements {
    tallies: HashMap<(TrackKey, TrackKey), Tally>,
}

impl Disagreements {
    /// Records that `a` was seen at `pa` and `b` at `pb` at about `t_s`; returns how far
    /// apart they were on average (metres) and over how long they were compared (seconds).
    pub(crate) fn record(
        &mut self,
        a: &TrackKey,
        pa: Vector2<f64>,
        b: &TrackKey,
        pb: Vector2<f64>,
        t_s: f64,
    ) -> (f64, f64) {
        let (key, d) = if a <= b {
            ((a.clone(), b.clone()), pa - pb)
        } else {
            ((b.clone(), a.clone()), pb - pa)
        };
        let e = self.tallies.entry(key).or_insert(Tally {
            sum: Vector2::zeros(),
            n: 0,
            first_s: t_s,
            last_s: t_s,
        });
        e.sum += d;
        e.n += 1;
        e.first_s = e.first_s.min(t_s);
        e.last_s = e.last_s.max(t_s);
        ((e.sum / f64::from(e.n)).norm(), e.last_s - e.first_s)
    }

    /// Forgets every pair with `track` (it left its find).
    pub(crate) fn forget(&mut self, track: &TrackKey) {
        self.tallies.retain(|(a, b), _| a != track && b != track);
    }

    /// Keeps only the pairs of which a track is still `live` (a pair whose tracks are both
    /// gone is never compared again).
    pub(crate) fn retain_live(&mut self, live: impl Fn(&TrackKey) -> bool) {
        self.tallies.retain(|(a, b), _| live(a) || live(b));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_tracks_are_compared_by_their_mean_offset_over_the_time_seen_together() {
        let (a, b) = (("s1".to_string(), 1), ("s2".to_string(), 7));
        let mut d = Disagreements::default();
        // Offsets that swing +-2 m about 0.5 m, either way round the pair is given.
        let (m, span) = d.record(&a, Vector2::new(2.5, 0.0), &b, Vector2::zeros(), 1.0);
        assert!((m - 2.5).abs() < 1e-9 && span == 0.0);
        let (m, span) = d.record(&b, Vector2::new(1.5, 0.0), &a, Vector2::zeros(), 3.0);
        assert!((m - 0.5).abs() < 1e-9, "{m}");
        assert!((span - 2.0).abs() < 1e-9);
        d.retain_live(|k| *k == a);
        assert!(
            d.record(&a, Vector2::zeros(), &b, Vector2::zeros(), 3.5).1 > 0.0,
            "kept"
        );
        d.forget(&b);
        let (m, span) = d.record(&a, Vector2::new(3.0, 0.0), &b, Vector2::zeros(), 4.0);
        assert!((m - 3.0).abs() < 1e-9 && span == 0.0, "forgotten");
    }
}
