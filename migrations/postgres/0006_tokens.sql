-- API tokens, PostgreSQL dialect (keep in step with migrations/sqlite/0006_tokens.sql).
-- A token is `gs_<id>_<secret>`: the id finds the row, the secret is checked against its
-- Argon2id hash (PHC string). The secret itself is never stored.
-- 0001 made a placeholder `tokens` table that nothing ever wrote: replaced.
DROP TABLE tokens;
CREATE TABLE tokens (
    id          TEXT PRIMARY KEY,
    name        TEXT NOT NULL,
    role        TEXT NOT NULL,
    drone_id    TEXT,
    secret_hash TEXT NOT NULL,
    created_at  TIMESTAMPTZ NOT NULL,
    revoked_at  TIMESTAMPTZ
);
