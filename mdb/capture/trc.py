"""TRC files (Motion Analysis, OpenSim): a tab-separated header read by field name, one row per
frame.

Headers lie, so the reader trusts the data where it is unambiguous:

* the marker names on line 4 decide the number of points; a different ``NumMarkers`` or
  ``NumFrames`` is only noted, values beyond the named markers are ignored (and noted), and a
  short row has gaps at its end;
* empty header fields (double tabs) are skipped before names and values are paired;
* times come from the ``Frame#`` column and the rate, so a file may start at frame 23;
* a file without marker names is read only if every row has the same number of coordinates
  (points are then called ``M1``, ``M2``...); otherwise the columns cannot be assigned;
* a header ``NumFrames`` larger (or smaller) than the rows present is noted and the rows present
  are read;
* fields are tab-separated, or comma-separated where line 2 holds commas and no tab;
* a marker whose three coordinates are exactly ``0 0 0`` in a row is a gap there (the
  convention of Motion Analysis and of C3D), as are empty cells.

The numbers are parsed in one compiled pass (:func:`mdb.capture._common.parse_table`); only a
file with a cell that is not a number goes through the per-cell path, which names the line.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mdb.capture._common import (
    MAX_FRAMES,
    UNIT_SCALE,
    TextFile,
    all_xyz,
    build_capture,
    check_frame_count,
    check_rate,
    fail,
    is_number,
    resolve_units,
)
from mdb.capture.base import Capture
from mdb.capture.registry import FunctionReader, register

_HEADER_LINES = 5  # PathFileType, field names, values, marker names, X1 Y1 Z1...


def _delimiter(lines: list[str]) -> str:
    """Tab, or comma where the field-name line holds commas and no tab."""
    names = lines[1] if len(lines) > 1 else ""
    return "," if "\t" not in names and "," in names else "\t"


def _header(lines: list[str], display: str, delim: str) -> dict[str, str]:
    if len(lines) < 3:
        raise fail(display, f"truncated TRC header ({len(lines)} of {_HEADER_LINES} lines)")
    keys = [k.strip() for k in lines[1].split(delim) if k.strip()]
    values = [v.strip() for v in lines[2].split(delim) if v.strip()]
    if "DataRate" not in keys and "CameraRate" not in keys:
        raise fail(display, "is not a TRC file (no DataRate field on line 2)")
    if len(keys) != len(values):
        raise fail(
            display, f"TRC header has {len(keys)} field names but {len(values)} values on line 3"
        )
    return dict(zip(keys, values, strict=True))


def _number(header: dict[str, str], key: str) -> float | None:
    try:
        value = float(header[key])
    except (KeyError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _parse_rows(
    rows: list[list[str]], width: int, display: str, line_numbers: list[int]
) -> tuple[np.ndarray, np.ndarray, int]:
    """Numbers of the data rows: ``(frame numbers, (n, width) coordinates, rows with extras)``."""
    n = len(rows)
    coords = np.full((n, width), np.nan)
    frames = np.full(n, np.nan)
    extra = 0
    for i, fields in enumerate(rows):
        try:
            frames[i] = float(fields[0]) if fields[0].strip() else np.nan
            values = fields[2 : 2 + width]
            coords[i, : len(values)] = [float(v) if v.strip() else np.nan for v in values]
        except ValueError:
            bad = next(v for v in fields if v.strip() and not is_number(v))
            raise fail(
                display, f"line {line_numbers[i]}: {bad.strip()!r} is not a number"
            ) from None
        if any(v.strip() for v in fields[2 + width :]):
            extra += 1
    return frames, coords, extra


def read_trc(  # noqa: C901, PLR0915 - the header's fields, then the rows: one format
    path: Path,
    *,
    display: str,
    units: str | None = None,
    rate: float | None = None,
    max_frames: int = MAX_FRAMES,
) -> Capture:
    """Read a TRC file (see the module docstring for the tolerance rules).

    Returns:
        A Capture with ``positions`` ``(n_frames, n_points, 3)`` in metres.
    """
    text = TextFile(path, display)
    lines = text.head(_HEADER_LINES)
    delim = _delimiter(lines)
    header = _header(lines, display, delim)
    if len(lines) < _HEADER_LINES - 1:
        raise fail(display, f"truncated TRC header ({len(lines)} of {_HEADER_LINES} lines)")
    notes: list[str] = []
    if delim == ",":
        notes.append("comma-separated TRC")

    claimed_frames = int(_number(header, "NumFrames") or 0)
    claimed_markers = int(_number(header, "NumMarkers") or 0)

    names = [x.strip() for x in lines[3].split(delim)[2:] if x.strip()]
    data_start = _HEADER_LINES if len(lines) > 4 and not _is_data(lines[4], delim) else 4
    if not names:
        data = text.lines[data_start:]
        body = _rows(data, delim)
        if not body:
            raise fail(display, "holds no data rows")
        check_frame_count(display, len(body), max_frames)
        widths = {_width(ln.split(delim)) for ln in body}
        if len(widths) != 1 or min(widths) % 3 or min(widths) == 0:
            lo, hi = min(widths), max(widths)
            raise fail(
                display,
                f"no marker names and rows hold {lo}..{hi} values: cannot tell which column is "
                "which marker",
            )
        names = [f"M{i + 1}" for i in range(min(widths) // 3)]
        notes.append(f"no marker names; points labelled M1..M{len(names)}")

    width = 3 * len(names)
    table = text.table(data_start, delimiter=delim, n_cols=2 + width)
    if table is not None:
        # rows with a delimiter and a non-empty field (",,,," in a comma TRC is no frame)
        keep = ~table.blank & (table.fields >= 2)
        n_rows = int(keep.sum())
    else:
        data = text.lines[data_start:]
        body = _rows(data, delim)
        n_rows = len(body)
    if not n_rows:
        raise fail(display, "holds no data rows")
    check_frame_count(display, n_rows, max_frames)
    if claimed_markers != len(names):
        notes.append(f"header says {claimed_markers} markers, {len(names)} are named")
    if claimed_frames > n_rows:
        notes.append(
            f"header says {claimed_frames} frames, {n_rows} rows found: read the rows present"
        )
    elif claimed_frames != n_rows:
        notes.append(f"header says {claimed_frames} frames, {n_rows} rows found")

    if table is None:  # a cell is not a number: the per-cell path names it
        rows = [ln.split(delim) for ln in body]
        numbers = [data_start + 1 + i for i, ln in enumerate(data) if _is_row(ln, delim)]
        frames, coords, extra = _parse_rows(rows, width, display, numbers)
    else:
        values = table.values if n_rows == len(keep) else table.values[keep]
        frames, coords = values[:, 0], values[:, 2:]
        extra = int(table.extra[keep].sum())
    if extra:
        notes.append(f"{extra} rows hold values beyond the {len(names)} named markers; ignored")
    # a view of the table's columns: build_capture copies it as it scales it
    raw = coords.reshape(n_rows, len(names), 3)
    zeros = all_xyz(raw == 0.0)
    gaps = zeros  # build_capture adds the points that are not finite
    if zeros.any():
        notes.append(f"{int(zeros.sum())} marker positions of exactly 0 0 0 read as gaps")

    unit, unit_notes = resolve_units(display, header.get("Units"), units, raw, what="Units")
    notes += unit_notes

    file_rate = _number(header, "DataRate") or _number(header, "CameraRate")
    frame_rate = check_rate(display, rate if rate is not None else (file_rate or 0.0))
    steps = np.diff(frames)
    if np.isfinite(frames).all() and (steps > 0).all():
        times = (frames - frames[0]) / frame_rate
        if frames[0] != 1:
            notes.append(f"first frame is {frames[0]:g}")
    else:
        times = np.arange(n_rows, dtype=np.float64) / frame_rate
        notes.append("Frame# column not increasing; times from the row order")
    return build_capture(
        path=path,
        fmt="trc",
        rate=frame_rate,
        labels=tuple(names),
        raw=raw,
        gaps=gaps,
        scale=UNIT_SCALE[unit],
        units=unit,
        notes=notes,
        times=times,
    )


def _is_data(line: str, delim: str) -> bool:
    first = line.split(delim, 1)[0].strip()
    return bool(first) and is_number(first)


def _is_row(line: str, delim: str) -> bool:
    """A data row: a line with a delimiter and a field that is not empty."""
    return bool(line.strip(" \t\r" + delim)) and delim in line


def _rows(lines: list[str], delim: str) -> list[str]:
    """The data rows of ``lines``."""
    return [ln for ln in lines if _is_row(ln, delim)]


def _width(row: list[str]) -> int:
    """Number of coordinate fields of a row (after frame and time), trailing empties dropped."""
    n = len(row) - 2
    for v in reversed(row[2:]):
        if v.strip():
            break
        n -= 1
    return n


register(FunctionReader("trc", (".trc",), read_trc))
