-- mdb store, migration to schema version 4: what each capture was ingested with, and how each
-- track's points were found. Applied after store-3.sql by mdb/store/migrations.py.

-- The ingest options that shape a capture's tracks (JSON, see mdb.ingest.IngestOptions.
-- fingerprint). '' for captures stored before version 4: their options are unknown, so the
-- next ingest processes them once more.
ALTER TABLE captures ADD COLUMN options TEXT NOT NULL DEFAULT '';

-- How the track's points were chosen: 'convention: RWRA+RWRB', 'skeleton: chain ...',
-- 'markers=', 'the only point'; '' for tracks stored before version 4.
ALTER TABLE tracks ADD COLUMN found TEXT NOT NULL DEFAULT '';
