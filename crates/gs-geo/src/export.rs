//! The formats SAR planning tools import (CalTopo / SARTopo, Google Earth, QGroundControl):
//! finds as GeoJSON (RFC 7946) and KML 2.2, a drone's flight path as GeoJSON and GPX 1.1.
//! Coordinates are WGS84: 6 decimals of a degree in GeoJSON (RFC 7946's advice), 7 (about a
//! centimetre) in KML and GPX.

use serde::Serialize;
use serde_json::{json, Value};
use std::fmt::Write;

/// A find as the exports show it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GeoFind {
    /// Search-wide id.
    pub id: u64,
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Height above the WGS84 ellipsoid, metres.
    pub alt: f64,
    /// Horizontal standard deviation, metres.
    pub sigma_m: f64,
    /// First sighting, RFC 3339.
    pub first_seen: String,
    /// Last sighting, RFC 3339.
    pub last_seen: String,
    /// Drones that saw it.
    pub drones: Vec<String>,
    /// Sightings merged into it.
    pub sightings: u64,
    /// Seen by two drones or often enough; false: a tentative glimpse of one drone.
    pub confirmed: bool,
    /// Highest detector confidence.
    pub confidence: f64,
    /// The person's posture (standing, sitting, lying, unknown), when a skeleton told.
    pub posture: Option<String>,
}

/// One fix of a flight path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathPoint {
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Height above the WGS84 ellipsoid, metres.
    pub alt: f64,
    /// When, RFC 3339.
    pub time: String,
    /// The frame it came with.
    pub seq: u64,
}

/// Decimals of a GeoJSON degree: RFC 7946 section 11.2's 6 (about 10 cm), finer than any
/// find's uncertainty.
const GEOJSON_DECIMALS: i32 = 6;

/// RFC 7946 position: [longitude, latitude, altitude].
fn position(lat: f64, lon: f64, alt: f64) -> Value {
    let round = |v: f64, d: i32| (v * 10f64.powi(d)).round() / 10f64.powi(d);
    json!([
        round(lon, GEOJSON_DECIMALS),
        round(lat, GEOJSON_DECIMALS),
        round(alt, 2)
    ])
}

/// Finds as a GeoJSON FeatureCollection of Points with their properties.
pub fn finds_geojson(finds: &[GeoFind]) -> Value {
    let features: Vec<Value> = finds
        .iter()
        .map(|f| {
            json!({
                "type": "Feature",
                "id": f.id,
                "geometry": {"type": "Point", "coordinates": position(f.lat, f.lon, f.alt)},
                "properties": {
                    "name": format!("Find {}", f.id),
                    "sigma_m": f.sigma_m,
                    "first_seen": f.first_seen,
                    "last_seen": f.last_seen,
                    "drones": f.drones,
                    "sightings": f.sightings,
                    "confirmed": f.confirmed,
                    "confidence": f.confidence,
                    "posture": f.posture,
                },
            })
        })
        .collect();
    json!({"type": "FeatureCollection", "features": features})
}

/// A flight path as a GeoJSON FeatureCollection: one LineString (a Point for a single fix,
/// nothing for none) with the session, drone and time span.
pub fn path_geojson(session_id: &str, drone_id: &str, path: &[PathPoint]) -> Value {
    let coords: Vec<Value> = path.iter().map(|p| position(p.lat, p.lon, p.alt)).collect();
    let geometry = match coords.len() {
        0 => None,
        1 => Some(json!({"type": "Point", "coordinates": coords[0]})),
        _ => Some(json!({"type": "LineString", "coordinates": coords})),
    };
    let features: Vec<Value> = geometry
        .into_iter()
        .map(|g| {
            json!({
                "type": "Feature",
                "geometry": g,
                "properties": {
                    "session_id": session_id,
                    "drone_id": drone_id,
                    "fixes": path.len(),
                    "start": path.first().map(|p| p.time.clone()),
                    "end": path.last().map(|p| p.time.clone()),
                    "times": path.iter().map(|p| p.time.clone()).collect::<Vec<_>>(),
                },
            })
        })
        .collect();
    json!({"type": "FeatureCollection", "features": features})
}

/// Text escaped for XML character data and attribute values.
fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

/// Finds as a KML 2.2 document: one Placemark per find, its time span and a description with
/// the uncertainty, drones and sightings. Heights are left to the ground (KML's default
/// clampToGround): KML altitudes are above sea level, ours above the ellipsoid.
pub fn finds_kml(title: &str, finds: &[GeoFind]) -> String {
    let mut out = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n",
    );
    let _ = writeln!(out, "<name>{}</name>", xml(title));
    for f in finds {
        // The posture first: a person lying is who a team goes to first.
        let posture = f
            .posture
            .as_deref()
            .map_or_else(String::new, |p| format!("{p}; "));
        // A tentative find is a glimpse worth a look, not yet a person to send a team to.
        let (status, suffix) = if f.confirmed {
            ("", "")
        } else {
            ("tentative (one drone, few sightings); ", " (tentative)")
        };
        let desc = format!(
            "{status}{posture}within {:.1} m (1 sigma); seen {} times by {}; confidence {:.2}; {} to {}",
            f.sigma_m,
            f.sightings,
            f.drones.join(", "),
            f.confidence,
            f.first_seen,
            f.last_seen
        );
        let _ = write!(
            out,
            "<Placemark id=\"find-{id}\">\n<name>Find {id}{suffix}</name>\n<description>{desc}</description>\n\
             <TimeSpan><begin>{begin}</begin><end>{end}</end></TimeSpan>\n\
             <Point><coordinates>{lon:.7},{lat:.7},{alt:.2}</coordinates></Point>\n</Placemark>\n",
            id = f.id,
            desc = xml(&desc),
            begin = xml(&f.first_seen),
            end = xml(&f.last_seen),
            lon = f.lon,
            lat = f.lat,
            alt = f.alt,
        );
    }
    out.push_str("</Document>\n</kml>\n");
    out
}

/// A flight path as GPX 1.1: one track, one segment, a trkpt per fix with elevation and time.
pub fn path_gpx(session_id: &str, drone_id: &str, path: &[PathPoint]) -> String {
    let mut out = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<gpx version=\"1.1\" creator=\"groundstation\" \
         xmlns=\"http://www.topografix.com/GPX/1/1\">\n",
    );
    let _ = write!(
        out,
        "<trk>\n<name>{}</name>\n<desc>session {}</desc>\n<trkseg>\n",
        xml(drone_id),
        xml(session_id)
    );
    for p in path {
        let _ = writeln!(
            out,
            "<trkpt lat=\"{:.7}\" lon=\"{:.7}\"><ele>{:.2}</ele><time>{}</time></trkpt>",
            p.lat,
            p.lon,
            p.alt,
            xml(&p.time)
        );
    }
    out.push_str("</trkseg>\n</trk>\n</gpx>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn find() -> GeoFind {
        GeoFind {
            id: 3,
            lat: 46.123_456_78,
            lon: 7.5,
            alt: 1200.0,
            sigma_m: 0.8,
            first_seen: "2026-12-17T10:00:00Z".into(),
            last_seen: "2026-12-17T10:01:00Z".into(),
            drones: vec!["d1".into(), "<d&2>".into()],
            sightings: 12,
            confirmed: true,
            confidence: 0.9,
            posture: Some("lying".into()),
        }
    }

    #[test]
    fn a_tentative_find_says_so_in_geojson_and_kml() {
        let glimpse = GeoFind {
            confirmed: false,
            sightings: 3,
            ..find()
        };
        let k = finds_kml("t", &[glimpse.clone(), find()]);
        assert!(k.contains("<name>Find 3 (tentative)</name>"), "{k}");
        assert!(k.contains("<description>tentative (one drone"), "{k}");
        assert_eq!(k.matches("(tentative)").count(), 1, "{k}");
        let v = finds_geojson(&[glimpse, find()]);
        assert_eq!(v["features"][0]["properties"]["confirmed"], false);
        assert_eq!(v["features"][1]["properties"]["confirmed"], true);
    }

    #[test]
    fn geojson_positions_are_lon_lat_alt() {
        let v = finds_geojson(&[find()]);
        assert_eq!(
            v["features"][0]["geometry"]["coordinates"],
            json!([7.5, 46.123457, 1200.0])
        );
        let one = path_geojson(
            "s",
            "d",
            &[PathPoint {
                lat: 1.0,
                lon: 2.0,
                alt: 3.0,
                time: "t".into(),
                seq: 1,
            }],
        );
        assert_eq!(one["features"][0]["geometry"]["type"], "Point");
        assert_eq!(path_geojson("s", "d", &[])["features"], json!([]));
    }

    #[test]
    fn kml_and_gpx_escape_names() {
        let k = finds_kml("search & rescue", &[find()]);
        assert!(k.contains("search &amp; rescue") && k.contains("&lt;d&amp;2&gt;"));
        assert!(k.contains("<coordinates>7.5000000,46.1234568,1200.00</coordinates>"));
        assert!(k.contains("<description>lying; within 0.8 m"), "{k}");
        assert_eq!(
            finds_geojson(&[find()])["features"][0]["properties"]["posture"],
            "lying"
        );
        let g = path_gpx("s", "<drone>", &[]);
        assert!(g.contains("<name>&lt;drone&gt;</name>"));
    }
}
