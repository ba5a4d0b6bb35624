//! Autopilot telemetry per MAVLink system id: recent positions and attitudes stamped with the
//! ground station's clock when they arrived, interpolated to a frame's arrival time. Both
//! links are stamped by the same clock on arrival; their different latencies are not corrected.

use chrono::{DateTime, Utc};
use gs_core::GeoFix;
use std::collections::{HashMap, VecDeque};
use std::sync::Mutex;

/// How long and how many samples are kept per system and kind.
#[derive(Debug, Clone)]
pub struct TelemetryConfig {
    /// Samples older than this (relative to the newest) are forgotten, seconds.
    pub keep_s: f64,
    /// At most this many samples per system and kind (a 50 Hz autopilot keeps 20 s).
    pub max_samples: usize,
    /// A frame further than this from every sample gets nothing, seconds (GNSS is 1-10 Hz).
    pub max_gap_s: f64,
}

impl Default for TelemetryConfig {
    fn default() -> Self {
        Self {
            keep_s: 30.0,
            max_samples: 1024,
            max_gap_s: 1.0,
        }
    }
}

/// The vehicle's attitude (MAVLink ATTITUDE: radians, aircraft body frame vs local NED).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attitude {
    /// Roll, radians.
    pub roll: f64,
    /// Pitch, radians.
    pub pitch: f64,
    /// Yaw, radians (0 = north, clockwise).
    pub yaw: f64,
}

/// What is known of one system.
#[derive(Debug, Clone, Default)]
pub struct SystemTelemetry {
    positions: VecDeque<(DateTime<Utc>, GeoFix)>,
    attitudes: VecDeque<(DateTime<Utc>, Attitude)>,
    /// Height above home (GLOBAL_POSITION_INT.relative_alt), metres.
    heights: VecDeque<(DateTime<Utc>, Metres)>,
}

/// A height, metres (interpolated like the other samples).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metres(pub f64);

/// What the listener has heard of one system, for the operators.
#[derive(Debug, Clone, serde::Serialize, utoipa::ToSchema)]
pub struct SystemStatus {
    /// MAVLink system id.
    pub system_id: u8,
    /// Position samples held.
    pub positions: usize,
    /// Attitude samples held.
    pub attitudes: usize,
    /// Arrival of the newest sample of either kind.
    pub last_heard_at: Option<DateTime<Utc>>,
}

/// Telemetry of every system heard, shared by the listener and the sessions.
#[derive(Debug, Default)]
pub struct Telemetry {
    cfg: TelemetryConfig,
    systems: Mutex<HashMap<u8, SystemTelemetry>>,
}

/// Linear interpolation of two values by fraction `t` in [0, 1].
trait Lerp: Copy {
    fn lerp(a: Self, b: Self, t: f64) -> Self;
}

impl Lerp for GeoFix {
    fn lerp(a: Self, b: Self, t: f64) -> Self {
        // Samples are at most `max_gap_s` apart: metres, where the sphere is flat.
        Self {
            lat: a.lat + (b.lat - a.lat) * t,
            lon: wrap_deg(a.lon + wrap_deg(b.lon - a.lon) * t),
            alt: a.alt + (b.alt - a.alt) * t,
        }
    }
}

impl Lerp for Metres {
    fn lerp(a: Self, b: Self, t: f64) -> Self {
        Self(a.0 + (b.0 - a.0) * t)
    }
}

impl Lerp for Attitude {
    fn lerp(a: Self, b: Self, t: f64) -> Self {
        let ang = |x: f64, y: f64| x + wrap_rad(y - x) * t;
        Self {
            roll: ang(a.roll, b.roll),
            pitch: ang(a.pitch, b.pitch),
            yaw: wrap_rad(ang(a.yaw, b.yaw)),
        }
    }
}

fn wrap_deg(d: f64) -> f64 {
    (d + 180.0).rem_euclid(360.0) - 180.0
}

fn wrap_rad(r: f64) -> f64 {
    use std::f64::consts::PI;
    (r + PI).rem_euclid(2.0 * PI) - PI
}

fn seconds(a: DateTime<Utc>, b: DateTime<Utc>) -> f64 {
    (b - a)
        .num_microseconds()
        .map_or(f64::INFINITY, |us| us as f64 * 1e-6)
}

/// The value at `t`: interpolated between the samples around it, or the nearest sample when
/// `t` is outside them by at most `max_gap_s`.
fn sample_at<T: Lerp>(
    s: &VecDeque<(DateTime<Utc>, T)>,
    t: DateTime<Utc>,
    max_gap_s: f64,
) -> Option<T> {
    let after = s.partition_point(|(at, _)| *at <= t);
    let before = after.checked_sub(1).and_then(|i| s.get(i));
    match (before, s.get(after)) {
        (Some((a, va)), Some((b, vb))) => {
            let span = seconds(*a, *b);
            if span > max_gap_s {
                // A hole in the telemetry: only a sample close enough stands.
                let (da, db) = (seconds(*a, t), seconds(t, *b));
                return if da.min(db) > max_gap_s {
                    None
                } else if da <= db {
                    Some(*va)
                } else {
                    Some(*vb)
                };
            }
            let f = if span > 0.0 {
                seconds(*a, t) / span
            } else {
                0.0
            };
            Some(T::lerp(*va, *vb, f.clamp(0.0, 1.0)))
        }
        (Some((a, v)), None) => (seconds(*a, t) <= max_gap_s).then_some(*v),
        (None, Some((b, v))) => (seconds(t, *b) <= max_gap_s).then_some(*v),
        (None, None) => None,
    }
}

impl Telemetry {
    /// Empty telemetry with these limits.
    pub fn new(cfg: TelemetryConfig) -> Self {
        Self {
            cfg,
            systems: Mutex::new(HashMap::new()),
        }
    }

    fn with<R>(&self, f: impl FnOnce(&mut HashMap<u8, SystemTelemetry>) -> R) -> R {
        f(&mut self.systems.lock().unwrap_or_else(|p| p.into_inner()))
    }

    fn push<T>(
        cfg: &TelemetryConfig,
        q: &mut VecDeque<(DateTime<Utc>, T)>,
        at: DateTime<Utc>,
        v: T,
    ) {
        // Arrival order is time order; a clock step back restarts the series.
        if q.back().is_some_and(|(last, _)| *last > at) {
            q.clear();
        }
        q.push_back((at, v));
        while q.len() > cfg.max_samples
            || q.front().is_some_and(|(f, _)| seconds(*f, at) > cfg.keep_s)
        {
            q.pop_front();
        }
    }

    /// Records a position of `system` that arrived at `at`.
    pub fn record_position(&self, system: u8, at: DateTime<Utc>, fix: GeoFix) {
        self.with(|m| {
            Self::push(
                &self.cfg,
                &mut m.entry(system).or_default().positions,
                at,
                fix,
            )
        });
    }

    /// Records an attitude of `system` that arrived at `at`.
    pub fn record_attitude(&self, system: u8, at: DateTime<Utc>, att: Attitude) {
        self.with(|m| {
            Self::push(
                &self.cfg,
                &mut m.entry(system).or_default().attitudes,
                at,
                att,
            )
        });
    }

    /// Records the height above home of `system` that arrived at `at`.
    pub fn record_height(&self, system: u8, at: DateTime<Utc>, m: f64) {
        self.with(|s| {
            Self::push(
                &self.cfg,
                &mut s.entry(system).or_default().heights,
                at,
                Metres(m),
            )
        });
    }

    /// The height above home of `system` at `t`, metres, if telemetry covers it.
    pub fn height_at(&self, system: u8, t: DateTime<Utc>) -> Option<f64> {
        self.with(|m| sample_at(&m.get(&system)?.heights, t, self.cfg.max_gap_s))
            .map(|h| h.0)
    }

    /// The position of `system` at `t`, if telemetry covers it.
    pub fn position_at(&self, system: u8, t: DateTime<Utc>) -> Option<GeoFix> {
        self.with(|m| sample_at(&m.get(&system)?.positions, t, self.cfg.max_gap_s))
    }

    /// The attitude of `system` at `t`, if telemetry covers it.
    pub fn attitude_at(&self, system: u8, t: DateTime<Utc>) -> Option<Attitude> {
        self.with(|m| sample_at(&m.get(&system)?.attitudes, t, self.cfg.max_gap_s))
    }

    /// Every system heard, by id.
    pub fn systems(&self) -> Vec<SystemStatus> {
        let mut v: Vec<SystemStatus> = self.with(|m| {
            m.iter()
                .map(|(id, s)| SystemStatus {
                    system_id: *id,
                    positions: s.positions.len(),
                    attitudes: s.attitudes.len(),
                    last_heard_at: s
                        .positions
                        .back()
                        .map(|p| p.0)
                        .into_iter()
                        .chain(s.attitudes.back().map(|a| a.0))
                        .max(),
                })
                .collect()
        });
        v.sort_by_key(|s| s.system_id);
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(ms: i64) -> DateTime<Utc> {
        DateTime::from_timestamp_millis(1_700_000_000_000 + ms).expect("time")
    }

    fn fix(lat: f64, lon: f64, alt: f64) -> GeoFix {
        GeoFix::new(lat, lon, alt).expect("fix")
    }

    #[test]
    fn positions_are_interpolated_between_and_held_near_the_ends() {
        let tel = Telemetry::default();
        tel.record_position(7, t(0), fix(47.0, 8.0, 500.0));
        tel.record_position(7, t(200), fix(47.0002, 8.0004, 510.0));
        let mid = tel.position_at(7, t(50)).expect("covered");
        assert!((mid.lat - 47.00005).abs() < 1e-9 && (mid.lon - 8.0001).abs() < 1e-9);
        assert!((mid.alt - 502.5).abs() < 1e-9);
        assert_eq!(
            tel.position_at(7, t(900)),
            Some(fix(47.0002, 8.0004, 510.0))
        );
        assert_eq!(tel.position_at(7, t(1300)), None, "stale");
        assert_eq!(
            tel.position_at(7, t(-1100)),
            None,
            "before the first sample"
        );
        assert_eq!(tel.position_at(8, t(50)), None, "another system");
    }

    #[test]
    fn a_hole_in_the_telemetry_is_not_bridged() {
        let tel = Telemetry::default();
        tel.record_position(1, t(0), fix(1.0, 1.0, 0.0));
        tel.record_position(1, t(5000), fix(2.0, 2.0, 0.0));
        assert_eq!(tel.position_at(1, t(2500)), None);
        assert_eq!(tel.position_at(1, t(400)), Some(fix(1.0, 1.0, 0.0)));
        assert_eq!(tel.position_at(1, t(4700)), Some(fix(2.0, 2.0, 0.0)));
    }

    #[test]
    fn angles_and_longitudes_interpolate_the_short_way_round() {
        let tel = Telemetry::default();
        tel.record_attitude(
            1,
            t(0),
            Attitude {
                roll: 0.0,
                pitch: 0.0,
                yaw: 3.1,
            },
        );
        tel.record_attitude(
            1,
            t(100),
            Attitude {
                roll: 0.0,
                pitch: 0.0,
                yaw: -3.1,
            },
        );
        let yaw = tel.attitude_at(1, t(50)).expect("covered").yaw;
        assert!((yaw.abs() - std::f64::consts::PI).abs() < 1e-9, "{yaw}");
        tel.record_position(2, t(0), fix(0.0, 179.9, 0.0));
        tel.record_position(2, t(100), fix(0.0, -179.9, 0.0));
        let lon = tel.position_at(2, t(50)).expect("covered").lon;
        assert!((lon.abs() - 180.0).abs() < 1e-9, "{lon}");
    }

    #[test]
    fn old_samples_are_forgotten() {
        let tel = Telemetry::new(TelemetryConfig {
            max_samples: 3,
            ..TelemetryConfig::default()
        });
        for i in 0..10 {
            tel.record_position(1, t(i * 100), fix(f64::from(i as i32), 0.0, 0.0));
        }
        assert_eq!(tel.systems()[0].positions, 3);
        // The oldest kept sample is at 700 ms: 0 ms is within reach of it, -400 ms is not.
        assert_eq!(tel.position_at(1, t(0)).map(|f| f.lat), Some(7.0));
        assert_eq!(tel.position_at(1, t(-400)), None);
    }
}
