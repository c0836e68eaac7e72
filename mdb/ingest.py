"""The ingest pipeline: walk folders, parse and compress in worker processes, write SQLite.

Parsing and DPPLA run in workers; the SQLite writes stay in this process, one transaction
per capture, so an interrupted ingest leaves the store consistent and a rerun completes it.
"""

from __future__ import annotations

import hashlib
import logging
import os
import sqlite3
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, TypeAlias

from mdb.descriptors import DescriptorOptions
from mdb.dppla.solve import BandArg
from mdb.errors import MdbError, StoreError
from mdb.store import CaptureInfo, Store, TrackRecord, assign_names

log = logging.getLogger(__name__)

#: suffixes ``walk`` picks up, any case
INGEST_SUFFIXES = (".c3d", ".trc", ".bvh", ".csv")


@dataclass(frozen=True)
class IngestOptions:
    """How captures become tracks and targets.

    Attributes:
        rate: DPPLA compression rate rho (ignored when ``tolerance`` is given).
        tolerance: RMS bound in metres: the fewest targets within it.
        band: the DPPLA band (None: the paper's; "auto": widened; or samples).
        markers: explicit point labels to stack into one track.
        effector: "right", "left" or "both" wrists when ``markers`` is empty.
        max_gap: seconds; shorter gaps are interpolated, longer ones split the track.
        units: units of files that do not say (C3D without POINT:UNITS, BVH, CSV).
        frame_rate: Hz, for CSV files without a time column.
        workers: worker processes (None: the number of cores).
        max_frames: refuse captures with more frames than this (a resource ceiling).
    """

    rate: float = 0.85
    tolerance: float | None = None
    band: BandArg = None
    markers: tuple[str, ...] = ()
    effector: str = "right"
    max_gap: float = 0.1
    units: str | None = None
    frame_rate: float | None = None
    workers: int | None = None
    max_frames: int = 2_000_000


#: one file to process: its path as given (absolute), SHA-256 hex digest, size in bytes
WorkItem: TypeAlias = tuple[str, str, int]
#: what processing one file gives: the capture and its tracks, or a one-line error naming it
Result: TypeAlias = tuple[CaptureInfo, list[TrackRecord]] | str
#: writes one file's result to the store (and counts it in the summary)
Recorder: TypeAlias = Callable[[str, Result], None]


class Runner(Protocol):
    """Where the files of an ingest are processed: worker processes here, or a cluster.

    A runner calls ``record(path, result)`` exactly once for every item of ``todo``, from
    the calling thread, in input order, where ``result`` is what :func:`_safe_process` gives
    for that item (or a one-line error naming the path when the item was lost with its
    worker). It never writes the store itself: ``record`` does, one transaction per capture.
    """

    def __call__(
        self,
        todo: list[WorkItem],
        options: IngestOptions,
        describe: DescriptorOptions,
        record: Recorder,
    ) -> None: ...


@dataclass(frozen=True)
class Failure:
    path: str
    error: str


@dataclass
class IngestSummary:
    """What an ingest did. ``frames`` counts the frames of the ingested captures."""

    ingested: list[str] = field(default_factory=list)
    unchanged: list[str] = field(default_factory=list)
    failed: list[Failure] = field(default_factory=list)
    clips: list[str] = field(default_factory=list)
    frames: int = 0
    seconds: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` form, described by ``schemas/ingest.schema.json``."""
        return {
            "ingested": self.ingested,
            "unchanged": self.unchanged,
            "failed": [{"path": f.path, "error": f.error} for f in self.failed],
            "clips": self.clips,
            "frames": self.frames,
            "seconds": round(self.seconds, 3),
        }


def walk(paths: Iterable[Path | str]) -> list[Path]:
    """Capture files under ``paths`` (files or folders, recursively), sorted, no duplicates.

    Symbolic links to folders are followed once: a folder already visited (by device and
    inode) is not entered again, so link loops end.
    """
    found: set[Path] = set()
    seen_dirs: set[tuple[int, int]] = set()
    for top in map(Path, paths):
        if top.is_file():
            found.add(top.absolute())
            continue
        if not top.is_dir():
            raise MdbError(f"{top}: no such file or folder")
        for root, dirs, files in os.walk(top, followlinks=True):
            st = os.stat(root)
            if (st.st_dev, st.st_ino) in seen_dirs:
                dirs[:] = []
                continue
            seen_dirs.add((st.st_dev, st.st_ino))
            dirs.sort()
            for f in files:
                if f.lower().endswith(INGEST_SUFFIXES):
                    found.add((Path(root) / f).absolute())
    return sorted(found)


def file_hash(path: Path) -> tuple[str, int]:
    """SHA-256 hex digest and size in bytes of a file."""
    h = hashlib.sha256()
    size = 0
    with path.open("rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
            size += len(chunk)
    return h.hexdigest(), size


def process_file(
    path: str,
    sha256: str,
    size: int,
    options: IngestOptions,
    describe: DescriptorOptions | None = None,
) -> tuple[CaptureInfo, list[TrackRecord]]:
    """Read one capture, pick its tracks, compress and describe each: runs in a worker."""
    from mdb.capture import extract_tracks, read_capture, read_capture_isolated
    from mdb.descriptors import track_descriptors
    from mdb.dppla import approximate

    p = Path(path)
    # ezc3d can crash the process on hostile files: parse C3D in a child of the worker
    reader = read_capture_isolated if p.suffix.lower() == ".c3d" else read_capture
    capture = reader(p, units=options.units, rate=options.frame_rate, max_frames=options.max_frames)
    tracks = extract_tracks(
        capture,
        markers=list(options.markers) or None,
        effector=options.effector,
        max_gap=options.max_gap,
    )
    records = []
    for tr in tracks:
        if options.tolerance is not None:
            a = approximate(tr.samples, tolerance=options.tolerance, band=options.band)
        else:
            a = approximate(tr.samples, rate=options.rate, band=options.band)
        times = float(tr.times[0]) + a.indices / tr.rate  # as the store keeps them
        records.append(
            TrackRecord(
                suffix=tr.suffix,
                points=tr.points,
                start_frame=tr.start_frame,
                rate=tr.rate,
                start_time=float(tr.times[0]),
                samples=tr.samples,
                filled=tr.filled,
                indices=a.indices,
                compression=None if options.tolerance is not None else options.rate,
                tolerance=options.tolerance,
                band=a.band,
                sse=a.sse,
                solver=a.solver,
                descriptors=track_descriptors(times, a.points, describe),
            )
        )
    info = CaptureInfo(
        path=path,
        sha256=sha256,
        size=size,
        format=capture.format,
        rate=capture.rate,
        frames=capture.n_frames,
        points=capture.n_points,
        units=capture.units,
        notes=capture.notes,
    )
    return info, records


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _safe_process(
    path: str,
    sha256: str,
    size: int,
    options: IngestOptions,
    describe: DescriptorOptions | None = None,
) -> tuple[CaptureInfo, list[TrackRecord]] | str:
    """``process_file``, with any failure turned into a one-line message naming the file."""
    try:
        return process_file(path, sha256, size, options, describe)
    except MdbError as exc:
        msg = _one_line(exc)
        return msg if path in msg or Path(path).name in msg else f"{path}: {msg}"
    except MemoryError:
        return f"{path}: out of memory while reading"
    except Exception as exc:  # an unexpected reader bug must not stop the ingest
        log.exception("unexpected error on %s", path)
        return f"{path}: unexpected {type(exc).__name__}: {_one_line(exc)}"


def ingest(
    store: Store,
    paths: Sequence[Path | str],
    options: IngestOptions | None = None,
    *,
    progress: Callable[[str], None] | None = None,
    runner: Runner | None = None,
) -> IngestSummary:
    """Ingest capture files and folders into ``store``.

    A file whose content is already stored is skipped as unchanged; a changed file replaces
    its old tracks. Failures are collected, never raised, and never touch stored captures.

    Args:
        store: the open store; only this process writes it.
        paths: capture files and folders (walked recursively).
        options: how captures become tracks and targets.
        progress: called with each file's path once it is done (ingested, unchanged, failed).
        runner: where files are parsed and compressed (default :func:`run_local`: worker
            processes on this machine); :class:`mdb.distributed.DaskRunner` sends them to
            a Dask cluster.

    Raises:
        StoreError: the database cannot be written (a full disk, a read-only file or
            folder): a one-line message; every capture stored before is whole (one
            transaction each), and running the same ingest again completes it.
    """
    try:
        return _ingest(store, paths, options, progress, runner)
    except sqlite3.Error as exc:  # each capture's transaction was rolled back whole
        raise StoreError(
            f"{store.path}: cannot write the database ({exc}); the captures stored so far are "
            "intact: free some space (or make it writable) and run the same ingest again"
        ) from None


def _ingest(
    store: Store,
    paths: Sequence[Path | str],
    options: IngestOptions | None,
    progress: Callable[[str], None] | None,
    runner: Runner | None,
) -> IngestSummary:
    options = options or IngestOptions()
    t0 = time.perf_counter()
    summary = IngestSummary()
    todo: list[WorkItem] = []
    seen: set[str] = set()
    for p in walk(paths):
        key = str(p)
        try:
            sha, size = file_hash(p)
        except OSError as exc:
            summary.failed.append(Failure(key, f"{key}: cannot read ({exc.strerror})"))
            continue
        # this file is stored, or a byte-identical copy of it (stored, or earlier in this run)
        if sha in seen or store.path_with_hash(sha) is not None:
            summary.unchanged.append(key)
            if progress:
                progress(key)
            continue
        seen.add(sha)
        todo.append((key, sha, size))
    names = assign_names(
        [Path(k) for k, _, _ in todo],
        {p: n for p, n in store.capture_names().items() if str(p) not in {k for k, _, _ in todo}},
    )

    def record(key: str, result: Result) -> None:
        if isinstance(result, str):
            summary.failed.append(Failure(key, result))
        else:
            info, tracks = result
            try:
                store.write_capture(info, names[Path(key)], tracks)
            except MdbError as exc:
                summary.failed.append(Failure(key, f"{key}: {_one_line(exc)}"))
            else:
                summary.ingested.append(key)
                summary.clips.extend(names[Path(key)] + t.suffix for t in tracks)
                summary.frames += info.frames
        if progress:
            progress(key)

    if todo:
        (runner or run_local)(todo, options, store.keep_descriptor_options(), record)
    summary.ingested.sort()
    summary.clips.sort()
    if summary.ingested:
        from mdb.index import refresh

        try:
            refresh(store)  # the index files follow the database
        except OSError as exc:
            raise StoreError(
                f"{store.path}: the index files could not be written ({exc.strerror or exc}); "
                "the database holds every capture ingested, and the next query rebuilds them"
            ) from None
    summary.seconds = time.perf_counter() - t0
    return summary


def run_local(
    todo: list[WorkItem],
    options: IngestOptions,
    describe: DescriptorOptions,
    record: Recorder,
) -> None:
    """The default :class:`Runner`: ``options.workers`` processes here (None: one per core).

    With one worker, or one file, files are processed in this process.
    """
    workers = options.workers or os.cpu_count() or 1
    if workers <= 1 or len(todo) <= 1:
        for key, sha, size in todo:
            record(key, _safe_process(key, sha, size, options, describe))
    else:
        _run_pool(todo, options, describe, workers, record)


def _run_pool(
    todo: list[WorkItem],
    options: IngestOptions,
    describe: DescriptorOptions,
    workers: int,
    record: Recorder,
) -> None:
    """Process ``todo`` in worker processes, writing results in input order as they come.

    Workers are forked from this process once it has loaded the compiled kernels (numba's
    start-up, ~1 s, is paid once instead of once per worker), where the OS can fork; files
    are handed out largest first, so that one long file does not end the run alone.
    """
    import multiprocessing

    fork = "fork" in multiprocessing.get_all_start_methods()
    if fork:
        _warm_up(options, describe)
    ctx = multiprocessing.get_context("fork" if fork else "spawn")
    retry: list[WorkItem] = []
    with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx) as pool:
        largest_first = sorted(todo, key=lambda item: -item[2])
        submitted = {
            item[0]: pool.submit(_safe_process, *item, options, describe) for item in largest_first
        }
        for item in todo:
            try:
                record(item[0], submitted[item[0]].result())
            except BrokenProcessPool:
                retry.append(item)
    # A worker died (killed, out of memory): try each remaining file alone, once.
    for item in retry:
        with ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
            try:
                record(item[0], pool.submit(_safe_process, *item, options, describe).result())
            except BrokenProcessPool:
                record(item[0], f"{item[0]}: the worker process died while reading it")


def _warm_up(options: IngestOptions, describe: DescriptorOptions) -> None:
    """Import the readers and run DPPLA and the descriptors once on a small synthetic path,
    so that forked workers inherit loaded kernels."""
    import numpy as np

    import mdb.capture  # noqa: F401  (the readers)
    from mdb.descriptors import track_descriptors
    from mdb.dppla import approximate

    t = np.linspace(0.0, 1.0, 64)
    path = np.column_stack([np.sin(6 * t), np.cos(5 * t), t])
    try:
        if options.tolerance is not None:
            a = approximate(path, tolerance=options.tolerance, band=options.band)
        else:
            a = approximate(path, rate=options.rate, band=options.band)
        track_descriptors(t[a.indices], a.points, describe)
    except MdbError as exc:  # options this path cannot satisfy: the workers load on demand
        log.debug("warm-up skipped: %s", exc)
