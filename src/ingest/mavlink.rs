//! MAVLink telemetry over UDP (`serve --mavlink-udp ADDR`): GLOBAL_POSITION_INT, ATTITUDE and
//! GIMBAL_DEVICE_ATTITUDE_STATUS from PX4 or ArduPilot and their gimbals (MAVLink 1 or 2,
//! common dialect), recorded per system id at the
//! time the autopilot's `time_boot_ms` says they were sent (on the station's clock).
//! A session opened with `mavlink_system_id` takes its frames' positions, heights above home
//! and camera attitudes (the gimbal's, or `camera_pitch_deg` along the heading) from here when
//! the frames carry none.

use super::telemetry::{Attitude, Gimbal, Telemetry};
use chrono::Utc;
use gs_core::GeoFix;
use mavlink::common::{GimbalDeviceFlags, MavMessage};
use mavlink::peek_reader::PeekReader;
use std::net::SocketAddr;
use std::sync::Arc;
use tokio::net::UdpSocket;

/// The largest UDP datagram.
const MAX_DATAGRAM: usize = 65_535;
/// MAVLink's degE7 scale of latitude and longitude.
const DEG_E7: f64 = 1e7;
/// MAVLink's millimetre scale of altitude.
const MM: f64 = 1e3;
/// MAVLink's centimetre-a-second scale of velocity.
const CM_S: f64 = 1e2;
/// A gimbal quaternion further than this from unit length is no attitude (f32 rounding is
/// far smaller).
const QUATERNION_NORM_SLACK: f64 = 0.05;

/// What one datagram gave.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Parsed {
    /// Positions recorded.
    pub positions: usize,
    /// Attitudes recorded.
    pub attitudes: usize,
    /// Gimbal attitudes recorded.
    pub gimbals: usize,
    /// Messages of other kinds, or positions without a fix.
    pub ignored: usize,
}

/// Reads every MAVLink message of one datagram into `tel`; bytes that are not MAVLink end
/// the datagram (a UDP datagram holds whole messages).
pub fn record_datagram(tel: &Telemetry, data: &[u8]) -> Parsed {
    let arrival = Utc::now();
    let mut reader = PeekReader::new(data);
    let mut out = Parsed::default();
    while let Ok((header, msg)) = mavlink::read_any_msg::<MavMessage, _>(&mut reader) {
        let sys = header.system_id;
        match msg {
            MavMessage::GLOBAL_POSITION_INT(p) => {
                // Altitude is above mean sea level (MAVLink's `alt`), not the ellipsoid: the
                // two differ by the geoid height (tens of metres); the map uses the horizontal.
                match GeoFix::new(
                    f64::from(p.lat) / DEG_E7,
                    f64::from(p.lon) / DEG_E7,
                    f64::from(p.alt) / MM,
                ) {
                    // Autopilots send 0, 0 before their first fix.
                    Ok(fix) if p.lat != 0 || p.lon != 0 => {
                        let at = tel.stamp(sys, arrival, p.time_boot_ms);
                        let vel = nalgebra::Vector3::new(
                            f64::from(p.vx) / CM_S,
                            f64::from(p.vy) / CM_S,
                            f64::from(p.vz) / CM_S,
                        );
                        tel.record_position(sys, at, fix, Some(vel));
                        // Above home: the height above ground where the ground is flat.
                        tel.record_height(sys, at, f64::from(p.relative_alt) / MM);
                        out.positions += 1;
                    }
                    _ => out.ignored += 1,
                }
            }
            MavMessage::ATTITUDE(a) => {
                let att = Attitude {
                    roll: f64::from(a.roll),
                    pitch: f64::from(a.pitch),
                    yaw: f64::from(a.yaw),
                };
                if att.roll.is_finite() && att.pitch.is_finite() && att.yaw.is_finite() {
                    let at = tel.stamp(sys, arrival, a.time_boot_ms);
                    tel.record_attitude(sys, at, att);
                    out.attitudes += 1;
                } else {
                    out.ignored += 1;
                }
            }
            MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(g) => match gimbal_attitude(g.q, g.flags) {
                Some(gimbal) => {
                    let at = tel.stamp(sys, arrival, g.time_boot_ms);
                    tel.record_gimbal(sys, at, gimbal);
                    out.gimbals += 1;
                }
                None => out.ignored += 1,
            },
            _ => out.ignored += 1,
        }
    }
    out
}

/// The gimbal's attitude from GIMBAL_DEVICE_ATTITUDE_STATUS's quaternion (w, x, y, z: from
/// the earth or vehicle frame, north/forward-east-down, to the camera's forward-right-down)
/// and its flags: which frame the yaw is in. None when the quaternion is not one (some
/// gimbals send NaN when they do not know).
fn gimbal_attitude(q: [f32; 4], flags: GimbalDeviceFlags) -> Option<Gimbal> {
    let q = nalgebra::Quaternion::new(
        f64::from(q[0]),
        f64::from(q[1]),
        f64::from(q[2]),
        f64::from(q[3]),
    );
    let n = q.norm();
    if !n.is_finite() || (n - 1.0).abs() > QUATERNION_NORM_SLACK {
        return None;
    }
    let (roll, pitch, yaw) = nalgebra::UnitQuaternion::from_quaternion(q).euler_angles();
    // The newer flags say the frame; without them, yaw lock means earth (MAVLink's rule).
    let yaw_in_earth = flags.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME)
        || (!flags.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME)
            && flags.contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_LOCK));
    Some(Gimbal {
        att: Attitude { roll, pitch, yaw },
        yaw_in_earth,
    })
}

/// A bound listener.
pub struct MavlinkListener {
    socket: UdpSocket,
    tel: Arc<Telemetry>,
}

impl MavlinkListener {
    /// Binds the UDP socket.
    pub async fn bind(addr: &str, tel: Arc<Telemetry>) -> std::io::Result<Self> {
        let socket = UdpSocket::bind(addr).await?;
        Ok(Self { socket, tel })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Records datagrams until `stop` fires.
    pub async fn run(self, mut stop: tokio::sync::watch::Receiver<bool>) {
        let mut buf = vec![0u8; MAX_DATAGRAM];
        loop {
            tokio::select! {
                _ = stop.changed() => return,
                r = self.socket.recv_from(&mut buf) => match r {
                    Ok((n, from)) => {
                        let got = record_datagram(&self.tel, &buf[..n]);
                        tracing::trace!(%from, ?got, "mavlink datagram");
                    }
                    Err(e) => tracing::warn!(error = %e, "mavlink socket"),
                },
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::common::{ATTITUDE_DATA, GIMBAL_DEVICE_ATTITUDE_STATUS_DATA};
    use mavlink::{MavHeader, MavlinkVersion};

    fn datagram(sys: u8, msgs: &[MavMessage]) -> Vec<u8> {
        let mut buf = Vec::new();
        for (i, m) in msgs.iter().enumerate() {
            let h = MavHeader {
                system_id: sys,
                component_id: 154,
                sequence: i as u8,
            };
            mavlink::write_versioned_msg(&mut buf, MavlinkVersion::V2, h, m).expect("write");
        }
        buf
    }

    /// Yaw `yaw` after pitch `pitch` (radians), written out: (cy cp, -sy sp, cy sp, sy cp).
    fn q_pitch_yaw(pitch: f64, yaw: f64) -> [f32; 4] {
        let (cp, sp, cy, sy) = (
            (pitch / 2.0).cos(),
            (pitch / 2.0).sin(),
            (yaw / 2.0).cos(),
            (yaw / 2.0).sin(),
        );
        [cy * cp, -sy * sp, cy * sp, sy * cp].map(|v| v as f32)
    }

    fn gimbal(q: [f32; 4], flags: GimbalDeviceFlags) -> MavMessage {
        MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(GIMBAL_DEVICE_ATTITUDE_STATUS_DATA {
            time_boot_ms: 5_000,
            q,
            flags,
            ..Default::default()
        })
    }

    fn heading(yaw_deg: f32) -> MavMessage {
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: 5_000,
            yaw: yaw_deg.to_radians(),
            ..Default::default()
        })
    }

    #[test]
    fn a_gimbal_reporting_against_the_vehicle_adds_to_its_heading() {
        let tel = Telemetry::default();
        let q = q_pitch_yaw((-45f64).to_radians(), 20f64.to_radians());
        let flags = GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME;
        let got = record_datagram(&tel, &datagram(9, &[gimbal(q, flags), heading(10.0)]));
        assert_eq!((got.gimbals, got.attitudes), (1, 1), "{got:?}");
        let att = tel
            .camera_attitude_at(9, Utc::now(), Some(-80.0))
            .expect("attitude");
        assert!((att.yaw_deg - 30.0).abs() < 1e-3, "{att:?}");
        assert!(
            (att.pitch_deg + 45.0).abs() < 1e-3 && att.roll_deg.abs() < 1e-3,
            "{att:?}"
        );
    }

    #[test]
    fn a_yaw_locked_gimbal_reports_against_north_and_a_nan_one_is_ignored() {
        let tel = Telemetry::default();
        let q = q_pitch_yaw((-30f64).to_radians(), 200f64.to_radians());
        let lock = GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_LOCK;
        record_datagram(&tel, &datagram(3, &[gimbal(q, lock), heading(10.0)]));
        let att = tel
            .camera_attitude_at(3, Utc::now(), None)
            .expect("attitude");
        assert!((att.yaw_deg - 200.0).abs() < 1e-3, "{att:?}");
        assert!((att.pitch_deg + 30.0).abs() < 1e-3, "{att:?}");
        let nan = [f32::NAN; 4];
        let got = record_datagram(&tel, &datagram(4, &[gimbal(nan, lock), heading(10.0)]));
        assert_eq!((got.gimbals, got.ignored), (0, 1), "{got:?}");
        // Without a gimbal report, the fixed pitch along the heading.
        let att = tel
            .camera_attitude_at(4, Utc::now(), Some(-60.0))
            .expect("attitude");
        assert!(
            (att.yaw_deg - 10.0).abs() < 1e-3 && att.pitch_deg == -60.0,
            "{att:?}"
        );
        assert_eq!(tel.camera_attitude_at(4, Utc::now(), None), None);
    }
}
