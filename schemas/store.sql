-- mdb store, schema version 1. Applied by mdb/store/migrations.py, which sets
-- PRAGMA user_version; later versions add migrations there, never edit this in place.

-- One row per ingested capture file.
CREATE TABLE captures (
    id          INTEGER PRIMARY KEY,
    path        TEXT NOT NULL UNIQUE,     -- absolute path at ingest time
    sha256      TEXT NOT NULL,            -- content hash: unchanged files are skipped
    size        INTEGER NOT NULL,         -- bytes
    format      TEXT NOT NULL,            -- reader: c3d, trc, bvh, csv, svc
    rate        REAL NOT NULL,            -- frames per second
    frames      INTEGER NOT NULL,
    points      INTEGER NOT NULL,         -- number of labelled points in the file
    units       TEXT NOT NULL,            -- units of the file (positions are stored in metres)
    notes       TEXT NOT NULL DEFAULT '', -- reader remarks, one per line
    ingested_at TEXT NOT NULL,            -- ISO 8601, UTC
    status      TEXT NOT NULL DEFAULT 'ok'
);
CREATE INDEX captures_sha256 ON captures (sha256);

-- A track: the end-effector samples DPPLA compressed. Its name is what commands accept.
CREATE TABLE tracks (
    id          INTEGER PRIMARY KEY,
    capture_id  INTEGER NOT NULL REFERENCES captures (id) ON DELETE CASCADE,
    name        TEXT NOT NULL UNIQUE,     -- clip name: stem (+ parents on clashes) + suffix
    suffix      TEXT NOT NULL,            -- '', '.R', '.L', '.part2', ...
    points      TEXT NOT NULL,            -- JSON list of the stacked point labels
    dims        INTEGER NOT NULL,         -- p = 3 * len(points)
    start_frame INTEGER NOT NULL,         -- first capture frame of the track
    frames      INTEGER NOT NULL,         -- n
    rate        REAL NOT NULL,            -- Hz
    start_time  REAL NOT NULL,            -- seconds, capture time of the first frame
    compression REAL,                     -- requested rate rho, or NULL with a tolerance
    tolerance   REAL,                     -- requested RMS bound in metres, or NULL
    band        INTEGER NOT NULL,         -- longest segment, samples
    n_targets   INTEGER NOT NULL,         -- K
    sse         REAL NOT NULL,            -- m^2
    rms         REAL NOT NULL,            -- m
    solver      TEXT NOT NULL,
    filled      INTEGER NOT NULL          -- frames filled by interpolation across gaps
);
CREATE INDEX tracks_capture ON tracks (capture_id);

-- The DPPLA targets of a track, in order.
CREATE TABLE targets (
    track_id    INTEGER NOT NULL REFERENCES tracks (id) ON DELETE CASCADE,
    ord         INTEGER NOT NULL,         -- 0 .. K-1
    frame       INTEGER NOT NULL,         -- sample index within the track
    time        REAL NOT NULL,            -- seconds
    coords      BLOB NOT NULL,            -- p float64 little-endian, metres
    PRIMARY KEY (track_id, ord)
) WITHOUT ROWID;

-- The raw track samples, so analysis and re-compression need no source file.
CREATE TABLE samples (
    track_id    INTEGER PRIMARY KEY REFERENCES tracks (id) ON DELETE CASCADE,
    data        BLOB NOT NULL,            -- (frames, dims) float32 little-endian, metres
    filled      BLOB NOT NULL             -- (frames,) uint8: 1 where interpolated
);
