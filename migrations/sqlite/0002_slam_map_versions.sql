-- SLAM map versions, SQLite dialect (keep in step with migrations/postgres/0002_slam_map_versions.sql).
-- A map version is one pose-graph optimisation (by the live backend or a re-optimise job); it
-- stores only the keyframe poses it moved, and keyframes.map_version names the version that
-- holds a keyframe's latest pose (0: the pose it was made with).

CREATE TABLE map_versions (
    id         INTEGER PRIMARY KEY AUTOINCREMENT,
    session_id TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
    source     TEXT NOT NULL CHECK (source IN ('backend', 'job')),
    created_at TEXT NOT NULL
);
CREATE INDEX map_versions_session ON map_versions (session_id, id);

CREATE TABLE keyframe_poses (
    session_id TEXT NOT NULL,
    version    INTEGER NOT NULL REFERENCES map_versions(id) ON DELETE CASCADE,
    kf_id      INTEGER NOT NULL,
    pose       TEXT NOT NULL,
    PRIMARY KEY (session_id, kf_id, version)
);

-- Each tracked frame's pose relative to its reference keyframe, so the trajectory follows the
-- latest optimised keyframe poses.
CREATE TABLE frame_refs (
    session_id TEXT NOT NULL,
    seq        INTEGER NOT NULL,
    kf_id      INTEGER NOT NULL,
    relative   TEXT NOT NULL,
    PRIMARY KEY (session_id, seq),
    FOREIGN KEY (session_id, seq) REFERENCES frames(session_id, seq) ON DELETE CASCADE
);
