"""SVC files: pen-tablet handwriting (BDALab / Wacom), one point called ``pen``.

The first line is the sample count; each row holds ``x y timestamp pen_status azimuth altitude
pressure``. Two flavours occur:

* raw device data (integers, time in milliseconds): x and y in tablet units, taken as a
  5080 lines-per-inch Wacom digitiser (1 unit = 25.4 / 5080 = 0.005 mm), the default of
  BDALab's ``handwriting-sample`` package; ``Capture.units`` is ``"tablet"``;
* transformed data (decimals, time in seconds): x and y already in mm.

The flavour is told by the time column: a median step of at least 1 means milliseconds. z is 0.
Pen-up samples (status 0, the pen hovering within range) are kept as they are: they are real
pen motion, and whether to use them is the analysis' choice; ``notes`` gives their count.
``units=`` overrides the x/y unit (``"tablet"`` or a length unit).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mdb.capture._common import (
    MAX_FRAMES,
    UNIT_SCALE,
    build_capture,
    check_frame_count,
    check_rate,
    checked_unit,
    fail,
    file_size,
    read_lines,
)
from mdb.capture.base import Capture
from mdb.capture.registry import FunctionReader, register

#: Metres per raw tablet unit (5080 lpi).
TABLET_UNIT_M = 0.0254 / 5080
_COLUMNS = 7


def read_svc(
    path: Path,
    *,
    display: str,
    units: str | None = None,
    rate: float | None = None,
    max_frames: int = MAX_FRAMES,
) -> Capture:
    """Read an SVC handwriting file (see the module docstring).

    Returns:
        A Capture with one point ``pen``, ``positions`` ``(n_frames, 1, 3)`` in metres, z = 0.
    """
    size = file_size(path, display)
    lines = [ln for ln in read_lines(path, display) if ln.strip()]
    count_text = lines[0].strip() if lines else ""
    if not count_text.isdigit():
        raise fail(display, f"is not an SVC file (first line {count_text[:20]!r} is not a count)")
    count = int(count_text)
    if count * 2 * _COLUMNS > size:
        raise fail(display, f"claims {count} samples, more than the {size}-byte file can hold")
    check_frame_count(display, count, max_frames)
    try:
        values = np.array(" ".join(lines[1:]).split(), dtype=np.float64)
    except ValueError:
        raise fail(display, "SVC data holds a value that is not a number") from None
    if values.size == 0 or values.size % _COLUMNS:
        raise fail(display, f"SVC data has {values.size} values, not rows of {_COLUMNS}")
    data = values.reshape(-1, _COLUMNS)
    notes: list[str] = []
    if data.shape[0] != count:
        notes.append(f"first line says {count} samples, {data.shape[0]} found")

    stamps = data[:, 2]
    steps = np.diff(stamps)
    if data.shape[0] > 1 and not (steps >= 0).all():
        raise fail(display, "SVC timestamps go backwards")
    raw_device = data.shape[0] > 1 and float(np.median(steps)) >= 1.0
    times = (stamps - stamps[0]) / (1000.0 if raw_device else 1.0)

    if units is None:
        unit = "tablet" if raw_device else "mm"
    elif units.strip().lower() == "tablet":
        unit = "tablet"
    else:
        unit = checked_unit(display, units)
    scale = TABLET_UNIT_M if unit == "tablet" else UNIT_SCALE[unit]
    if unit == "tablet":
        notes.append("x, y in tablet units, assumed 5080 lpi (0.005 mm)")

    if rate is not None:
        frame_rate = check_rate(display, rate)
    else:
        # The tablet's clock ticks unevenly (7 or 8 ms): the rate is 1 / median step.
        dt = np.diff(times)
        dt = dt[dt > 0]
        if dt.size == 0:
            raise fail(display, "cannot tell the sampling rate (one time stamp); pass rate=")
        frame_rate = check_rate(display, 1.0 / float(np.median(dt)))
    pen_up = int((data[:, 3] == 0).sum())
    notes.append(f"{pen_up} of {data.shape[0]} samples pen-up (hovering), kept")

    raw = np.zeros((data.shape[0], 1, 3))
    raw[:, 0, :2] = data[:, :2]
    return build_capture(
        path=path,
        fmt="svc",
        rate=frame_rate,
        labels=("pen",),
        raw=raw,
        gaps=np.zeros((data.shape[0], 1), dtype=bool),
        scale=scale,
        units=unit,
        notes=notes,
        times=times,
    )


register(FunctionReader("svc", (".svc",), read_svc))
