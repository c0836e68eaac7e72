"""``check``: verify that a store is whole, and rebuild what can be rebuilt.

The checks: SQLite's own ``integrity_check`` and foreign keys, the schema version, and for
every clip that its targets, samples and descriptors are all there and agree with its row;
then that each index file beside the database holds exactly the stored descriptors. A
missing or stale index file is a note, not a problem: it is a cache that the next query
rebuilds (a crash between a commit and the index write leaves one). ``repair=True``
recomputes descriptors from the stored targets and rebuilds the index files; what it
cannot rebuild (a clip without samples or targets) is reported, never silently dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mdb.retrieval.descriptors import PATH_POINTS, stored_options
from mdb.store import SCHEMA_VERSION, Store


@dataclass
class CheckReport:
    """What ``check`` found: ``problems`` before repair, ``repaired`` and ``unrepaired``."""

    clips: int = 0
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # harmless: e.g. a stale index file
    repaired: list[str] = field(default_factory=list)
    unrepaired: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Nothing wrong now: no problem found, or every one repaired."""
        return not self.problems or (bool(self.repaired) and not self.unrepaired)

    def to_json(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "clips": self.clips,
            "problems": self.problems,
            "repaired": self.repaired,
            "unrepaired": self.unrepaired,
        }


def check(store: Store, *, repair: bool = False) -> CheckReport:
    """Verify ``store``; with ``repair``, rebuild descriptors and index files as needed."""
    report = CheckReport()
    _check_sqlite(store, report)
    broken, stale = _check_clips(store, report)
    index_ok = _check_indexes(store, report)
    if repair and (report.problems or not all(index_ok.values())):
        _repair(store, report, broken, stale, index_ok)
    return report


def _check_sqlite(store: Store, report: CheckReport) -> None:
    """SQLite's integrity and foreign-key checks, and the schema version."""
    conn = store.conn
    for (line,) in conn.execute("PRAGMA integrity_check"):
        if line != "ok":
            report.problems.append(f"sqlite integrity: {line}")
    for row in conn.execute("PRAGMA foreign_key_check"):
        report.problems.append(f"foreign key: {row[0]} row {row[1]} points to a missing {row[2]}")
    version = conn.execute("PRAGMA user_version").fetchone()[0]
    if version != SCHEMA_VERSION:
        report.problems.append(f"schema version {version}, expected {SCHEMA_VERSION}")


def _check_clips(store: Store, report: CheckReport) -> tuple[list[str], bool]:
    """Every clip's targets, samples and descriptors against its row.

    Returns:
        The clips whose own data is damaged (not rebuildable), and whether descriptors are
        missing or inconsistent (rebuildable from the targets).
    """
    conn = store.conn
    broken: list[str] = []
    stale = False
    rows = conn.execute(
        """SELECT t.id, t.name, t.frames, t.dims, t.n_targets,
                  (SELECT COUNT(*) FROM targets g WHERE g.track_id = t.id),
                  (SELECT MIN(frame) FROM targets g WHERE g.track_id = t.id),
                  (SELECT MAX(frame) FROM targets g WHERE g.track_id = t.id),
                  (SELECT LENGTH(data) FROM samples s WHERE s.track_id = t.id),
                  (SELECT COUNT(*) FROM descriptors d WHERE d.track_id = t.id AND kind = 'clip')
           FROM tracks t ORDER BY t.name"""
    ).fetchall()
    report.clips = len(rows)
    old = conn.execute("SELECT COUNT(*) FROM tracks WHERE frame = 'world' AND frame_note = ''")
    n_old = int(old.fetchone()[0])
    if n_old:
        report.notes.append(
            f"{n_old} clip(s) stored before body frames (schema 5) are in the room's frame: "
            "ingest their files again (`mdb ingest PATH`) to bring them into the body frame"
        )
    no_path, other_size = conn.execute(
        "SELECT COALESCE(SUM(path IS NULL), 0), COALESCE(SUM(length(path) != ?), 0) "
        "FROM descriptors WHERE kind = 'clip'",
        (PATH_POINTS * 3 * 4,),  # (points, 3) float32
    ).fetchone()
    if no_path:
        report.notes.append(
            f"{no_path} clip descriptor(s) stored before schema 6 have no re-rank path, so "
            "queries read those clips' targets instead: `mdb reindex` adds the paths"
        )
    if other_size:
        report.notes.append(
            f"{other_size} clip descriptor(s) keep a re-rank path of another length than the "
            f"{PATH_POINTS} points the re-rank compares (stored by an earlier mdb), so queries "
            "read those clips' targets instead: `mdb reindex` writes the paths anew"
        )
    for _, name, frames, dims, k, n_t, first, last, blob, n_clip in rows:
        if n_t != k or first != 0 or last != frames - 1:
            broken.append(name)
            report.problems.append(
                f"{name}: {n_t} targets stored, {k} expected (frames {first}..{last} of {frames})"
            )
        if blob != frames * dims * 4:
            broken.append(name)
            report.problems.append(f"{name}: samples missing or of the wrong size")
        if n_clip != 1:
            stale = True
            report.problems.append(f"{name}: {n_clip} clip descriptors, expected 1")
    dim = stored_options(store).dim
    bad_dim = conn.execute(
        "SELECT COUNT(*) FROM descriptors WHERE LENGTH(vector) != ?", (4 * dim,)
    ).fetchone()[0]
    if bad_dim:
        stale = True
        report.problems.append(f"{bad_dim} descriptors of the wrong length (expected {dim})")
    return broken, stale


def _check_indexes(store: Store, report: CheckReport) -> dict[str, bool]:
    """Whether each index file beside the database holds exactly the stored descriptors."""
    from mdb.retrieval import index as mindex

    dim = stored_options(store).dim
    generation = store.generation()
    index_ok: dict[str, bool] = {}
    for kind in mindex.KINDS:
        got = mindex.read_index(
            mindex.index_path(store.path, kind), generation, store.identity(), dim
        )
        if isinstance(got, str):
            # a cache behind the database (e.g. after a crash): queries rebuild it
            index_ok[kind] = False
            report.notes.append(f"{kind} index: {got}; the next query rebuilds it")
            continue
        index, _ = got
        ids, _ = store.vectors(kind, dim)
        held = mindex.held_ids(index)
        index_ok[kind] = np.array_equal(np.sort(held), ids)
        if not index_ok[kind]:
            report.problems.append(
                f"{kind} index: holds {len(held)} vectors, the database {len(ids)}"
                + ("" if len(held) != len(ids) else ", with other ids")
            )
    return index_ok


def _repair(
    store: Store, report: CheckReport, broken: list[str], stale: bool, index_ok: dict[str, bool]
) -> None:
    """Rebuild what can be rebuilt; report what cannot."""
    from mdb.retrieval import index as mindex

    if broken:
        report.unrepaired += [
            f"{n}: targets or samples damaged; ingest its file again" for n in sorted(set(broken))
        ]
    if stale:
        mindex.reindex(store)
        report.repaired.append("descriptors recomputed from the stored targets")
        report.repaired.append("index files rebuilt")
    elif not all(index_ok.values()):
        for kind, ok in index_ok.items():
            if not ok:
                mindex.load(store, kind, rebuild=True)
                report.repaired.append(f"{kind} index rebuilt")
    integrity = [p for p in report.problems if p.startswith(("sqlite", "foreign", "schema"))]
    report.unrepaired += [f"{p} (restore a backup)" for p in integrity]
