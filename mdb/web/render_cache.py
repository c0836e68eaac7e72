"""Rendered media (videos, figures) cached on disk beside the database.

An entry's file name is the SHA-256 of its key (the store's identity, the content it shows
and the renderer's settings), so a changed clip or setting renders anew and nothing from a
request ever names a file. Files are written to a temporary name and renamed, so a reader
never sees half a file; one render runs at a time per key (later requests for it wait and
get the same file) and at most ``max_renders`` run at once (beyond that: :class:`Busy`).

A render reports its progress (:class:`Progress`: stage, frames done and total) to the
cache, which answers :meth:`RenderCache.status` from it. The requests waiting for a render
are counted (:meth:`RenderCache.join`, :meth:`RenderCache.leave`): when the last one is gone
before the render is done, the render is cancelled and stops at its next frame. The folder
is kept under ``max_bytes``: after each render, the least recently used files go first (a
file served from the cache counts as used: its modification time is set to now).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import tempfile
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mdb.errors import MdbError
from mdb.web.params import Busy

log = logging.getLogger(__name__)


class RenderCancelled(MdbError):
    """A render stopped because no request waits for it any more."""


@dataclass
class Job:
    """One render of one file: who waits for it and how far it is.

    Attributes:
        stage: ``"queued"`` (requested, not started), ``"preparing"`` (before the first
            frame: the arm's playback is simulated), ``"rendering"``, ``"done"``,
            ``"failed"`` or ``"cancelled"``.
        done: frames written so far.
        total: frames the render will write (0 until known).
        waiters: requests waiting for the file now.
        cancelled: set when the last waiter left before the end.
    """

    stage: str = "queued"
    done: int = 0
    total: int = 0
    waiters: int = 0
    cancelled: bool = False


class Progress:
    """What a render function is given to report its progress; calling it with
    ``(done, total)`` frames raises :class:`RenderCancelled` when nobody waits any more."""

    def __init__(self, job: Job) -> None:
        self._job = job

    def stage(self, stage: str) -> None:
        self._job.stage = stage
        self.check()

    def check(self) -> None:
        if self._job.cancelled:
            raise RenderCancelled("the render was cancelled: no request waits for it any more")

    def __call__(self, done: int, total: int) -> None:
        self._job.stage = "rendering"
        self._job.done, self._job.total = int(done), int(total)
        self.check()


@dataclass(frozen=True)
class Status:
    """The state of one cached file: ``stage`` (``"cached"``, ``"missing"`` or a
    :class:`Job` stage), frames ``done`` and ``total`` (0 where not rendering), ``waiters``."""

    stage: str
    done: int = 0
    total: int = 0
    waiters: int = 0


class RenderCache:
    """A folder of rendered files keyed by what they show.

    Attributes:
        folder: where the files are kept (created on first write).
        renders: how many renders ran to the end, by kind (for tests and logs).
        cancelled: how many renders were cancelled, by kind.
        max_bytes: the folder's size bound (``None``: unbounded).
    """

    def __init__(
        self,
        folder: Path,
        *,
        max_renders: int = 2,
        wait_seconds: float = 600.0,
        max_bytes: int | None = None,
    ) -> None:
        self.folder = folder
        self.renders: dict[str, int] = {}
        self.cancelled: dict[str, int] = {}
        self.max_bytes = max_bytes
        self._slots = threading.BoundedSemaphore(max_renders)
        self._wait = wait_seconds
        self._locks: dict[str, threading.Lock] = {}
        self._jobs: dict[str, Job] = {}
        self._guard = threading.Lock()

    @staticmethod
    def digest(key: dict[str, Any]) -> str:
        """The file stem of a key: SHA-256 of its canonical JSON."""
        text = json.dumps(key, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
        return hashlib.sha256(text.encode("ascii")).hexdigest()

    def path(self, key: dict[str, Any], suffix: str) -> Path:
        return self.folder / f"{self.digest(key)}{suffix}"

    def target(self, kind: str, key: dict[str, Any], suffix: str) -> Path:
        """The file of a render of ``kind`` and ``key``."""
        return self.path({"kind": kind, **key}, suffix)

    # ------------------------------------------------------------------ waiting

    def join(self, target: Path) -> Job:
        """Count one more request waiting for ``target`` (undo with :meth:`leave`)."""
        with self._guard:
            job = self._jobs.setdefault(target.name, Job())
            job.waiters += 1
            job.cancelled = False  # someone waits again: a render not stopped yet goes on
            return job

    def leave(self, target: Path, job: Job, *, gone: bool) -> None:
        """One request stops waiting for ``target``; ``gone``: its client left before the
        answer. When it was the last and the render is not over, the render is cancelled."""
        with self._guard:
            job.waiters -= 1
            if job.waiters > 0:
                return
            if gone and job.stage in ("queued", "preparing", "rendering"):
                job.cancelled = True
                log.info("cancelling the render of %s: nobody waits for it", target.name)
            # a render cancelled before it started keeps its job: its thread, on its way,
            # must find it cancelled (it removes it)
            running = job.stage in ("preparing", "rendering") or job.cancelled
            if self._jobs.get(target.name) is job and not running:
                del self._jobs[target.name]

    def status(self, target: Path) -> Status:
        """Where the file ``target`` stands: cached, being rendered (frames), or missing."""
        with self._guard:
            job = self._jobs.get(target.name)
            if job is not None and job.stage in ("queued", "preparing", "rendering"):
                return Status(job.stage, job.done, job.total, job.waiters)
        return Status("cached" if target.is_file() else "missing")

    # ------------------------------------------------------------------ rendering

    def get(
        self, kind: str, key: dict[str, Any], suffix: str, render: Callable[[Path], None]
    ) -> Path:
        """The cached file of ``key``, rendered by ``render(tmp_path)`` when missing.

        Raises:
            Busy: ``max_renders`` renders are running, or this key's render did not finish
                within the wait.
        """
        return self.get_tracked(kind, key, suffix, lambda out, _progress: render(out))

    def get_tracked(
        self,
        kind: str,
        key: dict[str, Any],
        suffix: str,
        render: Callable[[Path, Progress], None],
    ) -> Path:
        """As :meth:`get`, with ``render(tmp_path, progress)`` reporting its progress.

        Raises:
            Busy: as :meth:`get`.
            RenderCancelled: every request waiting for the file left before it was done.
        """
        target = self.target(kind, key, suffix)
        if target.is_file():
            self._touch(target)
            return target
        with self._guard:
            lock = self._locks.setdefault(target.name, threading.Lock())
        if not lock.acquire(timeout=self._wait):
            raise Busy(f"the {kind} is still being rendered; try again later")
        try:
            if target.is_file():  # rendered while this request waited
                self._touch(target)
                return target
            with self._guard:
                job = self._jobs.setdefault(target.name, Job())
            if job.cancelled:
                self._finish(kind, target, job, "cancelled")
                raise RenderCancelled("the render was cancelled before it started")
            if not self._slots.acquire(blocking=False):
                with self._guard:
                    if job.waiters == 0 and self._jobs.get(target.name) is job:
                        del self._jobs[target.name]
                raise Busy("too many renders are running; try again in a moment")
            try:
                job.stage, job.done, job.total = "preparing", 0, 0
                self._render(kind, target, render, job)
            finally:
                self._slots.release()
            self.trim(keep=target)
            return target
        finally:
            lock.release()  # kept in _locks: one small lock per file ever rendered

    def _render(
        self, kind: str, target: Path, render: Callable[[Path, Progress], None], job: Job
    ) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(dir=self.folder, prefix=".render-", suffix=target.suffix)
        os.close(fd)
        tmp = Path(name)
        outcome = "failed"
        try:
            render(tmp, Progress(job))
            os.replace(tmp, target)
            outcome = "done"
        except RenderCancelled:
            outcome = "cancelled"
            raise
        finally:
            tmp.unlink(missing_ok=True)
            self._finish(kind, target, job, outcome)
        log.info("rendered %s %s", kind, target.name)

    def _finish(self, kind: str, target: Path, job: Job, outcome: str) -> None:
        with self._guard:
            job.stage = outcome
            counts = self.renders if outcome == "done" else self.cancelled
            if outcome in ("done", "cancelled"):
                counts[kind] = counts.get(kind, 0) + 1
            if self._jobs.get(target.name) is job:
                del self._jobs[target.name]

    # ------------------------------------------------------------------ the size bound

    @staticmethod
    def _touch(target: Path) -> None:
        with contextlib.suppress(OSError):
            os.utime(target)  # used now: the last to be trimmed

    def size(self) -> int:
        """Bytes of the cached files (temporary files of running renders left out)."""
        return sum(size for _, size, _ in self._entries())

    def _entries(self) -> list[tuple[float, int, Path]]:
        out = []
        try:
            paths = list(self.folder.iterdir())
        except OSError:
            return []
        for path in paths:
            if path.name.startswith("."):
                continue
            try:
                st = path.stat()
            except OSError:
                continue
            out.append((st.st_mtime, st.st_size, path))
        return out

    def trim(self, *, keep: Path | None = None) -> list[Path]:
        """Remove the least recently used files until the folder holds at most
        ``max_bytes`` (the file ``keep``, just rendered, stays even when alone it is
        larger). Returns the files removed."""
        if self.max_bytes is None:
            return []
        entries = sorted(self._entries(), key=lambda e: (e[0], e[2].name))
        total = sum(size for _, size, _ in entries)
        removed = []
        for _, size, path in entries:
            if total <= self.max_bytes:
                break
            if keep is not None and path.name == keep.name:
                continue
            try:
                path.unlink()
            except OSError:
                continue
            total -= size
            removed.append(path)
        if removed:
            log.info(
                "render cache: removed %d files to stay under %d bytes",
                len(removed),
                self.max_bytes,
            )
        return removed
