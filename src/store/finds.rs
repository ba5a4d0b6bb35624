//! Finds: the search map's people, one row each, rewritten whenever a sighting changes one.

use super::BeginWrite;
use super::{from_json, on_pool, to_i64, to_u64, Store};
use chrono::{DateTime, Utc};
use serde::{Deserialize, Serialize};

/// The newest sighting of a find: which frame shows it, where in the image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SightingRef {
    /// The session (drone flight).
    pub session_id: String,
    /// The drone.
    pub drone_id: String,
    /// The session's track of the person.
    pub track_id: u64,
    /// The frame.
    pub seq: u64,
    /// The person's box in that frame's colour image, if known.
    #[schema(value_type = Option<super::BBoxDoc>)]
    pub bbox: Option<gs_core::BBox>,
}

/// One find as stored and served.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct FindRecord {
    /// Search-wide id.
    pub id: u64,
    /// Latitude, WGS84 degrees.
    pub lat: f64,
    /// Longitude, WGS84 degrees.
    pub lon: f64,
    /// Height above the WGS84 ellipsoid, metres.
    pub alt: f64,
    /// Horizontal standard deviation of the position, metres.
    pub sigma_m: f64,
    /// First sighting: its frame's time on the server's clock (the drone's timestamps, mapped
    /// where its session's first sighting came).
    pub first_seen_at: DateTime<Utc>,
    /// Last sighting (its frame's time on the server's clock).
    pub last_seen_at: DateTime<Utc>,
    /// Sightings merged into it.
    pub sightings: u64,
    /// Seen by two drones or at least `MergeConfig::confirm_sightings` (10) times; a
    /// tentative find (false) is a glimpse of one drone: a person seen briefly, or something
    /// of person height that a few frames took for one. Listed either way.
    pub confirmed: bool,
    /// Highest detector confidence of its sightings.
    pub confidence: f64,
    /// The drones that saw it.
    pub drones: Vec<String>,
    /// The (session, track) pairs that are this person, with when each was last seen
    /// (seconds since the Unix epoch).
    #[schema(value_type = Vec<Object>)]
    pub tracks: Vec<(String, u64, f64)>,
    /// The newest sighting.
    pub latest: SightingRef,
    /// The person's posture, from the newest of their tracks that showed one (a person found
    /// lying is the one to reach first); absent when no skeleton told.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<super::PostureDoc>)]
    pub posture: Option<gs_mtdt::posture::Posture>,
}

#[derive(sqlx::FromRow)]
struct FindRow {
    id: i64,
    lat: f64,
    lon: f64,
    alt: f64,
    sigma_m: f64,
    first_seen_at: DateTime<Utc>,
    last_seen_at: DateTime<Utc>,
    sightings: i64,
    confidence: f64,
    drones: String,
    tracks: String,
    latest: String,
    posture: Option<String>,
}

impl FindRow {
    fn into_record(self) -> crate::Result<FindRecord> {
        let sightings = to_u64(self.sightings, "sightings")?;
        let drones: Vec<String> = from_json(&self.drones, "find drones")?;
        // Derived, not stored: the search map runs the default merging rules.
        let confirmed = gs_geo::confirmed(sightings, drones.len(), &gs_geo::MergeConfig::default());
        Ok(FindRecord {
            id: to_u64(self.id, "id")?,
            lat: self.lat,
            lon: self.lon,
            alt: self.alt,
            sigma_m: self.sigma_m,
            first_seen_at: self.first_seen_at,
            last_seen_at: self.last_seen_at,
            sightings,
            confirmed,
            confidence: self.confidence,
            drones,
            tracks: from_json(&self.tracks, "find tracks")?,
            latest: from_json(&self.latest, "find latest")?,
            posture: self
                .posture
                .as_deref()
                .map(|p| {
                    gs_mtdt::posture::Posture::parse(p).ok_or_else(|| {
                        crate::Error::Internal(format!("unknown posture {p:?} in finds.posture"))
                    })
                })
                .transpose()?,
        })
    }
}

impl Store {
    /// Writes the finds (insert or replace each) and deletes the ids in `gone` (finds merged
    /// into another), in one transaction.
    pub async fn save_finds(&self, finds: &[FindRecord], gone: &[u64]) -> crate::Result<()> {
        on_pool!(self, |pool| {
            let mut tx = pool.begin_write().await?;
            for f in finds {
                sqlx::query(
                    "INSERT INTO finds (id, lat, lon, alt, sigma_m, first_seen_at, last_seen_at, \
                     sightings, confidence, drones, tracks, latest, posture) \
                     VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13) \
                     ON CONFLICT (id) DO UPDATE SET lat = excluded.lat, lon = excluded.lon, \
                     alt = excluded.alt, sigma_m = excluded.sigma_m, \
                     first_seen_at = excluded.first_seen_at, last_seen_at = excluded.last_seen_at, \
                     sightings = excluded.sightings, confidence = excluded.confidence, \
                     drones = excluded.drones, tracks = excluded.tracks, latest = excluded.latest, \
                     posture = excluded.posture",
                )
                .bind(to_i64(f.id, "id")?)
                .bind(f.lat)
                .bind(f.lon)
                .bind(f.alt)
                .bind(f.sigma_m)
                .bind(f.first_seen_at)
                .bind(f.last_seen_at)
                .bind(to_i64(f.sightings, "sightings")?)
                .bind(f.confidence)
                .bind(super::to_json(&f.drones)?)
                .bind(super::to_json(&f.tracks)?)
                .bind(super::to_json(&f.latest)?)
                .bind(f.posture.map(|p| p.as_str()))
                .execute(&mut *tx)
                .await?;
            }
            for id in gone {
                sqlx::query("DELETE FROM finds WHERE id = $1")
                    .bind(to_i64(*id, "id")?)
                    .execute(&mut *tx)
                    .await?;
            }
            tx.commit().await?;
        });
        Ok(())
    }

    /// Every stored find, by id.
    pub async fn load_finds(&self) -> crate::Result<Vec<FindRecord>> {
        let rows: Vec<FindRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT id, lat, lon, alt, sigma_m, first_seen_at, last_seen_at, sightings, \
                 confidence, drones, tracks, latest, posture FROM finds ORDER BY id",
            )
            .fetch_all(pool)
            .await?
        });
        rows.into_iter().map(FindRow::into_record).collect()
    }
}
