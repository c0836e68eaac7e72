-- mdb store, migration to schema version 6: each clip descriptor's re-rank path.
-- Applied after store-5.sql by mdb/store/migrations.py.

-- The path the whole-clip re-rank compares (mdb.retrieval.rerank): the clip's targets over
-- the descriptor's span, resampled at 32 uniform times and centred, as a (32, 3) float32
-- little-endian blob (m). Kept with the descriptor so that a query reads it with the
-- candidate's row instead of reading every candidate's targets. NULL for segment windows,
-- and for clip descriptors stored before version 6 (the re-rank then reads the targets;
-- `mdb reindex` fills them in).
ALTER TABLE descriptors ADD COLUMN path BLOB;
