-- mdb store, migration to schema version 5: tracks in the body frame.
-- Applied after store-4.sql by mdb/store/migrations.py.

-- Which frame a track's samples (and so its targets and descriptors) are in: 'body' (the
-- end-effector relative to its shoulder in the torso's axes, z up: mdb.capture.body) or
-- 'world' (the room's coordinates). Tracks stored before version 5 are in the room's frame:
-- `mdb check` says so, and ingesting their files again brings them forward.
ALTER TABLE tracks ADD COLUMN frame TEXT NOT NULL DEFAULT 'world'
    CHECK (frame IN ('body', 'world'));
-- How the body frame was made ("shoulders RSHO / LSHO, up +z: pelvis to shoulders"), or why
-- the track is in the room's frame.
ALTER TABLE tracks ADD COLUMN frame_note TEXT NOT NULL DEFAULT '';
-- The capture's vertical in the room, with its sign ("+z", "+y", ...); '' when unknown.
ALTER TABLE tracks ADD COLUMN up TEXT NOT NULL DEFAULT '';

-- Named series that go with a track's samples, one row per name, so that a later change of
-- frame or a drawing needs no re-read of the capture file: 'world' (the samples in room
-- coordinates), 'shoulder' and 'other_shoulder' (room coordinates: what the body frame was
-- made from), 'elbow' and 'hand' (in the track's own frame).
CREATE TABLE track_points (
    track_id    INTEGER NOT NULL REFERENCES tracks (id) ON DELETE CASCADE,
    name        TEXT NOT NULL,
    data        BLOB NOT NULL,            -- (frames, q) float32 little-endian, m; NaN = missing
    PRIMARY KEY (track_id, name)
);
