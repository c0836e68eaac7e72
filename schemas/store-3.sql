-- mdb store, migration to schema version 3: each capture's vertical axis.
-- Applied after store-2.sql by mdb/store/migrations.py.

-- The axis that points up in the capture's coordinates, decided once at ingest
-- (mdb.capture.vertical) and kept with the capture: playback, composition and the web view
-- read it here and never guess it from the file format.
ALTER TABLE captures ADD COLUMN vertical TEXT NOT NULL DEFAULT 'z'
    CHECK (vertical IN ('x', 'y', 'z'));

-- Captures stored before this version: the rule mdb applied to them then (BVH y-up, others
-- z-up), so that nothing they play or show changes.
UPDATE captures SET vertical = 'y' WHERE lower(format) = 'bvh';
