//! MAVLink telemetry over UDP (`serve --mavlink-udp ADDR`): GLOBAL_POSITION_INT and ATTITUDE
//! from PX4 or ArduPilot (MAVLink 1 or 2, common dialect), recorded per system id on arrival.
//! A session opened with `mavlink_system_id` takes its frames' positions, heights above home
//! and (with `camera_pitch_deg`) camera attitudes from here when the frames carry none.

use super::telemetry::{Attitude, Telemetry};
use chrono::Utc;
use gs_core::GeoFix;
use mavlink::common::MavMessage;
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

/// What one datagram gave.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Parsed {
    /// Positions recorded.
    pub positions: usize,
    /// Attitudes recorded.
    pub attitudes: usize,
    /// Messages of other kinds, or positions without a fix.
    pub ignored: usize,
}

/// Reads every MAVLink message of one datagram into `tel`; bytes that are not MAVLink end
/// the datagram (a UDP datagram holds whole messages).
pub fn record_datagram(tel: &Telemetry, data: &[u8]) -> Parsed {
    let at = Utc::now();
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
                        tel.record_position(sys, at, fix);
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
                    tel.record_attitude(sys, at, att);
                    out.attitudes += 1;
                } else {
                    out.ignored += 1;
                }
            }
            _ => out.ignored += 1,
        }
    }
    out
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
