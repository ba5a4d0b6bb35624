-- The built-in 2D detector a session chose at OpenSession ("motion_hog", "classical",
-- "upper_body"); NULL = the server's default (sessions opened before this column existed).
ALTER TABLE sessions ADD COLUMN detector_2d TEXT;
