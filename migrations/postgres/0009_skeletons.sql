-- A track state's skeleton (JSON list of {name, x, y, xyz?, confidence}; NULL = none estimated on
-- this frame) and posture (standing / sitting / lying / unknown; NULL = not known). Keep in step
-- with migrations/sqlite/0009_skeletons.sql.
ALTER TABLE track_states ADD COLUMN keypoints TEXT;
ALTER TABLE track_states ADD COLUMN posture TEXT;
-- The head's pose from that skeleton (JSON {position, facing, yaw_deg, pitch_deg}; NULL = none).
ALTER TABLE track_states ADD COLUMN head_pose TEXT;
-- A find's posture, from the newest of its tracks that showed one (NULL = not known).
ALTER TABLE finds ADD COLUMN posture TEXT;
