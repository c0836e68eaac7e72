"""Which axis of a capture points up: the one rule every later stage reads from the store.

Animation formats put the vertical on y (BVH, and so every CMU skeleton); motion-capture labs
(C3D, TRC, CSV exports) and pen tablets on z (a tablet's plane is x-y). The answer is decided
here, once, at ingest, and kept with the capture (``captures.vertical``): playback, the composer
and the web view ask the store and never guess from the format again.
"""

from __future__ import annotations

from mdb.capture.base import Capture

#: Formats whose files are y-up by convention.
Y_UP_FORMATS = frozenset({"bvh"})


def vertical_axis(capture: Capture) -> str:
    """The capture's vertical axis: ``"y"`` or ``"z"`` (see the module's docstring)."""
    return "y" if capture.format.lower() in Y_UP_FORMATS else "z"
