-- The SAR map, PostgreSQL dialect (keep in step with migrations/sqlite/0007_geo.sql).
-- A frame's GNSS fix (WGS84 degrees, metres above the ellipsoid), when it carried one.
ALTER TABLE frames ADD COLUMN gps_lat DOUBLE PRECISION;
ALTER TABLE frames ADD COLUMN gps_lon DOUBLE PRECISION;
ALTER TABLE frames ADD COLUMN gps_alt DOUBLE PRECISION;
CREATE INDEX frames_gps ON frames (session_id, seq) WHERE gps_lat IS NOT NULL;

-- The drone's GNSS accuracy (OpenSession gps_sigma_m), metres; NULL = the default.
ALTER TABLE sessions ADD COLUMN gps_sigma_m DOUBLE PRECISION;
-- The drone's MAVLink system id (OpenSession mavlink_system_id); NULL = no telemetry.
ALTER TABLE sessions ADD COLUMN mavlink_system_id BIGINT;

-- Finds: people on the search map, merged across frames, sessions and drones. `tracks` is a
-- JSON list of [session_id, track_id, last_seen_s]; `latest` the newest sighting (session, seq,
-- bbox) for its image crop. Times are timestamptz.
CREATE TABLE finds (
    id            BIGINT PRIMARY KEY,
    lat           DOUBLE PRECISION NOT NULL,
    lon           DOUBLE PRECISION NOT NULL,
    alt           DOUBLE PRECISION NOT NULL,
    sigma_m       DOUBLE PRECISION NOT NULL,
    first_seen_at TIMESTAMPTZ NOT NULL,
    last_seen_at  TIMESTAMPTZ NOT NULL,
    sightings     BIGINT NOT NULL,
    confidence    DOUBLE PRECISION NOT NULL,
    drones        TEXT NOT NULL,
    tracks        TEXT NOT NULL,
    latest        TEXT NOT NULL
);
CREATE INDEX finds_last_seen ON finds (last_seen_at);
