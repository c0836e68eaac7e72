"""Rendered media (videos, figures) cached on disk beside the database.

An entry's file name is the SHA-256 of its key (the store's identity, the content it shows
and the renderer's settings), so a changed clip or setting renders anew and nothing from a
request ever names a file. Files are written to a temporary name and renamed, so a reader
never sees half a file; one render runs at a time per key (later requests for it wait and
get the same file) and at most ``max_renders`` run at once (beyond that: :class:`Busy`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mdb.web.params import Busy

log = logging.getLogger(__name__)


class RenderCache:
    """A folder of rendered files keyed by what they show.

    Attributes:
        folder: where the files are kept (created on first write).
        renders: how many renders ran, by kind (for tests and logs).
    """

    def __init__(self, folder: Path, *, max_renders: int = 2, wait_seconds: float = 600.0) -> None:
        self.folder = folder
        self.renders: dict[str, int] = {}
        self._slots = threading.BoundedSemaphore(max_renders)
        self._wait = wait_seconds
        self._locks: dict[str, threading.Lock] = {}
        self._guard = threading.Lock()

    @staticmethod
    def digest(key: dict[str, Any]) -> str:
        """The file stem of a key: SHA-256 of its canonical JSON."""
        text = json.dumps(key, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
        return hashlib.sha256(text.encode("ascii")).hexdigest()

    def path(self, key: dict[str, Any], suffix: str) -> Path:
        return self.folder / f"{self.digest(key)}{suffix}"

    def get(
        self, kind: str, key: dict[str, Any], suffix: str, render: Callable[[Path], None]
    ) -> Path:
        """The cached file of ``key``, rendered by ``render(tmp_path)`` when missing.

        Raises:
            Busy: ``max_renders`` renders are running, or this key's render did not finish
                within the wait.
        """
        target = self.path({"kind": kind, **key}, suffix)
        if target.is_file():
            return target
        with self._guard:
            lock = self._locks.setdefault(target.name, threading.Lock())
        if not lock.acquire(timeout=self._wait):
            raise Busy(f"the {kind} is still being rendered; try again later")
        try:
            if target.is_file():  # rendered while this request waited
                return target
            if not self._slots.acquire(blocking=False):
                raise Busy("too many renders are running; try again in a moment")
            try:
                self._render(kind, target, render)
            finally:
                self._slots.release()
            return target
        finally:
            lock.release()  # kept in _locks: one small lock per file ever rendered

    def _render(self, kind: str, target: Path, render: Callable[[Path], None]) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(dir=self.folder, prefix=".render-", suffix=target.suffix)
        os.close(fd)
        tmp = Path(name)
        try:
            render(tmp)
            os.replace(tmp, target)
        finally:
            tmp.unlink(missing_ok=True)
        with self._guard:
            self.renders[kind] = self.renders.get(kind, 0) + 1
        log.info("rendered %s %s", kind, target.name)
