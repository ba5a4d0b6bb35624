//! Autopilot telemetry per MAVLink system id: recent positions and attitudes on the ground
//! station's clock (when the autopilot sent them, by its boot clock: see `autopilot_clock`),
//! interpolated to a frame's arrival time, and carried ahead with the autopilot's velocity
//! past the newest position. The frame link's own latency is not corrected.

use super::autopilot_clock::{AutopilotClock, ClockConfig};
use chrono::{DateTime, Utc};
use gs_core::GeoFix;
use nalgebra::Vector3;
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
    /// How each autopilot's boot clock is put on the station's.
    pub clock: ClockConfig,
}

impl Default for TelemetryConfig {
    fn default() -> Self {
        Self {
            keep_s: 30.0,
            max_samples: 1024,
            max_gap_s: 1.0,
            clock: ClockConfig::default(),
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

/// A position and, when the autopilot sent it, its velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moving {
    /// Where.
    pub fix: GeoFix,
    /// North, east, down, metres a second (GLOBAL_POSITION_INT's vx, vy, vz).
    pub vel_ned: Option<Vector3<f64>>,
}

/// A gimbal's attitude (GIMBAL_DEVICE_ATTITUDE_STATUS): roll and pitch against the horizon,
/// yaw against north or against the vehicle's heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gimbal {
    /// The camera's roll, pitch and yaw, radians.
    pub att: Attitude,
    /// Yaw is against north (earth frame), else against the vehicle's heading.
    pub yaw_in_earth: bool,
}

/// What is known of one system.
#[derive(Debug, Clone, Default)]
pub struct SystemTelemetry {
    clock: AutopilotClock,
    positions: VecDeque<(DateTime<Utc>, Moving)>,
    gimbals: VecDeque<(DateTime<Utc>, Gimbal)>,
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
    /// When the newest sample of either kind was sent (station clock).
    pub last_heard_at: Option<DateTime<Utc>>,
}

/// Telemetry of every system heard, shared by the listener and the sessions.
#[derive(Debug, Default)]
pub struct Telemetry {
    cfg: TelemetryConfig,
    systems: Mutex<HashMap<u8, SystemTelemetry>>,
}

/// Linear interpolation of two values by fraction `t` in [0, 1], and the value `dt` seconds
/// after the newest sample (held, unless the sample knows how it moves).
trait Lerp: Copy {
    fn lerp(a: Self, b: Self, t: f64) -> Self;
    fn ahead(v: Self, _dt: f64) -> Self {
        v
    }
}

impl Lerp for Moving {
    fn lerp(a: Self, b: Self, t: f64) -> Self {
        Self {
            fix: GeoFix::lerp(a.fix, b.fix, t),
            vel_ned: match (a.vel_ned, b.vel_ned) {
                (Some(va), Some(vb)) => Some(va + (vb - va) * t),
                _ => None,
            },
        }
    }

    fn ahead(v: Self, dt: f64) -> Self {
        // A 4 Hz position held for its 250 ms is 2.5 m behind a drone at 10 m/s.
        let Some(vel) = v.vel_ned else { return v };
        let enu = Vector3::new(vel.y, vel.x, -vel.z) * dt;
        let fix = gs_geo::EnuFrame::new(v.fix).to_geo(&enu).unwrap_or(v.fix);
        Self { fix, ..v }
    }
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

impl Lerp for Gimbal {
    fn lerp(a: Self, b: Self, t: f64) -> Self {
        if a.yaw_in_earth != b.yaw_in_earth {
            // The gimbal changed its yaw mode: no meaningful blend, the nearer one stands.
            return if t < 0.5 { a } else { b };
        }
        Self {
            att: Attitude::lerp(a.att, b.att, t),
            ..a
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
        (Some((a, v)), None) => {
            let dt = seconds(*a, t);
            (dt <= max_gap_s).then(|| T::ahead(*v, dt))
        }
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
        // A sample stamped before the newest ones: those were stamped late (the clock's
        // estimate improved since) or the station's clock stepped back; either way they go.
        while q.back().is_some_and(|(last, _)| *last >= at) {
            q.pop_back();
        }
        q.push_back((at, v));
        while q.len() > cfg.max_samples
            || q.front().is_some_and(|(f, _)| seconds(*f, at) > cfg.keep_s)
        {
            q.pop_front();
        }
    }

    /// When a message of `system` stamped `boot_ms` by its autopilot and arrived at
    /// `arrival` was sent, on the station's clock: the time to record its samples at.
    pub fn stamp(&self, system: u8, arrival: DateTime<Utc>, boot_ms: u32) -> DateTime<Utc> {
        self.with(|m| {
            m.entry(system)
                .or_default()
                .clock
                .stamp(&self.cfg.clock, arrival, boot_ms)
        })
    }

    /// Records a position of `system` at `at`, with its velocity when known.
    pub fn record_position(
        &self,
        system: u8,
        at: DateTime<Utc>,
        fix: GeoFix,
        vel_ned: Option<Vector3<f64>>,
    ) {
        self.with(|m| {
            Self::push(
                &self.cfg,
                &mut m.entry(system).or_default().positions,
                at,
                Moving { fix, vel_ned },
            )
        });
    }

    /// Records an attitude of `system` at `at`.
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

    /// Records the height above home of `system` at `at`.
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

    /// Records the gimbal attitude of `system` at `at`.
    pub fn record_gimbal(&self, system: u8, at: DateTime<Utc>, g: Gimbal) {
        self.with(|m| Self::push(&self.cfg, &mut m.entry(system).or_default().gimbals, at, g));
    }

    /// The camera's attitude on `system` at `t`: its gimbal's when the gimbal reports (a yaw
    /// against the vehicle is added to the vehicle's heading), else `fixed_pitch_deg` along
    /// the vehicle's heading (a stabilised gimbal that does not report), else none.
    pub fn camera_attitude_at(
        &self,
        system: u8,
        t: DateTime<Utc>,
        fixed_pitch_deg: Option<f64>,
    ) -> Option<gs_core::CameraAttitude> {
        let (yaw, pitch_deg, roll_deg) = match self.gimbal_at(system, t) {
            Some(g) => {
                let yaw = if g.yaw_in_earth {
                    g.att.yaw
                } else {
                    self.attitude_at(system, t)?.yaw + g.att.yaw
                };
                (yaw, g.att.pitch.to_degrees(), g.att.roll.to_degrees())
            }
            None => (self.attitude_at(system, t)?.yaw, fixed_pitch_deg?, 0.0),
        };
        let yaw_deg = yaw.to_degrees().rem_euclid(360.0);
        gs_core::CameraAttitude::new(yaw_deg, pitch_deg, roll_deg).ok()
    }

    /// The gimbal attitude of `system` at `t`, if its gimbal reports.
    pub fn gimbal_at(&self, system: u8, t: DateTime<Utc>) -> Option<Gimbal> {
        self.with(|m| sample_at(&m.get(&system)?.gimbals, t, self.cfg.max_gap_s))
    }

    /// The height above home of `system` at `t`, metres, if telemetry covers it.
    pub fn height_at(&self, system: u8, t: DateTime<Utc>) -> Option<f64> {
        self.with(|m| sample_at(&m.get(&system)?.heights, t, self.cfg.max_gap_s))
            .map(|h| h.0)
    }

    /// The position of `system` at `t`, if telemetry covers it.
    pub fn position_at(&self, system: u8, t: DateTime<Utc>) -> Option<GeoFix> {
        self.with(|m| sample_at(&m.get(&system)?.positions, t, self.cfg.max_gap_s))
            .map(|p| p.fix)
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
        tel.record_position(7, t(0), fix(47.0, 8.0, 500.0), None);
        tel.record_position(7, t(200), fix(47.0002, 8.0004, 510.0), None);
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
    fn past_the_newest_position_the_drone_flies_on_with_its_velocity() {
        let tel = Telemetry::default();
        let v = Some(Vector3::new(10.0, -5.0, 1.0));
        tel.record_position(3, t(0), fix(47.0, 8.0, 500.0), v);
        let p = tel.position_at(3, t(250)).expect("covered");
        let enu = gs_geo::EnuFrame::new(fix(47.0, 8.0, 500.0)).to_enu(&p);
        assert!(
            (enu - Vector3::new(-1.25, 2.5, -0.25)).norm() < 1e-3,
            "{enu}"
        );
        assert_eq!(tel.position_at(3, t(1100)), None, "stale");
        // Without a velocity the position is held.
        tel.record_position(4, t(0), fix(47.0, 8.0, 500.0), None);
        assert_eq!(tel.position_at(4, t(250)), Some(fix(47.0, 8.0, 500.0)));
    }

    #[test]
    fn samples_stamped_late_give_way_to_an_earlier_one() {
        let tel = Telemetry::default();
        tel.record_height(5, t(0), 10.0);
        tel.record_height(5, t(300), 13.0);
        // Stamped 300 ms late before the clock knew better: the next sample, sent at 100 ms.
        tel.record_height(5, t(100), 11.0);
        tel.record_height(5, t(200), 12.0);
        assert_eq!(tel.height_at(5, t(150)), Some(11.5));
        assert_eq!(tel.height_at(5, t(250)), Some(12.0));
    }

    #[test]
    fn a_hole_in_the_telemetry_is_not_bridged() {
        let tel = Telemetry::default();
        tel.record_position(1, t(0), fix(1.0, 1.0, 0.0), None);
        tel.record_position(1, t(5000), fix(2.0, 2.0, 0.0), None);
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
        tel.record_position(2, t(0), fix(0.0, 179.9, 0.0), None);
        tel.record_position(2, t(100), fix(0.0, -179.9, 0.0), None);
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
            tel.record_position(1, t(i * 100), fix(f64::from(i as i32), 0.0, 0.0), None);
        }
        assert_eq!(tel.systems()[0].positions, 3);
        // The oldest kept sample is at 700 ms: 0 ms is within reach of it, -400 ms is not.
        assert_eq!(tel.position_at(1, t(0)).map(|f| f.lat), Some(7.0));
        assert_eq!(tel.position_at(1, t(-400)), None);
    }
}
