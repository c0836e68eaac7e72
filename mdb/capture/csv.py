"""CSV files with a header row: one column per coordinate, one row per frame.

Point columns are recognised by name, case-insensitively: ``<label>_x``, ``<label>.X``,
``<label> X`` or ``<label>[0]`` (``[1]``, ``[2]``; a fourth ``[3]`` column, the homogeneous 1
that kineticstoolkit writes, is ignored). Times come from a ``time``, ``time_s``, ``t`` or
``time (s)`` column, or from ``rate=``. Empty and ``NaN`` cells are gaps.

Rows without quotes are parsed in one compiled pass
(:func:`mdb.capture._common.parse_table`); a quoted file, or one with a bad cell, goes through
the csv module and the per-cell path, which names the line.

Units: ``units=`` if given. Otherwise a kineticstoolkit export (``[0]..[3]`` columns whose
``[3]`` is 1) is in metres, as kineticstoolkit always is; any other file is taken as mm, and a
note says so (with a hint when the data spread looks like metres).
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from mdb.capture._common import (
    MAX_FRAMES,
    UNIT_SCALE,
    TextFile,
    build_capture,
    check_frame_count,
    check_rate,
    checked_unit,
    fail,
    guess_units,
)
from mdb.capture.base import Capture
from mdb.capture.registry import FunctionReader, register
from mdb.capture.tables import snap_rate

TIME_COLUMNS = ("time", "time_s", "t", "time (s)", "time(s)")
_AXIS_PATTERNS = (
    re.compile(r"^(?P<label>.+?)[_.\s](?P<axis>[xyz])$", re.IGNORECASE),
    re.compile(r"^(?P<label>.+?)\[(?P<axis>[0-3])\]$"),
)
_INDEX_AXIS = {"0": "x", "1": "y", "2": "z", "3": "w"}
_EMPTY = frozenset(("", "nan", "NaN", "NAN", "-nan", "NA", "null"))


def _split_header(name: str) -> tuple[str, str] | None:
    """``(label, axis)`` for a point column name, axis one of x, y, z, w; else None."""
    text = name.strip()
    for pattern in _AXIS_PATTERNS:
        match = pattern.match(text)
        if match:
            axis = match["axis"].lower()
            return match["label"].strip(), _INDEX_AXIS.get(axis, axis)
    return None


def _delimiter(header: str) -> str:
    counts = {d: header.count(d) for d in (",", ";", "\t")}
    return max(counts, key=lambda d: counts[d]) if any(counts.values()) else ","


def _cell(text: str, display: str, line: int) -> float:
    t = text.strip()
    if t in _EMPTY:
        return np.nan
    try:
        return float(t)
    except ValueError:
        raise fail(display, f"line {line}: {t!r} is not a number") from None


def read_csv(  # noqa: C901, PLR0915 - the column styles, tried in order
    path: Path,
    *,
    display: str,
    units: str | None = None,
    rate: float | None = None,
    max_frames: int = MAX_FRAMES,
) -> Capture:
    """Read a CSV capture (see the module docstring for the column and unit rules).

    Returns:
        A Capture with ``positions`` ``(n_frames, n_points, 3)`` in metres.
    """
    text = TextFile(path, display)
    head = text.head(1)
    if not head or not head[0].strip():
        raise fail(display, "has no header row")
    delim = _delimiter(head[0])
    try:
        header = [h.strip() for h in next(csv.reader(head, delimiter=delim))]
    except csv.Error as exc:
        raise fail(display, f"unreadable CSV header ({exc})") from None
    width = len(header)
    # The numbers first: a quote in a data row makes its cell no number (or splits it into
    # more cells than the header's), so quotes are looked for only where the table fails.
    table_text = text.table(1, delimiter=delim, n_cols=width, empty=_EMPTY)
    rows_fit = (
        table_text is not None and table_text.fields[~table_text.blank].max(initial=0) <= width
    )
    quoted = not rows_fit and text.has(b'"') and any('"' in ln for ln in text.lines[1:])
    if quoted:
        table_text = None
        try:
            rows = list(csv.reader(text.lines[1:], delimiter=delim))
        except csv.Error as exc:  # an unbalanced quote can swallow the rest of the file
            raise fail(display, f"unreadable CSV ({exc})") from None
        body = [r for r in rows if any(c.strip() for c in r)]
    else:
        if table_text is not None:
            keep = ~table_text.blank
            body = [[]] * int(keep.sum())  # rows split only if the per-cell path is needed
        else:
            blank = " \t\r" + delim
            body_lines = [ln for ln in text.lines[1:] if ln.strip(blank)]
            body = [[]] * len(body_lines)
    if not body:
        raise fail(display, "has a header but no data rows")
    check_frame_count(display, len(body), max_frames)

    time_col = next((i for i, h in enumerate(header) if h.lower() in TIME_COLUMNS), None)
    columns: dict[str, dict[str, int]] = {}
    for i, name in enumerate(header):
        parsed = _split_header(name)
        if parsed is not None and i != time_col:
            label, axis = parsed
            columns.setdefault(label, {})[axis] = i
    labels = [lab for lab, axes in columns.items() if {"x", "y", "z"} <= axes.keys()]
    notes: list[str] = []
    if not labels:
        shown = ", ".join(header[:8]) + (", ..." if len(header) > 8 else "")
        raise fail(
            display,
            f"no point columns (<label>_x, <label>.X, <label> X or <label>[0]); columns: {shown}",
        )
    incomplete = [lab for lab in columns if lab not in labels]
    if incomplete:
        notes.append(f"ignored {len(incomplete)} labels without x, y and z columns")

    if table_text is not None and table_text.fields[keep].max() > width:
        table_text = None
        blank = " \t\r" + delim
        body_lines = [ln for ln in text.lines[1:] if ln.strip(blank)]
    if not quoted and table_text is None:  # the per-cell path names the bad line
        body = [ln.split(delim) for ln in body_lines]
    if table_text is not None:
        table: np.ndarray = table_text.values if keep.all() else table_text.values[keep]
    else:
        table = np.full((len(body), width), np.nan)
        for r, row in enumerate(body):
            if len(row) > width:
                raise fail(display, f"line {r + 2} has {len(row)} cells, the header {width}")
            table[r, : len(row)] = [_cell(c, display, r + 2) for c in row]

    index = np.array([[columns[lab][a] for a in "xyz"] for lab in labels])
    # (n_frames, n_points, 3): a view of the table where the columns run in order (the
    # positions are copied from it as they are scaled), else gathered into a C-ordered array
    first = int(index[0, 0])
    if np.array_equal(index.ravel(), np.arange(first, first + index.size)):
        raw = table[:, first : first + index.size].reshape(table.shape[0], len(labels), 3)
    else:
        raw = np.empty((table.shape[0], len(labels), 3))
        np.take(table, index, axis=1, out=raw)
    gaps = np.zeros(raw.shape[:2], dtype=bool)  # build_capture adds the points not finite

    if units is not None:
        unit = checked_unit(display, units)
    elif _is_kineticstoolkit(columns, labels, table):
        unit = "m"
        notes.append("kineticstoolkit export ([0]..[3] columns): units m")
    else:
        unit = "mm"
        guessed, _ = guess_units(raw)
        hint = "; the data spread looks like metres, pass units='m' if so" if guessed == "m" else ""
        notes.append(f"units not stated: assumed mm{hint}")

    times = None
    if rate is not None:
        frame_rate = check_rate(display, rate)
    elif time_col is not None:
        t = table[:, time_col]
        steps = np.diff(t)
        if not np.isfinite(t).all() or (len(t) > 1 and not (steps > 0).all()):
            raise fail(display, f"column {header[time_col]!r} is not increasing")
        if len(t) < 2:
            raise fail(display, "one frame and no rate: pass rate=")
        frame_rate = snap_rate(1.0 / float(np.median(steps)))
        times = t - t[0]
    else:
        raise fail(display, f"no time column ({', '.join(TIME_COLUMNS[:3])}) and no rate= given")
    return build_capture(
        path=path,
        fmt="csv",
        rate=frame_rate,
        labels=tuple(labels),
        raw=raw,
        gaps=gaps,
        scale=UNIT_SCALE[unit],
        units=unit,
        notes=notes,
        times=times,
    )


def _is_kineticstoolkit(
    columns: dict[str, dict[str, int]], labels: list[str], table: np.ndarray
) -> bool:
    """True when every point has a ``[3]`` column holding 1 wherever it is not a gap."""
    if not all("w" in columns[lab] for lab in labels):
        return False
    w = table[:, [columns[lab]["w"] for lab in labels]]
    finite = np.isfinite(w)
    return bool(finite.any() and np.all(w[finite] == 1.0))


register(FunctionReader("csv", (".csv",), read_csv))
