-- SLAM restarts, SQLite dialect (keep in step with migrations/postgres/0004_slam_restarts.sql).
-- A session resumed after a service restart runs SLAM again from a fresh map: frames after
-- `after_seq` are tracked in a new world frame that is not aligned to the keyframes stored
-- before (`keyframes_before` of them). One row per restart, so operators can see the seam.
CREATE TABLE slam_restarts (
    session_id       TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
    after_seq        INTEGER NOT NULL,
    keyframes_before INTEGER NOT NULL,
    created_at       TEXT NOT NULL,
    PRIMARY KEY (session_id, after_seq)
);
