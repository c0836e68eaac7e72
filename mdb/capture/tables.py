"""Helpers for the text-table readers of vendor exports (Vicon Nexus and OptiTrack Motive CSV,
Qualisys TSV): cells to floats, and the decision of the unit from a declared name."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from mdb.capture._common import fail

_EMPTY = frozenset(("", "nan", "-nan", "na", "null", "n/a"))


def float_table(
    rows: Sequence[Sequence[str]], width: int, display: str, first_line: int
) -> NDArray[np.float64]:
    """``(len(rows), width)`` floats; empty and NaN cells are NaN, short rows padded with NaN.

    Args:
        rows: the cells of each data row.
        width: the number of columns kept (cells beyond are ignored when empty, else an error).
        display: the file, for messages.
        first_line: the file line number of ``rows[0]`` (1-based), for messages.

    Raises:
        CaptureError: a cell is not a number, or a row has values beyond ``width``.
    """
    table = np.full((len(rows), width), np.nan)
    for r, row in enumerate(rows):
        if len(row) > width and any(c.strip() for c in row[width:]):
            raise fail(display, f"line {first_line + r} has {len(row)} cells, the header {width}")
        for c, text in enumerate(row[:width]):
            t = text.strip()
            if t.lower() in _EMPTY:
                continue
            try:
                table[r, c] = float(t)
            except ValueError:
                raise fail(display, f"line {first_line + r}: {t!r} is not a number") from None
    return table


def rate_from_times(times: NDArray[np.float64]) -> float | None:
    """The rate of increasing time stamps (seconds), snapped to a whole Hz within 0.01 %, or
    None when there are fewer than two finite increasing stamps."""
    t = times[np.isfinite(times)]
    if t.size < 2:
        return None
    steps = np.diff(t)
    if not (steps > 0).all():
        return None
    return snap_rate(1.0 / float(np.median(steps)))


def snap_rate(rate: float) -> float:
    """A rate (Hz) from a period a file rounded (``.0083333`` s: 120 Hz): the whole number
    within 0.01 %, else as is."""
    return float(round(rate)) if abs(rate - round(rate)) < 1e-4 * rate else rate
