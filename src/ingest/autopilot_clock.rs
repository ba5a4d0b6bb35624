//! An autopilot's boot clock (MAVLink `time_boot_ms`) on the ground station's clock. A
//! sample's arrival time carries the link's and the scheduler's jitter (a radio delivers in
//! bursts; a busy station reads its socket late); the autopilot's own timestamp does not.
//! The offset between the two clocks is the smallest `arrival - boot` seen in a sliding
//! window: the least-delayed message bounds the link delay best, and the window follows the
//! slow drift of two crystals.

use chrono::{DateTime, TimeDelta, Utc};
use std::collections::VecDeque;

/// How the clock is estimated.
#[derive(Debug, Clone)]
pub struct ClockConfig {
    /// The offset is the least one seen over this long, seconds (crystals drift ~50 ppm: a
    /// few milliseconds a minute).
    pub window_s: f64,
    /// A sample stamped further than this before its arrival means the estimate is broken
    /// (a reboot the boot time did not show, a stuck clock): start again from it, seconds.
    pub max_lag_s: f64,
    /// The boot time going back by more than this is a reboot (UDP may reorder a little),
    /// milliseconds.
    pub reboot_ms: u32,
    /// At most this many offsets are kept (the UDP port is open to anyone: a flood of
    /// messages with rising offsets must not grow memory); the oldest go first.
    pub max_offsets: usize,
}

impl Default for ClockConfig {
    fn default() -> Self {
        Self {
            window_s: 60.0,
            max_lag_s: 2.0,
            reboot_ms: 1000,
            max_offsets: 4096,
        }
    }
}

/// One autopilot's clock.
#[derive(Debug, Clone, Default)]
pub struct AutopilotClock {
    /// (arrival, arrival - boot in microseconds), offsets increasing front to back: the
    /// front is the window's least (a monotonic queue).
    offsets: VecDeque<(DateTime<Utc>, i64)>,
    last_boot_ms: Option<u32>,
}

impl AutopilotClock {
    /// When a message with `boot_ms` that arrived at `arrival` was sent, on the station's
    /// clock: never after its arrival. A zero boot time (an autopilot that does not fill it)
    /// is stamped on arrival.
    pub fn stamp(
        &mut self,
        cfg: &ClockConfig,
        arrival: DateTime<Utc>,
        boot_ms: u32,
    ) -> DateTime<Utc> {
        if boot_ms == 0 {
            return arrival;
        }
        if self
            .last_boot_ms
            .is_some_and(|last| boot_ms.saturating_add(cfg.reboot_ms) < last)
        {
            self.offsets.clear();
        }
        self.last_boot_ms = Some(boot_ms);
        let boot_us = i64::from(boot_ms) * 1000;
        let offset = arrival.timestamp_micros() - boot_us;
        while self.offsets.back().is_some_and(|(_, o)| *o >= offset) {
            self.offsets.pop_back();
        }
        self.offsets.push_back((arrival, offset));
        let window = TimeDelta::microseconds((cfg.window_s * 1e6) as i64);
        while self.offsets.len() > cfg.max_offsets
            || self
                .offsets
                .front()
                .is_some_and(|(at, _)| arrival - *at > window)
        {
            self.offsets.pop_front();
        }
        let least = self.offsets.front().map_or(offset, |(_, o)| *o);
        let lag_us = offset - least;
        if lag_us as f64 * 1e-6 > cfg.max_lag_s {
            self.offsets.clear();
            self.offsets.push_back((arrival, offset));
            return arrival;
        }
        arrival - TimeDelta::microseconds(lag_us)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(ms: i64) -> DateTime<Utc> {
        DateTime::from_timestamp_millis(1_700_000_000_000 + ms).expect("time")
    }

    #[test]
    fn late_arrivals_are_stamped_when_they_were_sent() {
        let cfg = ClockConfig::default();
        let mut c = AutopilotClock::default();
        // Sent every 50 ms from boot time 10 s; the link takes 5 ms, some take 300 ms more.
        for i in 0..40_i64 {
            let sent = i * 50;
            let delay = if i % 7 == 3 { 305 } else { 5 };
            let boot = 10_000 + sent as u32;
            let at = c.stamp(&cfg, t(sent + delay), boot);
            assert_eq!(at, t(sent + 5), "sample {i}");
        }
    }

    #[test]
    fn a_reboot_or_a_broken_clock_starts_again_from_the_arrival() {
        let cfg = ClockConfig::default();
        let mut c = AutopilotClock::default();
        assert_eq!(c.stamp(&cfg, t(0), 50_000), t(0));
        assert_eq!(c.stamp(&cfg, t(100), 50_100), t(100));
        // Rebooted: boot time back to 2 s.
        assert_eq!(c.stamp(&cfg, t(200), 2_000), t(200));
        assert_eq!(c.stamp(&cfg, t(350), 2_100), t(300));
        // A clock stuck at one value: arrivals run away from it, the estimate restarts.
        assert_eq!(c.stamp(&cfg, t(3_000), 2_100), t(3_000));
        assert_eq!(c.stamp(&cfg, t(3_050), 0), t(3_050), "no boot time");
    }

    #[test]
    fn a_flood_of_rising_offsets_keeps_memory_bounded() {
        let cfg = ClockConfig::default();
        let mut c = AutopilotClock::default();
        // Same boot time, arrivals 1 us apart: every offset rises, none is dropped by the
        // window or the lag bound.
        let t0 = t(0);
        for i in 0..(cfg.max_offsets as i64 * 3) {
            c.stamp(&cfg, t0 + TimeDelta::microseconds(i), 5_000);
        }
        assert!(c.offsets.len() <= cfg.max_offsets, "{}", c.offsets.len());
    }

    #[test]
    fn the_offset_follows_a_drifting_clock() {
        let cfg = ClockConfig {
            window_s: 10.0,
            ..ClockConfig::default()
        };
        let mut c = AutopilotClock::default();
        // The autopilot's clock runs 1 % slow: sent at station time s, it says 0.99 s.
        let mut last = t(0);
        for i in 1..=300_i64 {
            let sent = i * 100;
            last = c.stamp(&cfg, t(sent + 5), (sent * 99 / 100) as u32 + 1);
        }
        // Without the window the first offset would hold: 300 ms early after 30 s.
        assert!((t(30_005) - last).num_milliseconds() <= 101, "{last}");
    }
}
