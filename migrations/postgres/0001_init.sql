-- groundstation schema, PostgreSQL dialect (keep in step with migrations/sqlite/0001_init.sql).
-- Timestamps are TIMESTAMPTZ; u64 values are BIGINT (i64, checked in code); JSON is TEXT (same bindings as SQLite).

CREATE TABLE drones (
    id            TEXT PRIMARY KEY,
    first_seen_at TIMESTAMPTZ NOT NULL,
    last_seen_at  TIMESTAMPTZ NOT NULL
);

CREATE TABLE sessions (
    id               TEXT PRIMARY KEY,
    drone_id         TEXT NOT NULL REFERENCES drones(id),
    status           TEXT NOT NULL CHECK (status IN ('open', 'closed', 'interrupted')),
    started_at       TIMESTAMPTZ NOT NULL,
    ended_at         TIMESTAMPTZ,
    intrinsics       TEXT NOT NULL,
    depth_scale      DOUBLE PRECISION NOT NULL,
    frame_rate       DOUBLE PRECISION NOT NULL,
    pipelines        TEXT NOT NULL,
    store_frames     BOOLEAN NOT NULL,
    frames_received  BIGINT NOT NULL DEFAULT 0,
    frames_stored    BIGINT NOT NULL DEFAULT 0,
    frames_duplicate BIGINT NOT NULL DEFAULT 0,
    frames_dropped   BIGINT NOT NULL DEFAULT 0,
    frames_rejected  BIGINT NOT NULL DEFAULT 0
);
CREATE INDEX sessions_started_at ON sessions (started_at DESC, id DESC);

CREATE TABLE frames (
    session_id     TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
    seq            BIGINT NOT NULL,
    timestamp_ns   BIGINT NOT NULL,
    received_at    TIMESTAMPTZ NOT NULL,
    width          BIGINT NOT NULL,
    height         BIGINT NOT NULL,
    has_depth      BOOLEAN NOT NULL,
    pose           TEXT,
    tracking_state TEXT,
    PRIMARY KEY (session_id, seq)
);

CREATE TABLE frame_blobs (
    session_id TEXT NOT NULL,
    seq        BIGINT NOT NULL,
    kind       TEXT NOT NULL CHECK (kind IN ('color', 'depth')),
    mime       TEXT NOT NULL,
    data       BYTEA NOT NULL,
    PRIMARY KEY (session_id, seq, kind),
    FOREIGN KEY (session_id, seq) REFERENCES frames(session_id, seq) ON DELETE CASCADE
);

CREATE TABLE detections (
    id         BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    session_id TEXT NOT NULL,
    seq        BIGINT NOT NULL,
    kind       TEXT NOT NULL,
    source     TEXT NOT NULL,
    bbox_x     DOUBLE PRECISION,
    bbox_y     DOUBLE PRECISION,
    bbox_w     DOUBLE PRECISION,
    bbox_h     DOUBLE PRECISION,
    position   TEXT,
    confidence DOUBLE PRECISION NOT NULL,
    attrs      TEXT NOT NULL,
    FOREIGN KEY (session_id, seq) REFERENCES frames(session_id, seq) ON DELETE CASCADE
);
CREATE INDEX detections_frame ON detections (session_id, seq);

CREATE TABLE tracks (
    session_id TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
    kind       TEXT NOT NULL,
    track_id   BIGINT NOT NULL,
    status     TEXT NOT NULL,
    first_seq  BIGINT NOT NULL,
    last_seq   BIGINT NOT NULL,
    length     BIGINT NOT NULL,
    PRIMARY KEY (session_id, kind, track_id)
);

CREATE TABLE track_states (
    session_id TEXT NOT NULL,
    seq        BIGINT NOT NULL,
    kind       TEXT NOT NULL,
    track_id   BIGINT NOT NULL,
    bbox_x     DOUBLE PRECISION,
    bbox_y     DOUBLE PRECISION,
    bbox_w     DOUBLE PRECISION,
    bbox_h     DOUBLE PRECISION,
    velocity   TEXT NOT NULL,
    head       TEXT,
    head_map   TEXT,
    state      TEXT NOT NULL,
    predicted  BOOLEAN NOT NULL,
    PRIMARY KEY (session_id, kind, track_id, seq),
    FOREIGN KEY (session_id, seq) REFERENCES frames(session_id, seq) ON DELETE CASCADE
);
CREATE INDEX track_states_frame ON track_states (session_id, seq);

CREATE TABLE keyframes (
    session_id  TEXT NOT NULL,
    kf_id       BIGINT NOT NULL,
    seq         BIGINT NOT NULL,
    map_version BIGINT NOT NULL DEFAULT 0,
    pose        TEXT NOT NULL,
    color_jpeg  BYTEA NOT NULL,
    depth_png   BYTEA NOT NULL,
    features    BYTEA NOT NULL,
    PRIMARY KEY (session_id, kf_id),
    FOREIGN KEY (session_id, seq) REFERENCES frames(session_id, seq) ON DELETE CASCADE
);

CREATE TABLE pose_graph_edges (
    id          BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    session_id  TEXT NOT NULL,
    seq         BIGINT NOT NULL,
    from_kf     BIGINT NOT NULL,
    to_kf       BIGINT NOT NULL,
    kind        TEXT NOT NULL CHECK (kind IN ('odometry', 'loop')),
    relative    TEXT NOT NULL,
    information TEXT NOT NULL,
    FOREIGN KEY (session_id, seq) REFERENCES frames(session_id, seq) ON DELETE CASCADE
);
CREATE INDEX pose_graph_edges_session ON pose_graph_edges (session_id, from_kf);

CREATE TABLE maps (
    session_id TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
    version    BIGINT NOT NULL,
    created_at TIMESTAMPTZ NOT NULL,
    format     TEXT NOT NULL,
    mime       TEXT NOT NULL,
    data       BYTEA NOT NULL,
    PRIMARY KEY (session_id, version, format)
);

CREATE TABLE jobs (
    id          TEXT PRIMARY KEY,
    session_id  TEXT REFERENCES sessions(id) ON DELETE CASCADE,
    kind        TEXT NOT NULL,
    status      TEXT NOT NULL CHECK (status IN ('queued', 'running', 'done', 'failed')),
    payload     TEXT NOT NULL,
    result      TEXT,
    claimed_by  TEXT,
    created_at  TIMESTAMPTZ NOT NULL,
    updated_at  TIMESTAMPTZ NOT NULL
);
CREATE INDEX jobs_status ON jobs (status, created_at);

CREATE TABLE tokens (
    id         TEXT PRIMARY KEY,
    name       TEXT NOT NULL,
    hash       TEXT NOT NULL UNIQUE,
    scope      TEXT NOT NULL,
    created_at TIMESTAMPTZ NOT NULL,
    revoked_at TIMESTAMPTZ
);

CREATE TABLE session_leases (
    session_id TEXT PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
    owner      TEXT NOT NULL,
    expires_at TIMESTAMPTZ NOT NULL
);

-- Images are already compressed (JPEG, PNG): store them out of line without trying pglz again.
ALTER TABLE frame_blobs ALTER COLUMN data SET STORAGE EXTERNAL;
ALTER TABLE keyframes ALTER COLUMN color_jpeg SET STORAGE EXTERNAL;
ALTER TABLE keyframes ALTER COLUMN depth_png SET STORAGE EXTERNAL;
