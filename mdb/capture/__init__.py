"""Capture files in, :class:`Capture` and :class:`Track` records out.

One reader per format, chosen by suffix (case-insensitive) from :data:`READERS`:
``.c3d`` (ezc3d), ``.trc``, ``.bvh``, ``.csv`` and ``.svc``. Positions are in metres.
"""

from __future__ import annotations

from mdb.capture import (  # noqa: F401  (each registers its reader)
    asf,
    bvh,
    c3d,
    csv,
    motive_csv,
    mvnx,
    qualisys,
    svc,
    trc,
    vicon_csv,
)
from mdb.capture._common import MAX_FRAMES, UNIT_SCALE
from mdb.capture.base import Capture, Track
from mdb.capture.effectors import extract_tracks
from mdb.capture.isolated import read_capture_isolated
from mdb.capture.landmarks import Landmark, Landmarks, find_landmarks
from mdb.capture.read import read_capture
from mdb.capture.registry import READERS, Reader, known_suffixes, register
from mdb.capture.vertical import vertical_axis

#: The suffixes a reader is registered for, lower case with the dot.
SUFFIXES: tuple[str, ...] = known_suffixes()

__all__ = [
    "MAX_FRAMES",
    "READERS",
    "SUFFIXES",
    "UNIT_SCALE",
    "Capture",
    "Landmark",
    "Landmarks",
    "Reader",
    "Track",
    "extract_tracks",
    "find_landmarks",
    "read_capture",
    "read_capture_isolated",
    "register",
    "vertical_axis",
]
