//! WGS84 geodetic coordinates to and from a local East-North-Up (ENU) frame through ECEF.
//! Exact (no flat-Earth approximation): the round trip is far below a millimetre within
//! hundreds of kilometres of the origin.

use gs_core::GeoFix;
use nalgebra::{Matrix3, Vector3};

/// WGS84 semi-major axis, metres.
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// Iterations of the ECEF to geodetic latitude fixpoint (converges to 1e-12 rad in ~4).
const GEODETIC_ITERATIONS: usize = 8;

fn e2() -> f64 {
    WGS84_F * (2.0 - WGS84_F)
}

/// Earth-centred, Earth-fixed coordinates (metres) of a fix.
pub fn to_ecef(p: &GeoFix) -> Vector3<f64> {
    let (lat, lon) = (p.lat.to_radians(), p.lon.to_radians());
    let n = WGS84_A / (1.0 - e2() * lat.sin().powi(2)).sqrt();
    Vector3::new(
        (n + p.alt) * lat.cos() * lon.cos(),
        (n + p.alt) * lat.cos() * lon.sin(),
        (n * (1.0 - e2()) + p.alt) * lat.sin(),
    )
}

/// The geodetic coordinates (lat, lon degrees, ellipsoidal height metres) of an ECEF point.
pub fn from_ecef(x: &Vector3<f64>) -> (f64, f64, f64) {
    let p = x.x.hypot(x.y);
    let lon = x.y.atan2(x.x);
    let mut lat = x.z.atan2(p * (1.0 - e2()));
    let mut h = 0.0;
    for _ in 0..GEODETIC_ITERATIONS {
        let n = WGS84_A / (1.0 - e2() * lat.sin().powi(2)).sqrt();
        // Near the poles p -> 0 and p / cos(lat) is unstable: use the z form there.
        h = if lat.cos().abs() > 1e-6 {
            p / lat.cos() - n
        } else {
            x.z / lat.sin() - n * (1.0 - e2())
        };
        lat = x.z.atan2(p * (1.0 - e2() * n / (n + h)));
    }
    (lat.to_degrees(), lon.to_degrees(), h)
}

/// A local East-North-Up frame (x east, y north, z up, metres) anchored at a fix.
#[derive(Debug, Clone, PartialEq)]
pub struct EnuFrame {
    origin: GeoFix,
    origin_ecef: Vector3<f64>,
    /// Rows: east, north, up unit vectors in ECEF.
    ecef_to_enu: Matrix3<f64>,
}

impl EnuFrame {
    /// The frame whose origin is `origin`.
    pub fn new(origin: GeoFix) -> Self {
        let (lat, lon) = (origin.lat.to_radians(), origin.lon.to_radians());
        let (sl, cl, so, co) = (lat.sin(), lat.cos(), lon.sin(), lon.cos());
        let ecef_to_enu = Matrix3::new(-so, co, 0.0, -sl * co, -sl * so, cl, cl * co, cl * so, sl);
        Self {
            origin,
            origin_ecef: to_ecef(&origin),
            ecef_to_enu,
        }
    }

    /// The anchor fix.
    pub fn origin(&self) -> GeoFix {
        self.origin
    }

    /// ENU coordinates (metres) of a fix.
    pub fn to_enu(&self, p: &GeoFix) -> Vector3<f64> {
        self.ecef_to_enu * (to_ecef(p) - self.origin_ecef)
    }

    /// The fix at ENU coordinates `enu`; `None` when they are not finite.
    pub fn to_geo(&self, enu: &Vector3<f64>) -> Option<GeoFix> {
        if !enu.iter().all(|v| v.is_finite()) {
            return None;
        }
        let ecef = self.origin_ecef + self.ecef_to_enu.transpose() * enu;
        let (lat, lon, alt) = from_ecef(&ecef);
        GeoFix::new(lat, lon, alt).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn fix(lat: f64, lon: f64, alt: f64) -> GeoFix {
        GeoFix::new(lat, lon, alt).expect("valid")
    }

    #[test]
    fn the_origin_is_zero_and_axes_point_east_north_up() {
        let f = EnuFrame::new(fix(46.5, 7.9, 1200.0));
        assert!(f.to_enu(&fix(46.5, 7.9, 1200.0)).norm() < 1e-6);
        let up = f.to_enu(&fix(46.5, 7.9, 1210.0));
        assert_relative_eq!(up, Vector3::new(0.0, 0.0, 10.0), epsilon = 1e-6);
        let east = f.to_enu(&fix(46.5, 7.9001, 1200.0));
        assert!(east.x > 7.0 && east.y.abs() < 0.01 && east.z.abs() < 0.01);
        let north = f.to_enu(&fix(46.5001, 7.9, 1200.0));
        assert!(north.y > 11.0 && north.x.abs() < 1e-6);
    }

    #[test]
    fn round_trips_below_a_millimetre_far_from_the_origin_and_near_the_poles() {
        for (lat, lon) in [(46.5, 7.9), (-33.9, 151.2), (89.99, -45.0), (0.0, 179.99)] {
            let f = EnuFrame::new(fix(lat, lon, 300.0));
            for enu in [
                Vector3::new(1234.5, -876.0, 35.0),
                Vector3::new(-20_000.0, 15_000.0, -120.0),
            ] {
                let g = f.to_geo(&enu).expect("on Earth");
                assert_relative_eq!(f.to_enu(&g), enu, epsilon = 1e-3);
            }
        }
        assert!(EnuFrame::new(fix(0.0, 0.0, 0.0))
            .to_geo(&Vector3::new(f64::NAN, 0.0, 0.0))
            .is_none());
    }
}
