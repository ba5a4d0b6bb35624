//! The SAR map over REST: every find of the search (JSON, GeoJSON, KML) and each drone's
//! flight path (GeoJSON, GPX). Coordinates are WGS84 degrees; altitudes metres above the
//! WGS84 ellipsoid; `sigma_m` is a find's horizontal standard deviation in metres.

use super::{ApiQuery, ApiState, ErrorBody};
use crate::store::FindRecord;
use axum::extract::{Path, State};
use axum::http::header;
use axum::response::IntoResponse;
use axum::Json;
use chrono::{DateTime, Utc};
use gs_geo::export::{self, GeoFind, PathPoint};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};

/// GeoJSON's media type (RFC 7946).
const GEOJSON: &str = "application/geo+json";
/// KML's media type.
const KML: &str = "application/vnd.google-earth.kml+xml";
/// GPX's media type.
const GPX: &str = "application/gpx+xml";

/// Which finds to list.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct FindQuery {
    /// Only finds last seen at or after this time (RFC 3339).
    pub since: Option<DateTime<Utc>>,
    /// Only finds first seen at or before this time (RFC 3339).
    pub until: Option<DateTime<Utc>>,
    /// Only finds inside `min_lon,min_lat,max_lon,max_lat` (WGS84 degrees, GeoJSON's and OGC
    /// API Features' bbox order; min_lon > max_lon crosses the antimeridian, min_lat > max_lat
    /// selects nothing).
    #[param(
        pattern = r"^-?(180(\.0+)?|(1[0-7][0-9]|[0-9]{1,2})(\.[0-9]+)?),-?(90(\.0+)?|[0-8]?[0-9](\.[0-9]+)?),-?(180(\.0+)?|(1[0-7][0-9]|[0-9]{1,2})(\.[0-9]+)?),-?(90(\.0+)?|[0-8]?[0-9](\.[0-9]+)?)$"
    )]
    pub bbox: Option<String>,
    /// Only confirmed finds (`true`: seen by two drones or often enough) or only tentative
    /// ones (`false`: a glimpse of one drone); both when absent.
    pub confirmed: Option<bool>,
}

/// The search map's finds.
#[derive(Debug, Serialize, ToSchema)]
pub struct FindList {
    /// Finds, newest sighting first.
    pub finds: Vec<FindRecord>,
}

/// The parsed bounding box.
struct Bbox([f64; 4]);

impl Bbox {
    fn parse(s: &str) -> crate::Result<Self> {
        let bad = |why: String| crate::Error::InvalidArgument(format!("bbox: {s:?} {why}"));
        let v: Vec<f64> = s
            .split(',')
            .map(|p| p.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| bad(format!("is not four numbers: {e}")))?;
        let [w, south, e, n] = v[..] else {
            return Err(bad(format!(
                "has {} numbers, not 4 (min_lon,min_lat,max_lon,max_lat)",
                v.len()
            )));
        };
        if !(-180.0..=180.0).contains(&w) || !(-180.0..=180.0).contains(&e) {
            return Err(bad("has a longitude outside [-180, 180]".into()));
        }
        if !(-90.0..=90.0).contains(&south) || !(-90.0..=90.0).contains(&n) {
            return Err(bad("has a latitude outside [-90, 90]".into()));
        }
        Ok(Self([w, south, e, n]))
    }

    fn contains(&self, f: &FindRecord) -> bool {
        let [w, s, e, n] = self.0;
        // min_lon > max_lon crosses the antimeridian (RFC 7946 section 5.2).
        let lon_in = if w <= e {
            (w..=e).contains(&f.lon)
        } else {
            f.lon >= w || f.lon <= e
        };
        lon_in && (s..=n).contains(&f.lat)
    }
}

fn filtered(state: &ApiState, q: &FindQuery) -> crate::Result<Vec<FindRecord>> {
    let bbox = q.bbox.as_deref().map(Bbox::parse).transpose()?;
    Ok(state
        .search
        .list()
        .into_iter()
        .filter(|f| q.since.is_none_or(|t| f.last_seen_at >= t))
        .filter(|f| q.until.is_none_or(|t| f.first_seen_at <= t))
        .filter(|f| bbox.as_ref().is_none_or(|b| b.contains(f)))
        .filter(|f| q.confirmed.is_none_or(|c| f.confirmed == c))
        .collect())
}

fn geo(f: &FindRecord) -> GeoFind {
    GeoFind {
        id: f.id,
        lat: f.lat,
        lon: f.lon,
        alt: f.alt,
        sigma_m: f.sigma_m,
        first_seen: f.first_seen_at.to_rfc3339(),
        last_seen: f.last_seen_at.to_rfc3339(),
        drones: f.drones.clone(),
        sightings: f.sightings,
        confirmed: f.confirmed,
        confidence: f.confidence,
        posture: f.posture.map(|p| p.as_str().to_string()),
    }
}

/// Every find of the search (people any drone found, merged across frames and drones).
#[utoipa::path(
    get,
    path = "/api/v1/finds",
    tag = "finds",
    params(FindQuery),
    responses(
        (status = 200, description = "Finds, newest sighting first", body = FindList),
        (status = 400, description = "Malformed filter", body = ErrorBody),
    )
)]
pub async fn list_finds(
    State(state): State<ApiState>,
    ApiQuery(q): ApiQuery<FindQuery>,
) -> crate::Result<Json<FindList>> {
    Ok(Json(FindList {
        finds: filtered(&state, &q)?,
    }))
}

/// The finds as a GeoJSON FeatureCollection of Points ([lon, lat, alt], RFC 7946).
#[utoipa::path(
    get,
    path = "/api/v1/finds.geojson",
    tag = "finds",
    params(FindQuery),
    responses(
        (status = 200, description = "GeoJSON FeatureCollection", body = Object, content_type = "application/geo+json"),
        (status = 400, description = "Malformed filter", body = ErrorBody),
    )
)]
pub async fn finds_geojson(
    State(state): State<ApiState>,
    ApiQuery(q): ApiQuery<FindQuery>,
) -> crate::Result<impl IntoResponse> {
    let finds: Vec<GeoFind> = filtered(&state, &q)?.iter().map(geo).collect();
    Ok((
        [(header::CONTENT_TYPE, GEOJSON)],
        export::finds_geojson(&finds).to_string(),
    ))
}

/// The finds as a KML 2.2 document (Google Earth, CalTopo), one Placemark each.
#[utoipa::path(
    get,
    path = "/api/v1/finds.kml",
    tag = "finds",
    params(FindQuery),
    responses(
        (status = 200, description = "KML document", body = String, content_type = "application/vnd.google-earth.kml+xml"),
        (status = 400, description = "Malformed filter", body = ErrorBody),
    )
)]
pub async fn finds_kml(
    State(state): State<ApiState>,
    ApiQuery(q): ApiQuery<FindQuery>,
) -> crate::Result<impl IntoResponse> {
    let finds: Vec<GeoFind> = filtered(&state, &q)?.iter().map(geo).collect();
    Ok((
        [(header::CONTENT_TYPE, KML)],
        export::finds_kml("groundstation finds", &finds),
    ))
}

async fn path_of(state: &ApiState, id: &str) -> crate::Result<(String, Vec<PathPoint>)> {
    let session = super::slam::require_session(state, id).await?;
    let path = state
        .store
        .gps_path(id)
        .await?
        .into_iter()
        .map(|(seq, at, fix)| PathPoint {
            lat: fix.lat,
            lon: fix.lon,
            alt: fix.alt,
            time: at.to_rfc3339_opts(chrono::SecondsFormat::Millis, true),
            seq,
        })
        .collect();
    Ok((session.drone_id, path))
}

/// The drone's flight path as GeoJSON (a LineString of its GPS fixes, with their times).
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/path.geojson",
    tag = "finds",
    params(("id" = String, Path, description = "Session id")),
    responses(
        (status = 200, description = "GeoJSON FeatureCollection (empty without fixes)", body = Object, content_type = "application/geo+json"),
        (status = 404, description = "Unknown session", body = ErrorBody),
    )
)]
pub async fn path_geojson(
    State(state): State<ApiState>,
    Path(id): Path<String>,
) -> crate::Result<impl IntoResponse> {
    let (drone, path) = path_of(&state, &id).await?;
    Ok((
        [(header::CONTENT_TYPE, GEOJSON)],
        export::path_geojson(&id, &drone, &path).to_string(),
    ))
}

/// The drone's flight path as GPX 1.1 (one track of its GPS fixes with times).
#[utoipa::path(
    get,
    path = "/api/v1/sessions/{id}/path.gpx",
    tag = "finds",
    params(("id" = String, Path, description = "Session id")),
    responses(
        (status = 200, description = "GPX 1.1 document", body = String, content_type = "application/gpx+xml"),
        (status = 404, description = "Unknown session", body = ErrorBody),
    )
)]
pub async fn path_gpx(
    State(state): State<ApiState>,
    Path(id): Path<String>,
) -> crate::Result<impl IntoResponse> {
    let (drone, path) = path_of(&state, &id).await?;
    Ok((
        [(header::CONTENT_TYPE, GPX)],
        export::path_gpx(&id, &drone, &path),
    ))
}

/// Margin around a person's box in a crop, as a fraction of the box's size.
const CROP_MARGIN: f64 = 0.25;
/// JPEG quality of a crop.
const CROP_QUALITY: u8 = 85;

/// The newest sighting's image of a find: the person's box (with a margin) cut out of the
/// stored colour frame, as JPEG. Only sessions that store their frames have one.
#[utoipa::path(
    get,
    path = "/api/v1/finds/{id}/crop.jpg",
    tag = "finds",
    params(("id" = u64, Path, minimum = 0, description = "Find id")),
    responses(
        (status = 200, description = "JPEG of the person", body = Vec<u8>, content_type = "image/jpeg"),
        (status = 400, description = "Malformed find id", body = ErrorBody),
        (status = 404, description = "Unknown find, or its frame is not stored", body = ErrorBody),
    )
)]
pub async fn find_crop(
    State(state): State<ApiState>,
    Path(id): Path<String>,
) -> crate::Result<impl IntoResponse> {
    let id: u64 = id
        .parse()
        .map_err(|e| crate::Error::InvalidArgument(format!("id: {id:?} is not a find id: {e}")))?;
    let f = state
        .search
        .get(id)
        .ok_or_else(|| crate::Error::NotFound(format!("find {id}")))?;
    let l = &f.latest;
    let blob = state
        .store
        .get_frame_blob(&l.session_id, l.seq, "color")
        .await?
        .ok_or_else(|| {
            crate::Error::NotFound(format!(
                "the image of find {id}: frame {} of session {} is not stored (the session stores no frames)",
                l.seq, l.session_id
            ))
        })?;
    let bbox = l.bbox;
    let jpeg = tokio::task::spawn_blocking(move || crop_jpeg(&blob.data, bbox))
        .await
        .map_err(|e| crate::Error::Internal(format!("crop task: {e}")))??;
    Ok(([(header::CONTENT_TYPE, "image/jpeg")], jpeg))
}

/// The box (with [`CROP_MARGIN`]) of a stored image as JPEG; the whole image without a box.
fn crop_jpeg(data: &[u8], bbox: Option<gs_core::BBox>) -> crate::Result<Vec<u8>> {
    let img = image::load_from_memory(data)
        .map_err(|e| crate::Error::Internal(format!("a stored frame does not decode: {e}")))?
        .to_rgb8();
    let (w, h) = (f64::from(img.width()), f64::from(img.height()));
    let [x0, y0, x1, y1] = match bbox {
        Some(gs_core::BBox {
            x: l,
            y: t,
            w: bw,
            h: bh,
        }) if [l, t, bw, bh].iter().all(|v| v.is_finite()) => {
            let (mx, my) = (bw * CROP_MARGIN, bh * CROP_MARGIN);
            [
                (l - mx).max(0.0),
                (t - my).max(0.0),
                (l + bw + mx).min(w),
                (t + bh + my).min(h),
            ]
        }
        _ => [0.0, 0.0, w, h],
    };
    let (cw, ch) = ((x1 - x0).max(1.0) as u32, (y1 - y0).max(1.0) as u32);
    let sub = image::imageops::crop_imm(&img, x0 as u32, y0 as u32, cw, ch).to_image();
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, CROP_QUALITY)
        .encode_image(&sub)
        .map_err(|e| crate::Error::Internal(format!("encoding a crop: {e}")))?;
    Ok(out)
}
