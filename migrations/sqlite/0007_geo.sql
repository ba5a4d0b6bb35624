-- The SAR map, SQLite dialect (keep in step with migrations/postgres/0007_geo.sql).
-- A frame's GNSS fix (WGS84 degrees, metres above the ellipsoid), when it carried one.
ALTER TABLE frames ADD COLUMN gps_lat REAL;
ALTER TABLE frames ADD COLUMN gps_lon REAL;
ALTER TABLE frames ADD COLUMN gps_alt REAL;
CREATE INDEX frames_gps ON frames (session_id, seq) WHERE gps_lat IS NOT NULL;

-- The drone's GNSS accuracy (OpenSession gps_sigma_m), metres; NULL = the default.
ALTER TABLE sessions ADD COLUMN gps_sigma_m REAL;
-- The drone's MAVLink system id (OpenSession mavlink_system_id); NULL = no telemetry.
ALTER TABLE sessions ADD COLUMN mavlink_system_id INTEGER;

-- Finds: people on the search map, merged across frames, sessions and drones. `tracks` is a
-- JSON list of [session_id, track_id, last_seen_s]; `latest` the newest sighting (session, seq,
-- bbox) for its image crop. Times are RFC 3339 UTC text.
CREATE TABLE finds (
    id            INTEGER PRIMARY KEY,
    lat           REAL NOT NULL,
    lon           REAL NOT NULL,
    alt           REAL NOT NULL,
    sigma_m       REAL NOT NULL,
    first_seen_at TEXT NOT NULL,
    last_seen_at  TEXT NOT NULL,
    sightings     INTEGER NOT NULL,
    confidence    REAL NOT NULL,
    drones        TEXT NOT NULL,
    tracks        TEXT NOT NULL,
    latest        TEXT NOT NULL
);
CREATE INDEX finds_last_seen ON finds (last_seen_at);
