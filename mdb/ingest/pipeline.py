"""The ingest pipeline: walk folders, parse and compress in worker processes, write SQLite.

Parsing and DPPLA run in workers; the SQLite writes stay in this process, one transaction
per capture, so an interrupted ingest leaves the store consistent and a rerun completes it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import itertools
import logging
import os
import signal
import sqlite3
import sys
import threading
import time
from collections import Counter, defaultdict, deque
from collections.abc import Callable, Generator, Iterable, Sequence, Sized
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path, PurePath
from typing import TYPE_CHECKING, Any, Protocol, TypeAlias

from mdb.dppla.solve import BandArg
from mdb.errors import MdbError, StoreError, one_line
from mdb.retrieval.descriptors import DescriptorOptions, keep_options
from mdb.store import CaptureInfo, Namer, Store, TrackRecord, stem_key
from mdb.targets import TargetPath, target_times

if TYPE_CHECKING:
    from multiprocessing.connection import Connection

    import numpy as np
    from numpy.typing import NDArray

    from mdb.dppla import Approximation

log = logging.getLogger(__name__)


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
        frame: "body" (the wrist relative to its shoulder in the torso's axes, where the
            capture has both shoulders: :mod:`mdb.capture.body`) or "world" (the room's).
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
    frame: str = "body"

    def fingerprint(self) -> str:
        """The options that shape the stored tracks, as canonical JSON: a capture stored with
        another fingerprint is processed again (``workers`` and ``max_frames`` do not count)."""
        import json

        shaping = {
            "rate": None if self.tolerance is not None else self.rate,
            "tolerance": self.tolerance,
            "band": self.band,
            "markers": list(self.markers),
            "effector": self.effector if not self.markers else None,
            "max_gap": self.max_gap,
            "units": self.units,
            "frame_rate": self.frame_rate,
            "frame": self.frame,
        }
        return json.dumps(shaping, sort_keys=True, separators=(",", ":"))

    def approximate(self, samples: NDArray[np.float64]) -> Approximation:
        """DPPLA of ``samples`` ``(n, p)`` with these options: within ``tolerance`` when given,
        else at compression ``rate``."""
        from mdb.dppla import approximate

        if self.tolerance is not None:
            return approximate(samples, tolerance=self.tolerance, band=self.band)
        return approximate(samples, rate=self.rate, band=self.band)


#: one file to process: its path as given (absolute), SHA-256 hex digest, size in bytes
WorkItem: TypeAlias = tuple[str, str, int]
#: what processing one file gives: the capture and its tracks, or a one-line error naming it
Result: TypeAlias = tuple[CaptureInfo, list[TrackRecord]] | str
#: writes one file's result to the store (and counts it in the summary)
Recorder: TypeAlias = Callable[[str, Result], None]


class Runner(Protocol):
    """Where the files of an ingest are processed: worker processes here, or a cluster.

    A runner calls ``record(path, result)`` exactly once for every item of ``todo``, from
    the calling thread, in input order, where ``result`` is what :func:`safe_process` gives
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


@dataclass(frozen=True)
class Skipped:
    """A file under an ingested folder that no reader takes, and why."""

    path: str
    reason: str


@dataclass(frozen=True)
class TrackChoice:
    """Which points a stored clip tracks and how they were found."""

    clip: str
    points: tuple[str, ...]
    found: str
    frame: str = "world"
    frame_note: str = ""


@dataclass
class IngestSummary:
    """What an ingest did. ``frames`` counts the frames of the ingested captures."""

    ingested: list[str] = field(default_factory=list)
    unchanged: list[str] = field(default_factory=list)
    failed: list[Failure] = field(default_factory=list)
    clips: list[str] = field(default_factory=list)
    frames: int = 0
    seconds: float = 0.0
    skipped: list[Skipped] = field(default_factory=list)
    reprocessed: list[str] = field(default_factory=list)
    tracks: list[TrackChoice] = field(default_factory=list)
    #: what the readers noted about the captures stored (path, note): a header that
    #: disagreed with the data, units guessed, labels renamed, channels dropped
    notes: list[tuple[str, str]] = field(default_factory=list)

    @property
    def stored_nothing(self) -> bool:
        """True when nothing was ingested and nothing was already stored: a folder of files
        no reader takes, or of failures only (the CLI exits 1 then)."""
        return not self.ingested and not self.unchanged

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` form, described by ``schemas/ingest.schema.json``."""
        return {
            "ingested": self.ingested,
            "unchanged": self.unchanged,
            "failed": [{"path": f.path, "error": f.error} for f in self.failed],
            "clips": self.clips,
            "frames": self.frames,
            "seconds": round(self.seconds, 3),
            "skipped": [{"path": k.path, "reason": k.reason} for k in self.skipped],
            "reprocessed": self.reprocessed,
            "tracks": [
                {
                    "clip": t.clip,
                    "points": list(t.points),
                    "found": t.found,
                    "frame": t.frame,
                    "frame_note": t.frame_note,
                }
                for t in self.tracks
            ],
            "notes": [{"path": path, "note": note} for path, note in self.notes],
        }


def ingest_suffixes() -> tuple[str, ...]:
    """The suffixes :func:`walk` picks up (lower case, with the dot, matched in any case):
    those the reader registry has a reader for."""
    from mdb.capture import SUFFIXES

    return SUFFIXES


def walk(paths: Iterable[Path | str]) -> list[Path]:
    """Capture files under ``paths`` (files or folders, recursively), sorted, no duplicates.

    Inside folders, files are picked by suffix (:func:`ingest_suffixes`); a file named
    directly is taken whatever its suffix (its reader then says whether it can read it).

    Symbolic links to folders are followed once: a folder already visited (by device and
    inode) is not entered again, so link loops end.
    """
    return scan(paths)[0]


def scan(paths: Iterable[Path | str]) -> tuple[list[Path], list[Skipped]]:
    """:func:`walk`, and the files under the folders that no reader takes, with the reason
    (:func:`mdb.capture.registry.skip_reason`). A file named explicitly is always tried (its
    reader gives the error); hidden files (``.name``) and companions read with another file (an
    ASF skeleton beside its AMC motions) are not listed."""
    from mdb.capture.registry import is_companion, skip_reason

    suffixes = ingest_suffixes()
    found: set[Path] = set()
    skipped: dict[Path, str] = {}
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
            dirs[:] = [d for d in dirs if not d.startswith(".")]
            for f in files:
                path = (Path(root) / f).absolute()
                if f.lower().endswith(suffixes):
                    found.add(path)
                elif not f.startswith(".") and not is_companion(path, siblings=files):
                    skipped[path] = skip_reason(path, siblings=files)
    for path in found:
        skipped.pop(path, None)
    return sorted(found), [Skipped(str(p), skipped[p]) for p in sorted(skipped)]


def file_hash(path: Path) -> tuple[str, int]:
    """SHA-256 hex digest and size in bytes of a file."""
    with path.open("rb") as f:
        # file_digest reads into one reused buffer: no new 1 MiB bytes object (and its page
        # faults) per chunk, about a third less CPU than read() in a loop
        h = hashlib.file_digest(f, "sha256")
        return h.hexdigest(), f.tell()


def process_file(
    path: str,
    sha256: str,
    size: int,
    options: IngestOptions,
    describe: DescriptorOptions | None = None,
) -> tuple[CaptureInfo, list[TrackRecord]]:
    """Read one capture, pick its tracks, compress and describe each: runs in a worker."""
    from mdb.capture import extract_tracks, read_capture, read_capture_isolated, vertical_axis
    from mdb.retrieval.descriptors import track_descriptors

    p = Path(path)
    # ezc3d can crash the process on hostile files: parse C3D in a child of the worker
    reader = read_capture_isolated if p.suffix.lower() == ".c3d" else read_capture
    capture = reader(p, units=options.units, rate=options.frame_rate, max_frames=options.max_frames)
    tracks = extract_tracks(
        capture,
        markers=list(options.markers) or None,
        effector=options.effector,
        max_gap=options.max_gap,
        frame=options.frame,
    )
    records = []
    for tr in tracks:
        a = options.approximate(tr.samples)
        times = target_times(float(tr.times[0]), a.indices, tr.rate)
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
                found=tr.found,
                frame=tr.frame,
                frame_note=tr.frame_note,
                up=tr.up,
                extras=tr.extras,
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
        vertical=tracks[0].up[-1:] or vertical_axis(capture),
        options=options.fingerprint(),
    )
    return info, records


def read_targets(path: Path, options: IngestOptions) -> TargetPath:
    """The targets of a capture file's first track, made exactly as :func:`ingest` would
    make them with ``options``; nothing is stored (``mdb query --file``).

    Raises:
        MdbError: the file cannot be read or has no track (one line, naming the file).
    """
    _, records = process_file(str(path), "", 0, options)
    tr = records[0]
    return TargetPath(target_times(tr.start_time, tr.indices, tr.rate), tr.samples[tr.indices])


#: What :func:`options_of` takes from the options most captures were ingested with: the
#: options that shape any file's tracks (not ``markers``, ``units`` or ``frame_rate``,
#: which name one kind of file).
SHARED_OPTIONS = ("band", "effector", "max_gap", "frame")


def options_of(store: Store, **overrides: Any) -> IngestOptions:
    """Ingest options as the database's tracks were made: the compression rate (or RMS
    tolerance) that most of its tracks were made with, the band, effector, gap bound and
    frame most of its captures were ingested with (the defaults in an empty database),
    then ``overrides``."""
    rate, tolerance = store.usual_compression()
    made = IngestOptions(rate=rate if rate is not None else IngestOptions.rate, tolerance=tolerance)
    usual = store.usual_ingest_options()
    shared = {k: usual[k] for k in SHARED_OPTIONS if usual.get(k) is not None}
    return dataclasses.replace(made, **{**shared, **overrides})


def safe_process(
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
        msg = one_line(exc)
        return msg if path in msg or Path(path).name in msg else f"{path}: {msg}"
    except MemoryError:
        return f"{path}: out of memory while reading"
    except Exception as exc:  # an unexpected reader bug must not stop the ingest
        log.exception("unexpected error on %s", path)
        return f"{path}: unexpected {type(exc).__name__}: {one_line(exc)}"


def ingest(
    store: Store,
    paths: Sequence[Path | str],
    options: IngestOptions | None = None,
    *,
    progress: Callable[[str], None] | None = None,
    runner: Runner | None = None,
) -> IngestSummary:
    """Ingest capture files and folders into ``store``.

    A file whose content is already stored with the same options (:meth:`IngestOptions.
    fingerprint`) is skipped as unchanged; a changed file, or one stored with other options,
    replaces its old tracks and keeps its clip name. Files no reader takes are listed in
    ``summary.skipped``. Failures are collected, never raised, and never touch stored captures.

    Args:
        store: the open store; only this process writes it.
        paths: capture files and folders (walked recursively).
        options: how captures become tracks and targets.
        progress: called with each file's path once it is done (ingested, unchanged, failed).
        runner: where files are parsed and compressed (default :func:`run_local`: worker
            processes on this machine); :class:`mdb.ingest.distributed.DaskRunner` sends them to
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
    files, summary.skipped = scan(paths)
    run = _Recording(store, files, summary, progress)
    examined = _to_process(store, files, options, summary, progress, run.again)
    taken = run.taken(examined)
    try:
        if runner is None:  # the pool's workers start on the first files while the rest hash
            run_local(taken, options, lambda: keep_options(store), run.record, most=len(files))
        else:
            items = list(taken)
            if items:
                runner(items, options, keep_options(store), run.record)
    finally:  # stopped early (an error, Ctrl-C): the hashing helper stops now, not whenever
        taken.close()  # the traceback that holds these is let go
        examined.close()
    run.store_named()  # every name is known once every file is hashed
    summary.ingested.sort()
    summary.unchanged.sort()
    summary.failed.sort(key=lambda f: f.path)
    summary.reprocessed.sort()
    summary.clips.sort()
    summary.tracks.sort(key=lambda t: t.clip)
    summary.notes.sort()
    if summary.ingested:
        from mdb.retrieval.index import refresh

        try:
            refresh(store)  # the index files follow the database
        except OSError as exc:
            raise StoreError(
                f"{store.path}: the index files could not be written ({exc.strerror or exc}); "
                "the database holds every capture ingested, and the next query rebuilds them"
            ) from None
    summary.seconds = time.perf_counter() - t0
    return summary


class _Recording:
    """An ingest's names and writes: results are stored in the order the runner gives them,
    each as soon as its clip name is known.

    Names never move: a stored capture keeps its name; only new paths get one, and a new
    path whose stem is taken gets the qualified name (:class:`mdb.store.Namer`). A stem's new
    paths are named once all its files are hashed, so the store writes while the rest hash
    instead of after the whole collection.
    """

    def __init__(
        self,
        store: Store,
        files: list[Path],
        summary: IngestSummary,
        progress: Callable[[str], None] | None,
    ) -> None:
        self.store, self.summary, self.progress = store, summary, progress
        self.again: set[str] = set()  # stored with other options, made again
        self.stored_names = store.capture_names()
        self.namer = Namer(self.stored_names)
        self.unhashed = Counter(stem_key(p) for p in files)
        self.unnamed: dict[str, list[PurePath]] = defaultdict(list)  # new paths by stem
        self.names: dict[PurePath, str] = {}
        self.waiting: deque[tuple[str, Result]] = deque()  # results in order, until named

    def taken(self, examined: Iterable[tuple[Path, WorkItem | None]]) -> Generator[WorkItem]:
        """The items to process of ``examined`` (every file, in order), naming each stem's
        new paths once its last file is examined."""
        for path, item in examined:
            if item is not None:
                key = Path(item[0])
                if key in self.stored_names:
                    self.names[key] = self.stored_names[key]
                else:
                    self.unnamed[stem_key(key)].append(key)
            stem = stem_key(path)
            self.unhashed[stem] -= 1
            if not self.unhashed[stem]:
                self.names.update(self.namer.name(self.unnamed.pop(stem, [])))
                self.store_named()
            if item is not None:
                yield item
        # every file examined: whatever is still unnamed (a key other than its file's path,
        # where the same bytes are stored under another) is named now, all together
        self.names.update(self.namer.name([p for group in self.unnamed.values() for p in group]))
        self.unnamed.clear()
        self.store_named()

    def record(self, key: str, result: Result) -> None:
        """The :data:`Recorder` runners call."""
        self.waiting.append((key, result))
        self.store_named()

    def store_named(self) -> None:
        """Store the waiting results, in order, up to the first whose name is not known."""
        waiting = self.waiting
        while waiting and (isinstance(waiting[0][1], str) or Path(waiting[0][0]) in self.names):
            self._write(*waiting.popleft())

    def _write(self, key: str, result: Result) -> None:
        summary = self.summary
        if isinstance(result, str):
            summary.failed.append(Failure(key, result))
        else:
            info, tracks = result
            name = self.names[Path(key)]
            try:
                self.store.write_capture(info, name, tracks)
            except MdbError as exc:
                summary.failed.append(Failure(key, f"{key}: {one_line(exc)}"))
            else:
                summary.ingested.append(key)
                if key in self.again:
                    summary.reprocessed.append(key)
                summary.clips.extend(name + t.suffix for t in tracks)
                summary.tracks.extend(
                    TrackChoice(name + t.suffix, t.points, t.found, t.frame, t.frame_note)
                    for t in tracks
                )
                summary.frames += info.frames
                summary.notes.extend((key, note) for note in info.notes)
        if self.progress:
            self.progress(key)


def _to_process(
    store: Store,
    files: list[Path],
    options: IngestOptions,
    summary: IngestSummary,
    progress: Callable[[str], None] | None,
    again: set[str],
) -> Generator[tuple[Path, WorkItem | None]]:
    """Every file with what to process of it, hashed one at a time as they are taken,
    largest first (ties by path: workers that take the long files first do not end the run
    on one of them, and results come back about in this order, so the store writes each as
    it comes). A file already stored with the same options, or a byte-identical copy of one
    stored or taken before, is counted unchanged here; one that cannot be read, failed: both
    come with None."""
    fingerprint = options.fingerprint()
    seen: set[str] = set()
    sized = []
    for p in files:
        try:
            sized.append((p.stat().st_size, p))
        except OSError as exc:
            summary.failed.append(Failure(str(p), f"{p}: cannot read ({exc.strerror})"))
            yield p, None
    sized.sort(key=lambda sp: (-sp[0], str(sp[1])))
    with contextlib.closing(_hashes(sized)) as hashes:  # closed with this: the helper too
        for p, hashed in zip((p for _, p in sized), hashes, strict=True):
            key = str(p)
            if isinstance(hashed, OSError):
                summary.failed.append(Failure(key, f"{key}: cannot read ({hashed.strerror})"))
                yield p, None
                continue
            sha, size = hashed
            # this file is stored, or a byte-identical copy of it (stored, or earlier in this run)
            stored = store.captures_with_hash(sha)
            if sha in seen or any(opts == fingerprint for _, opts in stored):
                summary.unchanged.append(key)
                if progress:
                    progress(key)
                yield p, None
                continue
            seen.add(sha)
            if stored:  # the same bytes, made into tracks with other options: make them again
                same = [path for path, _ in stored if path == key]
                where = same[0] if same else stored[0][0]
                key = where if Path(where).is_file() else key
                again.add(key)
            yield p, (key, sha, size)


#: Files adding up to this many bytes are hashed in a helper process, forked before the
#: compiled kernels load: it hashes while this process loads them (about 0.45 s, with a core
#: idle), then beside the workers, and this process only reads the digests.
HELPER_HASH_BYTES = 64 * 2**20
_HASH_BATCH_BYTES = 8 * 2**20  # files per batch: up to this many bytes, at most 64 files
_HASH_BATCH_FILES = 64
HELPER_NAME = "mdb-hash-helper"  # its multiprocessing name


def _hash_batch(paths: list[str]) -> list[tuple[str, int] | OSError]:
    """:func:`file_hash` of each path, or the OSError that stopped it."""
    out: list[tuple[str, int] | OSError] = []
    for path in paths:
        try:
            out.append(file_hash(Path(path)))
        except OSError as exc:
            out.append(exc)
    return out


def _may_fork_helper() -> bool:
    """Whether the hashing helper may be forked: the OS can fork, and no other thread runs
    here (a lock another thread holds at the fork would stay held in the helper; a caller's
    threads, e.g. a Dask client's). The helper only saves time: else files hash here."""
    import multiprocessing

    return "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1


def _hashes(sized: list[tuple[int, Path]]) -> Generator[tuple[str, int] | OSError]:
    """:func:`file_hash` of each file of ``(size, path)``, in order, or the OSError that
    stopped it: in a helper process where they add up to :data:`HELPER_HASH_BYTES` and
    :func:`_may_fork_helper` (else, where it cannot start, or from where it died, here).

    The helper is a bare forked process that sends each batch's digests down a pipe: it
    starts no thread here, so the workers forked later are forked from a process with no
    thread of mdb's besides the main one.
    """
    import multiprocessing

    paths = [str(p) for _, p in sized]
    if sum(n for n, _ in sized) < HELPER_HASH_BYTES or not _may_fork_helper():
        yield from (r for p in paths for r in _hash_batch([p]))
        return
    batches: list[list[str]] = [[]]
    size = 0
    for n, p in sized:
        if batches[-1] and (size >= _HASH_BATCH_BYTES or len(batches[-1]) >= _HASH_BATCH_FILES):
            batches.append([])
            size = 0
        batches[-1].append(str(p))
        size += n
    ctx = multiprocessing.get_context("fork")
    digests, send = ctx.Pipe(duplex=False)
    helper = ctx.Process(
        target=_hash_in_helper, args=(batches, send, os.getpid()), name=HELPER_NAME, daemon=True
    )
    # Ctrl-C held back until the helper ignores it (it is the ingest's: it comes after)
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        helper.start()
        started = True
    except OSError:  # no process to be had (EAGAIN, ENOMEM): hashed here
        started = False
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    send.close()  # the helper's end: the pipe reads as ended once the helper has
    if not started:
        digests.close()
        yield from (r for p in paths for r in _hash_batch([p]))
        return
    try:
        for i in range(len(batches)):
            try:
                got: list[tuple[str, int] | OSError] = digests.recv()
            except (EOFError, OSError):  # the helper died (killed): the rest here
                yield from (r for rest in batches[i:] for r in _hash_batch(rest))
                return
            yield from got
    finally:  # done, or stopped early (an error, Ctrl-C): no helper is left hashing
        if helper.is_alive():
            helper.terminate()
        helper.join()
        digests.close()


def _hash_in_helper(batches: list[list[str]], send: Connection, parent: int) -> None:
    """The hashing helper: each batch's :func:`_hash_batch`, in order, down ``send``."""
    _die_with(parent)
    _leave_ctrl_c_to_the_ingest()
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # blocked at the fork
    for batch in batches:
        send.send(_hash_batch(batch))


def _leave_ctrl_c_to_the_ingest() -> None:
    """Ctrl-C, sent to the whole process group, is the ingest's to handle (it stops the
    hashing helper through :func:`_hashes`, and lets the workers end the files under way),
    not its children's: a KeyboardInterrupt in a worker lands anywhere (in numba's
    dispatcher, a library's finalizer, the pool's own loop) and prints its traceback, and a
    worker killed while it sends a result can hang the pool."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_local(
    todo: Iterable[WorkItem],
    options: IngestOptions,
    describe: DescriptorOptions | Callable[[], DescriptorOptions],
    record: Recorder,
    *,
    most: int | None = None,
) -> None:
    """The default :class:`Runner`: ``options.workers`` processes here (None: one per core).

    With one worker, or one file, files are processed in this process. A run of several files
    takes the compiled kernels for every file (:func:`load_compiled`). ``todo`` may be an
    iterator that hashes as it goes (the ingest's, with ``most`` items at most): the pool's
    workers start once it has given two items, and results are recorded in order as they
    come, between the items taken (with one worker, after every item is taken); ``describe``
    may then be a function, called once there is something to do.
    """
    workers = options.workers or os.cpu_count() or 1
    items = iter(todo)
    head = list(itertools.islice(items, 2))
    if not head:
        return
    settings = describe() if callable(describe) else describe
    if len(head) > 1:
        load_compiled()
    if workers <= 1 or len(head) <= 1:
        for key, sha, size in [*head, *items]:
            record(key, safe_process(key, sha, size, options, settings))
    else:
        most = len(todo) if isinstance(todo, Sized) else most
        workers = min(workers, most) if most is not None else workers
        _run_pool(itertools.chain(head, items), options, settings, workers, record)


def _run_pool(
    todo: Iterable[WorkItem],
    options: IngestOptions,
    describe: DescriptorOptions,
    workers: int,
    record: Recorder,
) -> None:
    """Process ``todo`` in worker processes, writing results in input order as they come.

    Workers are forked from this process once it has loaded the compiled kernels (numba's
    start-up, ~0.45 s, is paid once instead of once per worker), where the OS can fork; files
    are handed out in input order (largest first, :func:`ingest`). A worker that dies
    (killed, out of memory) breaks its pool: the files handed out after go to a new pool, and
    those the broken one held are tried alone, once each. Stopped early (an error, Ctrl-C),
    the files not started are cancelled and the workers end those under way.
    """
    import multiprocessing

    fork = "fork" in multiprocessing.get_all_start_methods()
    if fork:
        _warm_up(options, describe)
    ctx = multiprocessing.get_context("fork" if fork else "spawn")
    retry: list[WorkItem] = []
    pool_of = partial(
        ProcessPoolExecutor, mp_context=ctx, initializer=_start_worker, initargs=(os.getpid(),)
    )
    pools = [pool_of(max_workers=workers)]  # the last one takes the new items
    submitted: deque[tuple[WorkItem, Future[Result]]] = deque()

    def record_first() -> None:
        item, future = submitted.popleft()
        try:
            record(item[0], future.result())
        except BrokenProcessPool:
            retry.append(item)

    prefetch = threading.Thread(target=_load_index_library, daemon=True)
    try:
        for item in todo:  # each handed out as soon as it is hashed
            try:
                future = pools[-1].submit(safe_process, *item, options, describe)
            except BrokenProcessPool:  # a worker died while files were still handed out
                pools[-1].shutdown()  # its threads end before the next pool forks
                pools.append(pool_of(max_workers=workers))
                future = pools[-1].submit(safe_process, *item, options, describe)
            submitted.append((item, future))
            while submitted and submitted[0][1].done():  # results in order, as they come
                record_first()
        prefetch.start()  # every file handed out: this process mostly waits from here
        while submitted:
            record_first()
    finally:
        for pool in pools:  # stopped early (an error, Ctrl-C): only the files under way end
            pool.shutdown(cancel_futures=True)
        if prefetch.is_alive():
            prefetch.join()  # before any fork below: no import under way in a child
    # A worker died (killed, out of memory): try each file it took down alone, once.
    for item in retry:
        with pool_of(max_workers=1) as pool:
            try:
                record(item[0], pool.submit(safe_process, *item, options, describe).result())
            except BrokenProcessPool:
                record(item[0], f"{item[0]}: the worker process died while reading it")


def _load_index_library() -> None:
    """Import faiss (about 0.13 s) while the last results come in, for the index refresh
    that ends the ingest (it would else run with a core idle)."""
    with contextlib.suppress(ImportError):
        import faiss  # noqa: F401


#: how much lower the pool's workers run than the ingest process (``nice``): the process
#: that hashes files, hands them out and writes the store is the one every result waits on;
#: three processes on two cores gave it two thirds of a core
WORKER_NICENESS = 10


def _die_with(parent: int) -> None:
    """Where the OS offers it (Linux), this child is killed when the ingest's process
    ``parent`` dies, instead of waiting forever for work that will not come: an ingest
    killed alone (the OOM killer, ``kill -9`` of its pid) left its workers behind."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # it died before the call
        os._exit(1)


def _start_worker(parent: int) -> None:
    """A pool worker's initializer: killed with the ingest's process ``parent``
    (:func:`_die_with`), Ctrl-C left to the ingest (:func:`_leave_ctrl_c_to_the_ingest`), a
    lower priority (:data:`WORKER_NICENESS`), then the compiled kernels."""
    _die_with(parent)
    _leave_ctrl_c_to_the_ingest()
    if hasattr(os, "nice"):
        with contextlib.suppress(OSError):  # not permitted: the same priority then
            os.nice(WORKER_NICENESS)
    load_compiled()


def load_compiled() -> None:
    """Import the compiled kernels, so that from now on every input takes them.

    Small inputs take numpy paths (:mod:`mdb.dppla.small`, :mod:`mdb.capture.small`) only
    while these are not imported: a one-file ingest is spared numba's start-up (~1 s) for
    milliseconds of work. A run of several files, in any runner, takes the compiled paths for
    all its files, so that what it stores (the ``solver`` of each track, the last bits of its
    SSE, which of equally good targets) does not depend on the order of the files or on
    which worker had loaded what.
    """
    import mdb.capture._kernels  # noqa: F401
    import mdb.dppla._kernels  # noqa: F401


def _warm_up(options: IngestOptions, describe: DescriptorOptions) -> None:
    """Import the readers and run DPPLA and the descriptors once on a small synthetic path,
    so that forked workers inherit loaded kernels."""
    import numpy as np

    import mdb.capture  # noqa: F401  (the readers)
    from mdb.retrieval.descriptors import track_descriptors

    load_compiled()  # else this small path would take the numpy solver and load nothing

    t = np.linspace(0.0, 1.0, 64)
    path = np.column_stack([np.sin(6 * t), np.cos(5 * t), t])
    try:
        a = options.approximate(path)
        track_descriptors(t[a.indices], a.points, describe)
    except MdbError as exc:  # options this path cannot satisfy: the workers load on demand
        log.debug("warm-up skipped: %s", exc)
