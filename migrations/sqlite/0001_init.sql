-- groundstation schema, SQLite dialect (keep in step with migrations/postgres/0001_init.sql).
-- Timestamps are RFC 3339 UTC text; u64 values are INTEGER (i64, checked in code); JSON is TEXT.

CREATE TABLE drones (
    id            TEXT PRIMARY KEY,
    first_seen_at TEXT NOT NULL,
    last_seen_at  TEXT NOT NULL
);

CREATE TABLE sessions (
    id               TEXT PRIMARY KEY,
    drone_id         TEXT NOT NULL REFERENCES drones(id),
    status           TEXT NOT NULL CHECK (status IN ('open', 'closed', 'interrupted')),
    started_at       TEXT NOT NULL,
    ended_at         TEXT,
    intrinsics       TEXT NOT NULL,
    depth_scale      REAL NOT NULL,
    frame_rate       REAL NOT NULL,
    pipelines        TEXT NOT NULL,
    store_frames     INTEGER NOT NULL,
    frames_received  INTEGER NOT NULL DEFAULT 0,
    frames_stored    INTEGER NOT NULL DEFAULT 0,
    frames_duplicate INTEGER NOT NULL DEFAULT 0,
    frames_dropped   INTEGER NOT NULL DEFAULT 0,
    frames_rejected  INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX sessions_started_at ON sessions (started_at DESC, id DESC);

CREATE TABLE frames (
    session_id     TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
    seq            INTEGER NOT NULL,
    timestamp_ns   INTEGER NOT NULL,
    received_at    TEXT NOT NULL,
    width          INTEGER NOT NULL,
    height         INTEGER NOT NULL,
    has_depth      INTEGER NOT NULL,
    pose           TEXT,
    tracking_state TEXT,
    PRIMARY KEY (session_id, seq)
);

CREATE TABLE frame_blobs (
    session_id TEXT NOT NULL,
    seq        INTEGER NOT NULL,
    kind       TEXT NOT NULL CHECK (kind IN ('color', 'depth')),
    mime       TEXT NOT NULL,
    data       BLOB NOT NULL,
    PRIMARY KEY (session_id, seq, kind),
    FOREIGN KEY (session_id, seq) REFERENCES frames(session_id, seq) ON DELETE CASCADE
);

CREATE TABLE detections (
    id         INTEGER PRIMARY KEY AUTOINCREMENT,
    session_id TEXT NOT NULL,
    seq        INTEGER NOT NULL,
    kind       TEXT NOT NULL,
    source     TEXT NOT NULL,
    bbox_x     REAL,
    bbox_y     REAL,
    bbox_w     REAL,
    bbox_h     REAL,
    position   TEXT,
    confidence REAL NOT NULL,
    attrs      TEXT NOT NULL,
    FOREIGN KEY (session_id, seq) REFERENCES frames(session_id, seq) ON DELETE CASCADE
);
CREATE INDEX detections_frame ON detections (session_id, seq);

CREATE TABLE tracks (
    session_id TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
    kind       TEXT NOT NULL,
    track_id   INTEGER NOT NULL,
    status     TEXT NOT NULL,
    first_seq  INTEGER NOT NULL,
    last_seq   INTEGER NOT NULL,
    length     INTEGER NOT NULL,
    PRIMARY KEY (session_id, kind, track_id)
);

CREATE TABLE track_states (
    session_id TEXT NOT NULL,
    seq        INTEGER NOT NULL,
    kind       TEXT NOT NULL,
    track_id   INTEGER NOT NULL,
    bbox_x     REAL,
    bbox_y     REAL,
    bbox_w     REAL,
    bbox_h     REAL,
    velocity   TEXT NOT NULL,
    head       TEXT,
    head_map   TEXT,
    state      TEXT NOT NULL,
    predicted  INTEGER NOT NULL,
    PRIMARY KEY (session_id, kind, track_id, seq),
    FOREIGN KEY (session_id, seq) REFERENCES frames(session_id, seq) ON DELETE CASCADE
);
CREATE INDEX track_states_frame ON track_states (session_id, seq);

CREATE TABLE keyframes (
    session_id  TEXT NOT NULL,
    kf_id       INTEGER NOT NULL,
    seq         INTEGER NOT NULL,
    map_version INTEGER NOT NULL DEFAULT 0,
    pose        TEXT NOT NULL,
    color_jpeg  BLOB NOT NULL,
    depth_png   BLOB NOT NULL,
    features    BLOB NOT NULL,
    PRIMARY KEY (session_id, kf_id),
    FOREIGN KEY (session_id, seq) REFERENCES frames(session_id, seq) ON DELETE CASCADE
);

CREATE TABLE pose_graph_edges (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    session_id  TEXT NOT NULL,
    seq         INTEGER NOT NULL,
    from_kf     INTEGER NOT NULL,
    to_kf       INTEGER NOT NULL,
    kind        TEXT NOT NULL CHECK (kind IN ('odometry', 'loop')),
    relative    TEXT NOT NULL,
    information TEXT NOT NULL,
    FOREIGN KEY (session_id, seq) REFERENCES frames(session_id, seq) ON DELETE CASCADE
);
CREATE INDEX pose_graph_edges_session ON pose_graph_edges (session_id, from_kf);

CREATE TABLE maps (
    session_id TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
    version    INTEGER NOT NULL,
    created_at TEXT NOT NULL,
    format     TEXT NOT NULL,
    mime       TEXT NOT NULL,
    data       BLOB NOT NULL,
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
    created_at  TEXT NOT NULL,
    updated_at  TEXT NOT NULL
);
CREATE INDEX jobs_status ON jobs (status, created_at);

CREATE TABLE tokens (
    id         TEXT PRIMARY KEY,
    name       TEXT NOT NULL,
    hash       TEXT NOT NULL UNIQUE,
    scope      TEXT NOT NULL,
    created_at TEXT NOT NULL,
    revoked_at TEXT
);

CREATE TABLE session_leases (
    session_id TEXT PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
    owner      TEXT NOT NULL,
    expires_at TEXT NOT NULL
);
