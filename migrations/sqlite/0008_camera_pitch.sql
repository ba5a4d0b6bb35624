-- The camera's fixed pitch (OpenSession camera_pitch_deg), degrees; NULL = none given (keep in
-- step with migrations/postgres/0008_camera_pitch.sql).
ALTER TABLE sessions ADD COLUMN camera_pitch_deg REAL;
