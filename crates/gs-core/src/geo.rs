//! A GNSS fix as drones send it: WGS84 latitude and longitude in degrees, altitude in metres
//! above the WGS84 ellipsoid.

use serde::{Deserialize, Serialize};

/// One GNSS fix (WGS84 datum; altitude is ellipsoidal height, metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GeoFix {
    /// Latitude, degrees north, in [-90, 90].
    pub lat: f64,
    /// Longitude, degrees east, in [-180, 180].
    pub lon: f64,
    /// Height above the WGS84 ellipsoid, metres.
    pub alt: f64,
}

/// Lowest altitude a fix may claim (the Dead Sea shore is at about -430 m; ellipsoidal
/// heights go to about -110 m below sea level): below this a fix is garbage.
pub const MIN_ALT_M: f64 = -1_000.0;
/// Highest altitude a fix may claim (well above any drone's ceiling).
pub const MAX_ALT_M: f64 = 20_000.0;

impl GeoFix {
    /// A checked fix: finite, latitude in [-90, 90], longitude in [-180, 180], altitude in
    /// [`MIN_ALT_M`, `MAX_ALT_M`]; the error says which value is wrong.
    pub fn new(lat: f64, lon: f64, alt: f64) -> Result<Self, crate::CoreError> {
        if !lat.is_finite() || !(-90.0..=90.0).contains(&lat) {
            return Err(crate::CoreError::InvalidGeo(format!(
                "latitude {lat} is not in [-90, 90] degrees"
            )));
        }
        if !lon.is_finite() || !(-180.0..=180.0).contains(&lon) {
            return Err(crate::CoreError::InvalidGeo(format!(
                "longitude {lon} is not in [-180, 180] degrees"
            )));
        }
        if !alt.is_finite() || !(MIN_ALT_M..=MAX_ALT_M).contains(&alt) {
            return Err(crate::CoreError::InvalidGeo(format!(
                "altitude {alt} m is not in [{MIN_ALT_M}, {MAX_ALT_M}] m"
            )));
        }
        Ok(Self { lat, lon, alt })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixes_outside_the_earth_are_refused_with_the_value() {
        assert!(GeoFix::new(47.0, 8.0, 500.0).is_ok());
        assert!(GeoFix::new(91.0, 8.0, 0.0)
            .unwrap_err()
            .to_string()
            .contains("91"));
        assert!(GeoFix::new(0.0, -180.5, 0.0)
            .unwrap_err()
            .to_string()
            .contains("-180.5"));
        assert!(GeoFix::new(f64::NAN, 0.0, 0.0)
            .unwrap_err()
            .to_string()
            .contains("NaN"));
        assert!(GeoFix::new(0.0, 0.0, f64::INFINITY)
            .unwrap_err()
            .to_string()
            .contains("inf"));
    }
}
