"""Reading a capture file in this process: the reader is chosen by suffix."""

from __future__ import annotations

import os
from pathlib import Path

from mdb.capture._common import MAX_FRAMES
from mdb.capture.base import Capture
from mdb.capture.registry import reader_for


def read_capture(
    path: str | os.PathLike[str],
    *,
    units: str | None = None,
    rate: float | None = None,
    max_frames: int = MAX_FRAMES,
    lenient: bool = False,
) -> Capture:
    """Read a capture file with the reader for its suffix (case-insensitive).

    Args:
        path: a ``.c3d``, ``.trc``, ``.bvh``, ``.csv`` or ``.svc`` file.
        units: the unit of the file's coordinates ("mm", "cm", "m", "in", "cmu"; "tablet" for
            SVC), overriding what the file says or what the reader would guess.
        rate: frame rate in Hz, overriding (or, for CSV without a time column, supplying) the
            file's.
        max_frames: refuse captures with more frames than this.
        lenient: let the C3D parser accept files it calls "not standard". A corrupt file can
            then crash this process: prefer :func:`read_capture_isolated` for that.

    Returns:
        The Capture: ``positions`` ``(n_frames, n_points, 3)`` float64 in metres, NaN at gaps.

    Raises:
        CaptureError: a one-line message starting with ``path`` as given.
    """
    display = os.fspath(path)
    file = Path(display)
    reader = reader_for(file, display)
    return reader.read(
        file, display=display, units=units, rate=rate, max_frames=max_frames, lenient=lenient
    )
