"""The reader base class and the registry that picks a reader by file suffix."""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, Protocol

from mdb.capture._common import MAX_FRAMES, fail
from mdb.capture.base import Capture


class Reader(ABC):
    """One capture format. Subclasses set :attr:`name` and :attr:`suffixes` and implement
    :meth:`read`; :func:`register` adds an instance to :data:`READERS`."""

    name: str = ""
    suffixes: tuple[str, ...] = ()

    @abstractmethod
    def read(
        self,
        path: Path,
        *,
        display: str,
        units: str | None = None,
        rate: float | None = None,
        max_frames: int = MAX_FRAMES,
        lenient: bool = False,
    ) -> Capture:
        """Read ``path`` into a Capture (positions in metres).

        Args:
            path: the file.
            display: the path as the caller wrote it, for error messages.
            units: the unit of the file's coordinates, overriding what the file says.
            rate: frame rate in Hz, overriding (or supplying) the file's.
            max_frames: refuse captures with more frames than this.
            lenient: accept files the parser calls malformed where it can (C3D only); this
                can crash the process on corrupt files, so use it only in isolation.

        Raises:
            CaptureError: the file cannot be read; the message starts with ``display``.
        """


class ReadFunction(Protocol):
    def __call__(
        self,
        path: Path,
        *,
        display: str,
        units: str | None = None,
        rate: float | None = None,
        max_frames: int = MAX_FRAMES,
    ) -> Capture: ...


class FunctionReader(Reader):
    """A format whose reader is one function. ``lenient=True``: the function also takes the
    ``lenient`` keyword (C3D); otherwise ``lenient`` does not apply to it."""

    def __init__(
        self,
        name: str,
        suffixes: tuple[str, ...],
        function: ReadFunction,
        *,
        lenient: bool = False,
    ) -> None:
        self.name = name
        self.suffixes = suffixes
        self.function = function
        self.takes_lenient = lenient

    def read(
        self,
        path: Path,
        *,
        display: str,
        units: str | None = None,
        rate: float | None = None,
        max_frames: int = MAX_FRAMES,
        lenient: bool = False,
    ) -> Capture:
        extra: dict[str, Any] = {"lenient": lenient} if self.takes_lenient else {}
        return self.function(
            path, display=display, units=units, rate=rate, max_frames=max_frames, **extra
        )


#: Reader instances by lower-case suffix (with the dot).
READERS: dict[str, Reader] = {}


def register(reader: Reader) -> Reader:
    """Add ``reader`` to :data:`READERS` under each of its suffixes; return it."""
    for suffix in reader.suffixes:
        READERS[suffix.lower()] = reader
    return reader


def reader_for(path: Path, display: str) -> Reader:
    """Return the reader for ``path``'s suffix (case-insensitive), or raise a CaptureError."""
    suffix = path.suffix.lower()
    reader = READERS.get(suffix)
    if reader is None:
        known = ", ".join(sorted(READERS))
        raise fail(display, f"unsupported file type {path.suffix or '(none)'!r}; known: {known}")
    return reader
