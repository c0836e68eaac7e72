"""The SQLite store: typed reads and writes of captures, tracks, targets and samples.

No algorithm lives here. Each capture is written in one transaction, so a crash leaves
either the whole capture or none of it.
"""

from __future__ import annotations

import difflib
import json
import os
import sqlite3
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path, PurePath
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from mdb.errors import StoreError, UnknownClipError
from mdb.store.migrations import migrate
from mdb.targets import TargetPath, target_times


@dataclass(frozen=True)
class CaptureInfo:
    """What the store keeps about a capture file (positions are not kept, tracks are).

    ``vertical`` is the axis that points up in its coordinates (``"x"``, ``"y"``, ``"z"``).
    """

    path: str
    sha256: str
    size: int
    format: str
    rate: float
    frames: int
    points: int
    units: str
    notes: tuple[str, ...] = ()
    vertical: str = "z"
    options: str = ""  # the ingest options fingerprint (JSON), "" when unknown


class Descriptor(Protocol):
    """What the store keeps of one descriptor vector (``mdb.retrieval.descriptors.Descriptor``
    is one): the kind (``"clip"`` or ``"segment"``), the window duration class (s, None for a
    clip), the span it covers (s), the vector ``(dim,)`` float32 and, for a clip, the
    re-rank path ``(m, 3)`` float32 (m) or None."""

    @property
    def kind(self) -> str: ...
    @property
    def duration(self) -> float | None: ...
    @property
    def start(self) -> float: ...
    @property
    def end(self) -> float: ...
    @property
    def vector(self) -> NDArray[np.float32]: ...
    @property
    def path(self) -> NDArray[np.float32] | None: ...


@dataclass(frozen=True, eq=False)
class TrackRecord:
    """A track and its DPPLA approximation, ready to be written.

    Attributes:
        suffix: name suffix within the capture (``""``, ``".R"``, ``".part2"``).
        points: the stacked labels.
        start_frame: first capture frame of the track.
        rate: Hz.
        start_time: seconds.
        samples: ``(n, p)`` float64, metres.
        filled: ``(n,)`` bool.
        indices: ``(K,)`` int64 target frames within the track.
        compression / tolerance: what was asked (one of them is None).
        band, sse (m^2), solver: from the approximation.
        found: how the points were chosen ("convention: RWRA+RWRB", "skeleton: ...").
        frame, frame_note, up: the track's frame (``"body"`` or ``"world"``), how it was made
            or why the room's, and the room's vertical with its sign (``mdb.capture.Track``).
        extras: named ``(n, q)`` series kept with the samples (``track_points``).
    """

    suffix: str
    points: tuple[str, ...]
    start_frame: int
    rate: float
    start_time: float
    samples: NDArray[np.float64]
    filled: NDArray[np.bool_]
    indices: NDArray[np.int64]
    compression: float | None
    tolerance: float | None
    band: int
    sse: float
    solver: str
    descriptors: Sequence[Descriptor] = ()
    found: str = ""
    frame: str = "world"
    frame_note: str = ""
    up: str = ""
    extras: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)


@dataclass(frozen=True)
class Clip:
    """One row of ``mdb ls``: a stored track with its capture."""

    name: str
    path: str
    format: str
    frames: int
    rate: float
    n_targets: int
    rms: float  # metres
    points: tuple[str, ...]
    band: int
    compression: float | None
    tolerance: float | None
    start_time: float
    solver: str
    filled: int
    track_id: int
    dims: int  # p, the number of columns of the samples
    room_vertical: str  # the capture's vertical axis in the room, "x", "y" or "z"
    found: str = ""  # how the points were chosen ("convention: RWRA+RWRB"); "" if unknown
    frame: str = "world"  # "body" or "world": the frame of the samples and targets
    frame_note: str = ""  # how the body frame was made, or why the track is in the room's
    up: str = ""  # the capture's vertical in the room with its sign ("+z"), "" if unknown

    @property
    def vertical(self) -> str:
        """The vertical axis of the clip's samples: ``"z"`` in the body frame (its z is up),
        else the room's (``room_vertical``)."""
        return "z" if self.frame == "body" else self.room_vertical

    @property
    def duration(self) -> float:
        """Seconds from first to last frame."""
        return (self.frames - 1) / self.rate


@dataclass(frozen=True, eq=False)
class ClipData:
    """A clip with its samples and targets loaded.

    Attributes:
        clip: the metadata.
        times: ``(n,)`` float64 seconds.
        samples: ``(n, p)`` float64 metres (stored as float32).
        filled: ``(n,)`` bool.
        target_frames: ``(K,)`` int64 indices into ``samples``.
        targets: ``(K, p)`` float64 metres.
    """

    clip: Clip
    times: NDArray[np.float64]
    samples: NDArray[np.float64]
    filled: NDArray[np.bool_]
    target_frames: NDArray[np.int64]
    targets: NDArray[np.float64]


_CLIP_COLUMNS = """t.name, c.path, c.format, t.frames, t.rate, t.n_targets, t.rms, t.points,
    t.band, t.compression, t.tolerance, t.start_time, t.solver, t.filled, t.id, t.dims,
    c.vertical, t.found, t.frame, t.frame_note, t.up"""


def to_db(text: str) -> str | bytes:
    """Text for SQLite: as is, or, for a name holding bytes that are not UTF-8 (a POSIX file
    name may), those exact bytes as a BLOB, so that nothing is lost or altered."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return os.fsencode(text)
    return text


def from_db(value: str | bytes) -> str:
    """The inverse of :func:`to_db`."""
    return os.fsdecode(value) if isinstance(value, bytes) else value


def _insert_descriptors(
    conn: sqlite3.Connection, track_id: int | None, descriptors: Sequence[Descriptor]
) -> None:
    conn.executemany(
        "INSERT INTO descriptors (track_id, kind, duration, start, end, vector, path) "
        "VALUES (?, ?, ?, ?, ?, ?, ?)",
        (
            (
                track_id,
                d.kind,
                d.duration,
                d.start,
                d.end,
                np.ascontiguousarray(d.vector, dtype="<f4").tobytes(),
                None if d.path is None else np.ascontiguousarray(d.path, dtype="<f4").tobytes(),
            )
            for d in descriptors
        ),
    )


def _clip(row: sqlite3.Row) -> Clip:
    values = list(row)
    values[0], values[1] = from_db(values[0]), from_db(values[1])
    values[7] = tuple(json.loads(values[7]))
    return Clip(*values)


def _target_path(rows: Sequence[Sequence[Any]], dims: int) -> TargetPath:
    """Targets from their rows ``(time, coords blob)`` in order: one copy of the blobs, not
    one array per target."""
    times = np.array([r[0] for r in rows], dtype=np.float64)
    blob = b"".join([r[1] for r in rows])
    coords = np.frombuffer(blob, dtype="<f8").astype(np.float64).reshape(len(rows), dims)
    return TargetPath(times, coords)


def _until_unlocked(step: Callable[[], None], timeout: float) -> None:
    """Run ``step``, again while SQLite answers "database is locked", for up to ``timeout``
    seconds. Two processes opening a new database at once (two ``mdb ingest`` started
    together) made one fail at once in one race of five to ten: switching the journal to WAL
    does not wait on SQLite's busy handler."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            step()
            return
        except sqlite3.OperationalError as exc:
            if "locked" not in str(exc) or time.monotonic() >= deadline:
                raise
            time.sleep(0.01)


class Store:
    """An open mdb database. Use :func:`open_store` (or ``Store(path)``) as a context manager."""

    def __init__(self, path: Path | str, *, timeout: float = 30.0) -> None:
        self.path = Path(path)
        where = str(self.path)
        try:
            self.conn = sqlite3.connect(
                where, timeout=timeout, isolation_level=None, check_same_thread=False
            )
        except sqlite3.Error as exc:
            raise StoreError(f"{where}: cannot open the database ({exc})") from None
        try:
            self.conn.row_factory = sqlite3.Row
            self.conn.execute("PRAGMA foreign_keys = ON")
            _until_unlocked(lambda: self._set_up(where), timeout)
        except sqlite3.Error as exc:
            self.conn.close()
            if isinstance(exc, sqlite3.OperationalError):  # a full disk, no permission, a lock
                raise StoreError(f"{where}: cannot open the database ({exc})") from None
            raise StoreError(f"{where}: not a usable mdb database ({exc})") from None
        except BaseException:
            self.conn.close()
            raise

    def _set_up(self, where: str) -> None:
        if where != ":memory:":
            self.conn.execute("PRAGMA journal_mode = WAL")
        self.conn.execute("PRAGMA synchronous = NORMAL")
        migrate(self.conn, where)

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """A write transaction (``BEGIN IMMEDIATE``): all or nothing."""
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            yield self.conn
            self.conn.execute("COMMIT")
        except BaseException:
            if self.conn.in_transaction:  # SQLite ends it itself on some errors (SQLITE_FULL)
                self.conn.execute("ROLLBACK")
            raise

    @contextmanager
    def snapshot(self) -> Iterator[sqlite3.Connection]:
        """A read transaction: every read inside sees one consistent state of the database."""
        if self.conn.in_transaction:  # already inside one
            yield self.conn
            return
        self.conn.execute("BEGIN DEFERRED")
        try:
            yield self.conn
        finally:
            self.conn.execute("COMMIT")

    # -- captures ---------------------------------------------------------------------------

    def capture_hash(self, path: str) -> str | None:
        row = self.conn.execute(
            "SELECT sha256 FROM captures WHERE path = ?", (to_db(path),)
        ).fetchone()
        return None if row is None else str(row[0])

    def capture_notes(self, path: str) -> tuple[str, ...]:
        """What the reader noted about the capture at ``path`` (one note per line stored)."""
        row = self.conn.execute(
            "SELECT notes FROM captures WHERE path = ?", (to_db(path),)
        ).fetchone()
        return () if row is None or not row[0] else tuple(str(row[0]).splitlines())

    def path_with_hash(self, sha256: str) -> str | None:
        """A stored capture path with this content, if any."""
        row = self.conn.execute(
            "SELECT path FROM captures WHERE sha256 = ? LIMIT 1", (sha256,)
        ).fetchone()
        return None if row is None else from_db(row[0])

    def captures_with_hash(self, sha256: str) -> list[tuple[str, str]]:
        """``(path, options fingerprint)`` of every stored capture with this content."""
        rows = self.conn.execute(
            "SELECT path, options FROM captures WHERE sha256 = ? ORDER BY id", (sha256,)
        ).fetchall()
        return [(from_db(r[0]), str(r[1])) for r in rows]

    def capture_names(self) -> dict[PurePath, str]:
        """Base clip name (without track suffix) of every stored capture, by path."""
        rows = self.conn.execute(
            """SELECT c.path, t.name, t.suffix FROM captures c JOIN tracks t
               ON t.capture_id = c.id GROUP BY c.id"""
        )
        out = {}
        for p, n, s in rows:
            name = from_db(n)
            out[PurePath(from_db(p))] = name[: len(name) - len(s)] if s else name
        return out

    def write_capture(self, info: CaptureInfo, name: str, tracks: Sequence[TrackRecord]) -> None:
        """Store a capture and its tracks in one transaction, replacing any at the same path."""
        now = datetime.now(UTC).isoformat(timespec="seconds")
        with self.transaction() as conn:
            conn.execute("DELETE FROM captures WHERE path = ?", (to_db(info.path),))
            cur = conn.execute(
                """INSERT INTO captures (path, sha256, size, format, rate, frames, points,
                   units, notes, ingested_at, vertical, options)
                   VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)""",
                (
                    to_db(info.path),
                    info.sha256,
                    info.size,
                    info.format,
                    info.rate,
                    info.frames,
                    info.points,
                    info.units,
                    to_db("\n".join(info.notes)),
                    now,
                    info.vertical,
                    info.options,
                ),
            )
            capture_id = cur.lastrowid
            for tr in tracks:
                self._write_track(conn, capture_id, name + tr.suffix, tr)

    @staticmethod
    def _write_track(
        conn: sqlite3.Connection, capture_id: int | None, name: str, tr: TrackRecord
    ) -> None:
        n, p = tr.samples.shape
        rms = float(np.sqrt(tr.sse / n))
        try:
            cur = conn.execute(
                """INSERT INTO tracks (capture_id, name, suffix, points, dims, start_frame,
                   frames, rate, start_time, compression, tolerance, band, n_targets, sse,
                   rms, solver, filled, found, frame, frame_note, up)
                   VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)""",
                (
                    capture_id,
                    to_db(name),
                    tr.suffix,
                    json.dumps(list(tr.points)),
                    p,
                    tr.start_frame,
                    n,
                    tr.rate,
                    tr.start_time,
                    tr.compression,
                    tr.tolerance,
                    tr.band,
                    len(tr.indices),
                    tr.sse,
                    rms,
                    tr.solver,
                    int(tr.filled.sum()),
                    tr.found,
                    tr.frame,
                    tr.frame_note,
                    tr.up,
                ),
            )
        except sqlite3.IntegrityError:
            raise StoreError(f"clip name {name!r} is already taken") from None
        track_id = cur.lastrowid
        pts = np.ascontiguousarray(tr.samples[tr.indices], dtype="<f8")
        times = target_times(tr.start_time, tr.indices, tr.rate)
        conn.executemany(
            "INSERT INTO targets (track_id, ord, frame, time, coords) VALUES (?, ?, ?, ?, ?)",
            (
                (track_id, i, int(f), float(t), pts[i].tobytes())
                for i, (f, t) in enumerate(zip(tr.indices, times, strict=True))
            ),
        )
        _insert_descriptors(conn, track_id, tr.descriptors)
        conn.execute(
            "INSERT INTO samples (track_id, data, filled) VALUES (?, ?, ?)",
            (
                track_id,
                np.ascontiguousarray(tr.samples, dtype="<f4").tobytes(),
                tr.filled.astype(np.uint8).tobytes(),
            ),
        )
        conn.executemany(
            "INSERT INTO track_points (track_id, name, data) VALUES (?, ?, ?)",
            (
                (track_id, key, np.ascontiguousarray(value, dtype="<f4").tobytes())
                for key, value in tr.extras.items()
            ),
        )

    # -- clips ------------------------------------------------------------------------------

    def usual_compression(self) -> tuple[float | None, float | None]:
        """The (compression rate, RMS tolerance in m) that most stored tracks were made with;
        ``(None, None)`` in an empty database."""
        row = self.conn.execute(
            "SELECT compression, tolerance FROM tracks GROUP BY compression, tolerance "
            "ORDER BY COUNT(*) DESC, compression, tolerance LIMIT 1"
        ).fetchone()
        return (None, None) if row is None else (row[0], row[1])

    def usual_ingest_options(self) -> dict[str, Any]:
        """The ingest options (``IngestOptions.fingerprint``, as plain data) that most stored
        captures were made with; ``{}`` in an empty database or one from before they were
        recorded."""
        row = self.conn.execute(
            "SELECT options FROM captures GROUP BY options ORDER BY COUNT(*) DESC, options LIMIT 1"
        ).fetchone()
        if row is None or not row[0]:
            return {}
        try:
            made = json.loads(row[0])
        except (TypeError, ValueError):
            return {}
        return made if isinstance(made, dict) else {}

    def clips(self) -> list[Clip]:
        """Every stored clip, by name."""
        rows = self.conn.execute(
            f"SELECT {_CLIP_COLUMNS} FROM tracks t JOIN captures c ON c.id = t.capture_id "
            "ORDER BY t.name"
        )
        return [_clip(r) for r in rows]

    def names(self) -> list[str]:
        return [from_db(r[0]) for r in self.conn.execute("SELECT name FROM tracks ORDER BY name")]

    def clip(self, name: str) -> Clip:
        """The clip called ``name``; an unknown name suggests the closest ones."""
        row = self.conn.execute(
            f"SELECT {_CLIP_COLUMNS} FROM tracks t JOIN captures c ON c.id = t.capture_id "
            "WHERE t.name = ?",
            (to_db(name),),
        ).fetchone()
        if row is None:
            raise UnknownClipError(self._unknown(name))
        return _clip(row)

    def _unknown(self, name: str) -> str:
        names = self.names()
        close = difflib.get_close_matches(name, names, n=3, cutoff=0.5)
        if not names:
            return f"no clip {name!r}: the database {self.path} is empty"
        hint = f"; did you mean {', '.join(close)}?" if close else "; see `mdb ls`"
        return f"no clip {name!r}{hint}"

    def clip_data(self, name: str) -> ClipData:
        """A clip with its samples and targets."""
        clip = self.clip(name)
        row = self.conn.execute(
            "SELECT data, filled FROM samples WHERE track_id = ?", (clip.track_id,)
        ).fetchone()
        if row is None:
            raise StoreError(f"clip {name!r} has no samples: run `mdb ingest` again")
        p = clip.dims
        samples = np.frombuffer(row[0], dtype="<f4").astype(np.float64).reshape(-1, p)
        filled = np.frombuffer(row[1], dtype=np.uint8).astype(bool)
        trows = self.conn.execute(
            "SELECT frame, coords FROM targets WHERE track_id = ? ORDER BY ord",
            (clip.track_id,),
        ).fetchall()
        frames = np.array([r[0] for r in trows], dtype=np.int64)
        targets = np.array([np.frombuffer(r[1], dtype="<f8") for r in trows]).reshape(-1, p)
        times = clip.start_time + np.arange(clip.frames) / clip.rate
        return ClipData(clip, times, samples, filled, frames, targets)

    # -- descriptors ------------------------------------------------------------------------

    def generation(self) -> int:
        """A counter that changes whenever any descriptor is added or removed."""
        return int(
            self.conn.execute("SELECT value FROM meta WHERE key = 'generation'").fetchone()[0]
        )

    def identity(self) -> str:
        """A random id given to this database once: index files name the database they
        belong to, so a file left beside a new database of the same name is never trusted."""
        row = self.conn.execute("SELECT value FROM meta WHERE key = 'store_id'").fetchone()
        if row is None:
            import uuid

            with self.transaction() as conn:
                conn.execute(
                    "INSERT OR IGNORE INTO meta (key, value) VALUES ('store_id', ?)",
                    (uuid.uuid4().hex,),
                )
            row = self.conn.execute("SELECT value FROM meta WHERE key = 'store_id'").fetchone()
        return str(row[0])

    def descriptor_settings(self) -> dict[str, Any] | None:
        """The descriptor options the stored descriptors were computed with, as recorded
        (plain data: ``mdb.retrieval.descriptors.stored_options`` makes them options), or
        None when none are recorded yet."""
        row = self.conn.execute(
            "SELECT value FROM meta WHERE key = 'descriptor_options'"
        ).fetchone()
        return None if row is None else dict(json.loads(row[0]))

    def keep_descriptor_settings(self, settings: dict[str, Any]) -> dict[str, Any]:
        """Record ``settings`` as the descriptor options, if none are recorded yet, and return
        those recorded.

        Ingest calls it before the first descriptors are written, so that a later change of
        mdb's defaults never mixes two kinds of descriptors in one database.
        """
        with self.transaction() as conn:
            conn.execute(
                "INSERT OR IGNORE INTO meta (key, value) VALUES ('descriptor_options', ?)",
                (json.dumps(settings),),
            )
        kept = self.descriptor_settings()
        return settings if kept is None else kept

    def vectors(self, kind: str, dim: int) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
        """Ids ``(N,)`` and vectors ``(N, dim)`` of every descriptor of ``kind``."""
        rows = self.conn.execute(
            "SELECT id, vector FROM descriptors WHERE kind = ? ORDER BY id", (kind,)
        ).fetchall()
        ids = np.array([r[0] for r in rows], dtype=np.int64)
        if not rows:
            return ids, np.zeros((0, dim), np.float32)
        # one buffer for all the rows: a third of the time of one array per row
        joined = np.frombuffer(b"".join(r[1] for r in rows), dtype="<f4")
        return ids, joined.reshape(len(rows), -1).astype(np.float32)

    def clip_vector(self, name: str) -> NDArray[np.float32]:
        """The whole-clip descriptor of ``name``."""
        clip = self.clip(name)
        row = self.conn.execute(
            "SELECT vector FROM descriptors WHERE track_id = ? AND kind = 'clip'",
            (clip.track_id,),
        ).fetchone()
        if row is None:
            raise StoreError(f"clip {name!r} has no descriptor: run `mdb reindex`")
        return np.frombuffer(row[0], dtype="<f4").copy()

    def descriptor_rows(self, ids: Sequence[int]) -> dict[int, DescriptorRow]:
        """Clip name, span and re-rank path of each descriptor id (unknown ids are left
        out)."""
        out: dict[int, DescriptorRow] = {}
        for r in _select_in(
            self.conn,
            "SELECT d.id, t.name, d.kind, d.start, d.end, d.path FROM descriptors d "
            "JOIN tracks t ON t.id = d.track_id WHERE d.id IN ({marks})",
            [int(i) for i in ids],
        ):
            path = None if r[5] is None else np.frombuffer(r[5], dtype="<f4").reshape(-1, 3)
            out[int(r[0])] = DescriptorRow(int(r[0]), from_db(r[1]), r[2], r[3], r[4], path)
        return out

    def track_points(self, name: str) -> dict[str, NDArray[np.float64]]:
        """The named series kept with a clip (see ``schemas/store-5.sql``): ``(frames, q)``
        float64 metres each, NaN where missing; empty for clips stored before version 5."""
        clip = self.clip(name)
        rows = self.conn.execute(
            "SELECT name, data FROM track_points WHERE track_id = ? ORDER BY name",
            (clip.track_id,),
        ).fetchall()
        return {
            str(r[0]): np.frombuffer(r[1], dtype="<f4").astype(np.float64).reshape(clip.frames, -1)
            for r in rows
        }

    def targets_of(self, name: str) -> TargetPath:
        """The targets of a clip: times ``(K,)`` (s) and positions ``(K, p)`` (m)."""
        clip = self.clip(name)
        rows = self.conn.execute(
            "SELECT time, coords FROM targets WHERE track_id = ? ORDER BY ord",
            (clip.track_id,),
        ).fetchall()
        return _target_path(rows, clip.dims)

    def targets_many(self, names: Sequence[str]) -> dict[str, TargetPath]:
        """:meth:`targets_of` for several clips in one read (unknown names are left out)."""
        tracks = {c.track_id: c for c in clips_named(self, names)}
        rows: dict[int, list[tuple[float, bytes]]] = {t: [] for t in tracks}
        for r in _select_in(
            self.conn,
            "SELECT track_id, time, coords FROM targets WHERE track_id IN ({marks}) "
            "ORDER BY track_id, ord",
            list(tracks),
        ):
            rows[r[0]].append((r[1], r[2]))
        return {tracks[t].name: _target_path(got, tracks[t].dims) for t, got in rows.items()}

    def replace_descriptors(
        self, settings: dict[str, Any], by_track: Mapping[int, Sequence[Descriptor]]
    ) -> None:
        """Replace every descriptor (after a change of options, recorded as ``settings``), in
        one transaction."""
        with self.transaction() as conn:
            conn.execute("DELETE FROM descriptors")
            conn.execute(
                "INSERT OR REPLACE INTO meta (key, value) VALUES ('descriptor_options', ?)",
                (json.dumps(settings),),
            )
            for track_id, descs in by_track.items():
                _insert_descriptors(conn, track_id, descs)

    def remove(self, name: str) -> Clip:
        """Delete a clip; its capture goes too when it was the capture's last clip."""
        clip = self.clip(name)
        with self.transaction() as conn:
            cap = conn.execute(
                "SELECT capture_id FROM tracks WHERE id = ?", (clip.track_id,)
            ).fetchone()[0]
            conn.execute("DELETE FROM tracks WHERE id = ?", (clip.track_id,))
            left = conn.execute(
                "SELECT COUNT(*) FROM tracks WHERE capture_id = ?", (cap,)
            ).fetchone()[0]
            if not left:
                conn.execute("DELETE FROM captures WHERE id = ?", (cap,))
        return clip


@dataclass(frozen=True)
class DescriptorRow:
    """Where a descriptor comes from: its clip and the span it covers (seconds); ``path``:
    a clip descriptor's re-rank path ``(m, 3)`` float32 metres (None for segments, and for
    descriptors stored before schema version 6)."""

    id: int
    name: str
    kind: str
    start: float
    end: float
    path: NDArray[np.float32] | None = None


def open_store(path: Path | str) -> Store:
    """Open (creating and migrating as needed) the database at ``path``."""
    return Store(path)


# -- read-only access and listing (used by ``mdb serve``) -------------------------------------


def open_read_only(path: Path | str, *, timeout: float = 30.0) -> Store:
    """Open an existing database for reading only (SQLite ``mode=ro``).

    Nothing is created, migrated or written through the returned store: a write raises
    ``sqlite3.OperationalError``. It must exist and be at the current schema version with
    a store identity (any command that opens it for writing, e.g. ``mdb check``, does that).

    Raises:
        StoreError: no such file, not an mdb database, or an older schema.
    """
    from mdb.store.migrations import SCHEMA_VERSION

    where = Path(path)
    if not where.is_file():
        raise StoreError(f"{where}: no such database")
    try:
        conn = sqlite3.connect(
            _read_only_uri(where),
            uri=True,
            timeout=timeout,
            isolation_level=None,
            check_same_thread=False,
        )
        conn.row_factory = sqlite3.Row
        version = conn.execute("PRAGMA user_version").fetchone()[0]
        has_id = (
            version >= 2
            and conn.execute("SELECT 1 FROM meta WHERE key = 'store_id'").fetchone() is not None
        )
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"{where}: not a usable mdb database ({exc})") from None
    if version != SCHEMA_VERSION or not has_id:
        conn.close()
        raise StoreError(
            f"{where}: schema version {version} (this mdb reads {SCHEMA_VERSION})"
            + ("" if has_id else ", no store identity")
            + "; open it once with a command that writes, e.g. `mdb check`"
        )
    store = Store.__new__(Store)
    store.path = where
    store.conn = conn
    return store


def _read_only_uri(where: Path) -> str:
    from urllib.parse import quote

    return "file:" + quote(os.fsencode(where.resolve())) + "?mode=ro"


def ready_for_reading(path: Path | str) -> None:
    """Make sure ``path`` is an mdb database that :func:`open_read_only` can open: bring an
    older one to the current schema (and give it its identity) once, as any mdb command that
    writes would. A file that is not an mdb database (empty, or another program's SQLite) is
    refused, never migrated.

    Raises:
        StoreError: no such file, or not an mdb database.
    """
    from contextlib import closing

    where = Path(path)
    if not where.is_file():
        raise StoreError(f"{where}: no such database (create one with `mdb ingest`)")
    try:
        open_read_only(where).close()
        return
    except StoreError as exc:
        refused = exc
    try:
        with closing(sqlite3.connect(_read_only_uri(where), uri=True)) as conn:
            version = conn.execute("PRAGMA user_version").fetchone()[0]
    except sqlite3.DatabaseError:
        raise refused from None
    if version == 0:
        raise StoreError(f"{where}: not an mdb database (create one with `mdb ingest`)")
    with Store(where) as store:  # migrates; the identity is made on first ask
        store.identity()
    open_read_only(where).close()


def sort_key(name: str) -> tuple[int, bytes]:
    """Where ``name`` sorts in ``ORDER BY tracks.name``: SQLite puts every TEXT (by its
    UTF-8 bytes) before every BLOB (the names that are not UTF-8, see :func:`to_db`)."""
    value = to_db(name)
    return (1, value) if isinstance(value, bytes) else (0, value.encode("utf-8"))


class CatalogueRow(NamedTuple):
    """One clip in :func:`catalogue`: what the web page lists, filters and sorts by."""

    name: str
    format: str
    rate: float  # Hz
    path: str  # the capture file
    duration: float  # s, first frame to last
    targets: int
    rms: float  # m


def catalogue(store: Store) -> list[CatalogueRow]:
    """Name, capture format, rate, capture path, duration, targets and RMS error of every
    clip, in name order."""
    rows = store.conn.execute(
        "SELECT t.name, c.format, t.rate, c.path, t.frames, t.n_targets, t.rms FROM tracks t "
        "JOIN captures c ON c.id = t.capture_id"
    ).fetchall()
    out = [
        CatalogueRow(
            from_db(r[0]),
            str(r[1]),
            float(r[2]),
            from_db(r[3]),
            (int(r[4]) - 1) / float(r[2]),
            int(r[5]),
            float(r[6]),
        )
        for r in rows
    ]
    out.sort(key=lambda r: sort_key(r.name))
    return out


def clips_named(store: Store, names: Sequence[str]) -> list[Clip]:
    """The clips of ``names`` that exist, in the order given."""
    found: dict[str, Clip] = {}
    for r in _select_in(
        store.conn,
        f"SELECT {_CLIP_COLUMNS} FROM tracks t JOIN captures c ON c.id = t.capture_id "
        "WHERE t.name IN ({marks})",
        [to_db(n) for n in names],
    ):
        clip = _clip(r)
        found[clip.name] = clip
    return [found[n] for n in names if n in found]


def _select_in(
    conn: sqlite3.Connection, sql: str, values: Sequence[object], chunk: int = 500
) -> Iterator[sqlite3.Row]:
    """Rows of ``sql`` whose ``{marks}`` is filled with placeholders for ``values``, queried
    ``chunk`` values at a time (SQLite bounds the number of parameters)."""
    for at in range(0, len(values), chunk):
        part = values[at : at + chunk]
        yield from conn.execute(sql.replace("{marks}", ",".join("?" * len(part))), part)


def has_clip(store: Store, name: str) -> bool:
    """Whether a clip called ``name`` is stored (one index lookup)."""
    row = store.conn.execute("SELECT 1 FROM tracks WHERE name = ?", (to_db(name),)).fetchone()
    return row is not None


def neighbour_names(store: Store, name: str, n: int = 8) -> list[str]:
    """Up to ``2 n`` stored names next to where ``name`` would sort (cheap candidates for
    suggestions in a large store, where comparing with every name would take seconds)."""
    value = to_db(name)
    after = store.conn.execute(
        "SELECT name FROM tracks WHERE name >= ? ORDER BY name LIMIT ?", (value, n)
    ).fetchall()
    before = store.conn.execute(
        "SELECT name FROM tracks WHERE name < ? ORDER BY name DESC LIMIT ?", (value, n)
    ).fetchall()
    return [from_db(r[0]) for r in [*reversed(before), *after]]
