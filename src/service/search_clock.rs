//! The search map's clock: a sighting is dated by its frame's own timestamp, mapped onto the
//! server's clock where the session's first sighting came. The merging's time rules (the
//! hold of a new track, walking speed, tracks seen at once) then act on the flight's time,
//! whether the flight streams live or is replayed faster than it was flown, and not on when
//! the server happened to get to each frame. A drone clock that jumps or lies beyond the
//! bounds below is anchored afresh where it is.

use std::collections::HashMap;

/// A sighting is dated at most this long before the server's time (seconds): a drone's
/// timestamps are not trusted beyond the search window.
pub const MAX_BEHIND_S: f64 = 60.0;
/// A session's time may run at most this far ahead of the server's (seconds): a replayed
/// flight runs ahead by the flight time it has gained (ten minutes of flight).
pub const MAX_AHEAD_S: f64 = 600.0;

/// Per session, where its drone's clock meets the server's.
#[derive(Debug, Default)]
pub struct SearchClock {
    /// Per session: the drone's time and the server's at its anchor, seconds.
    anchors: HashMap<String, (f64, f64)>,
    /// Per session: the newest time handed out and the server's time then, seconds.
    newest: HashMap<String, (f64, f64)>,
}

impl SearchClock {
    /// When a sighting of `session` was taken, on the server's clock: `taken_s` is its frame's
    /// timestamp (the drone's clock, if sent), `now_s` the server's time, `age_s` how late it
    /// was placed (used when the frame's time is not known).
    pub fn date(&mut self, session: &str, taken_s: Option<f64>, now_s: f64, age_s: f64) -> f64 {
        let late = if age_s.is_finite() {
            age_s.clamp(0.0, MAX_BEHIND_S)
        } else {
            0.0
        };
        let fallback = now_s - late;
        let t = match taken_s.filter(|t| t.is_finite()) {
            None => fallback,
            Some(taken) => {
                let anchor = self
                    .anchors
                    .entry(session.to_string())
                    .or_insert((taken, fallback));
                let t = anchor.1 + (taken - anchor.0);
                if t < now_s - MAX_BEHIND_S || t > now_s + MAX_AHEAD_S {
                    *anchor = (taken, fallback);
                    fallback
                } else {
                    t
                }
            }
        };
        let newest = self.newest.entry(session.to_string()).or_insert((t, now_s));
        if t >= newest.0 {
            *newest = (t, now_s);
        }
        t
    }

    /// `session`'s present at server time `now_s`: its newest sighting's time and what has
    /// passed on the server since (a replay runs ahead of the server, two drones' streams
    /// apart); the server's time for a session not seen.
    pub fn present(&self, session: &str, now_s: f64) -> f64 {
        match self.newest.get(session) {
            Some((t, at)) => t + (now_s - at),
            None => now_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_replayed_flight_keeps_its_own_time_and_a_lying_clock_is_bounded() {
        let mut c = SearchClock::default();
        // Two drones replayed ten times faster than flown: their sightings 1 s of flight
        // apart arrive 0.1 s apart, and are dated 1 s apart from where each started.
        let server = 1000.0;
        assert_eq!(c.date("a", Some(50.0), server, 0.0), 1000.0);
        assert_eq!(c.date("b", Some(7.0), server + 0.05, 0.0), 1000.05);
        let a1 = c.date("a", Some(51.0), server + 0.1, 0.0);
        assert!((a1 - 1001.0).abs() < 1e-9, "{a1}");
        let b1 = c.date("b", Some(8.0), server + 0.15, 0.0);
        assert!((b1 - 1001.05).abs() < 1e-9, "{b1}");
        // Each session's present runs ahead with its newest sighting, and on from there.
        assert!((c.present("b", server + 0.15) - 1001.05).abs() < 1e-9);
        assert!((c.present("a", server + 1.15) - 1002.05).abs() < 1e-9);
        // A session not seen is on the server's time.
        assert_eq!(c.present("z", 5.0), 5.0);
        // A frame time that does not parse as time, or none: the receive time less the age.
        assert_eq!(c.date("a", Some(f64::NAN), 2000.0, 0.5), 1999.5);
        assert_eq!(c.date("c", None, 2000.0, f64::INFINITY), 2000.0);
        // A drone clock jumping a day ahead is anchored afresh, not believed.
        let jumped = c.date("b", Some(8.0 + 86_400.0), 2000.0, 0.0);
        assert_eq!(jumped, 2000.0);
        let next = c.date("b", Some(8.0 + 86_401.0), 2000.1, 0.0);
        assert!((next - 2001.0).abs() < 1e-9, "{next}");
        // Nor can one date a sighting more than a minute back.
        let back = c.date("a", Some(-10_000.0), 2000.2, 120.0);
        assert_eq!(back, 2000.2 - MAX_BEHIND_S);
    }
}
