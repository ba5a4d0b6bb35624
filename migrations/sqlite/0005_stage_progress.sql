-- Per-stage progress, SQLite dialect (keep in step with migrations/postgres/0005_stage_progress.sql).
-- Perception runs after storage on the committed stream and may skip frames: each frame lists
-- the stages that processed it (comma-separated names), and each session counts per stage the
-- frames processed and skipped, and the reason a stage was turned off after it failed.
ALTER TABLE frames ADD COLUMN stages TEXT NOT NULL DEFAULT '';

-- A replay session (OpenSession wait_for_perception): acks wait until every stage took the
-- frame, so none is skipped.
ALTER TABLE sessions ADD COLUMN wait_for_perception INTEGER NOT NULL DEFAULT 0;

CREATE TABLE session_stages (
    session_id       TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
    stage            TEXT NOT NULL,
    frames_processed INTEGER NOT NULL DEFAULT 0,
    frames_skipped   INTEGER NOT NULL DEFAULT 0,
    failed_reason    TEXT,
    failed_at        TEXT,
    PRIMARY KEY (session_id, stage)
);
