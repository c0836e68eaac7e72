"""Capture files in, :class:`Capture` and :class:`Track` records out.

One reader per format, chosen by suffix (case-insensitive) from :data:`READERS`:
``.c3d`` (ezc3d), ``.trc``, ``.bvh``, ``.csv`` and ``.svc``. Positions are in metres.
"""

from __future__ import annotations

from mdb.capture import bvh, c3d, csv, svc, trc  # noqa: F401  (each registers its reader)
from mdb.capture._common import MAX_FRAMES, UNIT_SCALE
from mdb.capture.base import Capture, Track
from mdb.capture.effectors import LEFT_WRIST_ALIASES, WRIST_ALIASES, extract_tracks
from mdb.capture.isolated import read_capture_isolated
from mdb.capture.read import read_capture
from mdb.capture.registry import READERS, Reader, register
from mdb.capture.vertical import vertical_axis

#: The suffixes a reader is registered for, lower case with the dot.
SUFFIXES: tuple[str, ...] = tuple(sorted(READERS))

__all__ = [
    "LEFT_WRIST_ALIASES",
    "MAX_FRAMES",
    "READERS",
    "SUFFIXES",
    "UNIT_SCALE",
    "WRIST_ALIASES",
    "Capture",
    "Reader",
    "Track",
    "extract_tracks",
    "read_capture",
    "read_capture_isolated",
    "register",
    "vertical_axis",
]
