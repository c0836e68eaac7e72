"""The reader base class and the registry that picks a reader by file suffix and, where several
formats share a suffix (``.csv``: plain columns, Vicon Nexus, OptiTrack Motive), by content:
a reader that defines :meth:`Reader.claims` is asked first, with the file's first
:data:`SNIFF_BYTES` bytes; the suffix's default reader takes the rest.

:func:`skip_reason` says why a file no reader takes is skipped (ingest lists them)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Protocol

from mdb.capture._common import MAX_FRAMES, fail
from mdb.capture.base import Capture


class Reader(ABC):
    """One capture format. Subclasses set :attr:`name` and :attr:`suffixes` and implement
    :meth:`read`; :func:`register` adds an instance to :data:`READERS`."""

    name: str = ""
    suffixes: tuple[str, ...] = ()

    def claims(self, head: bytes) -> bool:
        """Whether a file starting with ``head`` is in this format, for a suffix several
        readers share. The default claims nothing (the reader is the suffix's default)."""
        return False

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
    ``lenient`` keyword (C3D); otherwise ``lenient`` does not apply to it. ``sniff``: a test on
    the file's first bytes, for a format that shares its suffix with others."""

    def __init__(
        self,
        name: str,
        suffixes: tuple[str, ...],
        function: ReadFunction,
        *,
        lenient: bool = False,
        sniff: Callable[[bytes], bool] | None = None,
    ) -> None:
        self.name = name
        self.suffixes = suffixes
        self.function = function
        self.takes_lenient = lenient
        self.sniff = sniff

    def claims(self, head: bytes) -> bool:
        return self.sniff is not None and self.sniff(head)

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


#: Reader instances by lower-case suffix (with the dot): the suffix's default reader.
READERS: dict[str, Reader] = {}

#: Readers that share a suffix with the default and claim files by content, in order.
CLAIMANTS: dict[str, list[Reader]] = {}

#: Bytes of a file the claimants see.
SNIFF_BYTES = 4096

#: Why files of a suffix no reader takes are skipped (ingest lists them with the reason).
NOT_READ: dict[str, str] = {
    ".fbx": "FBX needs Autodesk's proprietary FBX SDK: export BVH or C3D",
    ".mvn": "Xsens MVN binary needs the MVN software: export MVNX or BVH",
    ".tak": "OptiTrack take needs Motive: export CSV or C3D",
    ".qtm": "Qualisys project needs QTM: export TSV or C3D",
    ".x2d": "Vicon raw camera data: export C3D",
    ".x1d": "Vicon raw camera data: export C3D",
    ".tdf": "BTS binary needs the BTS software: export C3D",
    ".mat": "MATLAB file has no standard capture layout: export C3D or CSV",
    ".npz": "NumPy arrays name no markers: export C3D, TRC or CSV",
    ".pkl": "a pickle names no markers and is unsafe to load: export C3D, TRC or CSV",
    ".mot": "OpenSim motion (joint angles, not positions): use the TRC",
    ".sto": "OpenSim storage (model outputs, not positions): use the TRC",
    ".vsk": "Vicon skeleton template (no motion)",
    ".asf": "ASF skeleton without an AMC motion beside it",
}


def register(reader: Reader, *, by_content: bool = False) -> Reader:
    """Add ``reader`` under each of its suffixes; return it.

    Args:
        by_content: the reader shares its suffixes with a default reader and takes only the
            files it :meth:`~Reader.claims`; otherwise it becomes the suffixes' default.
    """
    for suffix in reader.suffixes:
        if by_content:
            CLAIMANTS.setdefault(suffix.lower(), []).append(reader)
        else:
            READERS[suffix.lower()] = reader
    return reader


def known_suffixes() -> tuple[str, ...]:
    """Every suffix some reader takes, sorted."""
    return tuple(sorted(set(READERS) | set(CLAIMANTS)))


def reader_for(path: Path, display: str) -> Reader:
    """Return the reader for ``path``: a claimant of its suffix whose test the file's first
    bytes pass, else the suffix's default (case-insensitive); or raise a CaptureError."""
    suffix = path.suffix.lower()
    claimants = CLAIMANTS.get(suffix, [])
    if claimants:
        try:
            with path.open("rb") as f:
                head = f.read(SNIFF_BYTES)
        except OSError:
            head = b""  # the reader reports the problem
        for claimant in claimants:
            if claimant.claims(head):
                return claimant
    reader = READERS.get(suffix) or (claimants[0] if claimants else None)
    if reader is None:
        known = ", ".join(known_suffixes())
        why = NOT_READ.get(suffix)
        if why is not None:
            raise fail(display, why)
        raise fail(display, f"unsupported file type {path.suffix or '(none)'!r}; known: {known}")
    return reader


def is_companion(path: Path, *, siblings: Sequence[str] = ()) -> bool:
    """Whether ``path`` is read with another file of its folder (``siblings``: the names
    there), not by itself: an ASF skeleton beside AMC motions."""
    return path.suffix.lower() == ".asf" and any(s.lower().endswith(".amc") for s in siblings)


def skip_reason(path: Path, *, siblings: Sequence[str] = ()) -> str:
    """Why ingest skips ``path`` (a file no reader takes): a known format's explanation from
    :data:`NOT_READ`, an ASF read with its AMC motions, or an unknown suffix."""
    suffix = path.suffix.lower()
    if is_companion(path, siblings=siblings):
        return "ASF skeleton: read with the AMC motions beside it"
    if suffix in NOT_READ:
        return NOT_READ[suffix]
    return f"unknown file type {path.suffix or '(no suffix)'!r}"
