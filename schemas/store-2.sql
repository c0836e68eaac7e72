-- mdb store, migration to schema version 2: descriptors for similarity search.
-- Applied after store.sql by mdb/store/migrations.py.

-- Vectors of a track's target sequence: the whole clip (kind 'clip', start/end = the clip's
-- span) and windows of consecutive targets (kind 'segment').
CREATE TABLE descriptors (
    id          INTEGER PRIMARY KEY,      -- the id the faiss index returns
    track_id    INTEGER NOT NULL REFERENCES tracks (id) ON DELETE CASCADE,
    kind        TEXT NOT NULL CHECK (kind IN ('clip', 'segment')),
    duration    REAL,                     -- segment window class, s (NULL for clips)
    start       REAL NOT NULL,            -- s
    end         REAL NOT NULL,            -- s
    vector      BLOB NOT NULL             -- float32 little-endian
);
CREATE INDEX descriptors_track ON descriptors (track_id);
CREATE INDEX descriptors_kind ON descriptors (kind, id);

-- Key-value facts about the store. 'generation' counts changes to descriptors: the index
-- files beside the database record the generation they hold, and are rebuilt when it differs.
CREATE TABLE meta (
    key         TEXT PRIMARY KEY,
    value       TEXT NOT NULL
);
INSERT INTO meta (key, value) VALUES ('generation', '0');

-- Every descriptor change bumps the generation in the same transaction.
CREATE TRIGGER descriptors_insert AFTER INSERT ON descriptors
BEGIN
    UPDATE meta SET value = CAST(value AS INTEGER) + 1 WHERE key = 'generation';
END;
CREATE TRIGGER descriptors_delete AFTER DELETE ON descriptors
BEGIN
    UPDATE meta SET value = CAST(value AS INTEGER) + 1 WHERE key = 'generation';
END;
