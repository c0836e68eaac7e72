"""OptiTrack Motive CSV exports (format versions 1.1 to 1.23).

Layout: a first line of ``key,value`` pairs (``Format Version,1.23,Take Name,...,Export Frame
Rate,120.000000,...,Length Units,Meters,...``), a blank line, then header rows: ``Type``
(``Marker``, ``Rigid Body``, ``Rigid Body Marker``, ``Bone``, ``Bone Marker``), ``Name``
(``Skeleton:RHand``, ``Unlabeled 1000``), ``ID``, the quantity (``Position``, ``Rotation``,
``Mean Marker Error``, ``Marker Quality``) and the axis row starting ``Frame,Time (Seconds)``;
then data rows. Points are the ``Position`` X, Y, Z columns of markers, bones (a skeleton
segment's origin: ``RHand`` is at the wrist) and rigid bodies; ``Rigid Body Marker`` and
``Bone Marker`` columns (the expected, not the measured, marker positions) are left out.
Empty cells are gaps. Units: ``Length Units`` (Motive exports metres by default), else a guess
from the spread; ``units=`` overrides. Rate: ``Export Frame Rate``, else the time column.
Claimed from the ``.csv`` suffix by content (a first line starting ``Format Version,``).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from mdb.capture._common import (
    MAX_FRAMES,
    UNIT_SCALE,
    build_capture,
    check_frame_count,
    check_rate,
    fail,
    read_lines,
    resolve_units,
    unique_labels,
)
from mdb.capture.base import Capture
from mdb.capture.registry import FunctionReader, register
from mdb.capture.tables import float_table, rate_from_times

_KEPT_TYPES = ("marker", "bone", "rigid body")


def claims(head: bytes) -> bool:
    """Whether a ``.csv`` starts like a Motive export."""
    return head.lstrip(b"\xef\xbb\xbf").startswith(b"Format Version,")


def read_motive_csv(
    path: Path,
    *,
    display: str,
    units: str | None = None,
    rate: float | None = None,
    max_frames: int = MAX_FRAMES,
) -> Capture:
    """Read an OptiTrack Motive CSV export (module docstring).

    Returns:
        A Capture with ``positions`` ``(n_frames, n_points, 3)`` metres, NaN at gaps.
    """
    lines = read_lines(path, display)
    rows = list(csv.reader(lines))
    meta_cells = rows[0] if rows else []
    meta = {
        meta_cells[i].strip().lower(): meta_cells[i + 1].strip()
        for i in range(0, len(meta_cells) - 1, 2)
    }
    axis_at = next(
        (i for i, r in enumerate(rows[:12]) if r and r[0].strip().lower() == "frame"), None
    )
    if axis_at is None:
        raise fail(display, "Motive CSV has no 'Frame,Time' header row in its first 12 lines")
    header = {r[0].strip().lower() if r else "": r for r in rows[1:axis_at] if r}
    axes = [c.strip().lower() for c in rows[axis_at]]
    # the rows before the axis row: Type, Name, ID, quantity; older files lack the labels in
    # the first cell, so take them by position when the names are not there
    above = [r for r in rows[1:axis_at] if any(c.strip() for c in r)]
    types = header.get("type") or (above[0] if len(above) >= 3 else [])
    names = header.get("name") or (above[1] if len(above) >= 3 else [])
    quantity = above[-1] if above else []
    if not names:
        raise fail(display, "Motive CSV has no 'Name' header row")
    points: list[tuple[str, int]] = []
    for c in range(len(axes) - 2):
        kind = types[c].strip().lower() if c < len(types) else "marker"
        what = quantity[c].strip().lower() if c < len(quantity) else "position"
        if (
            axes[c : c + 3] == ["x", "y", "z"]
            and kind in _KEPT_TYPES
            and what == "position"
            and c < len(names)
            and names[c].strip()
        ):
            points.append((names[c].strip(), c))
    if not points:
        raise fail(display, "Motive CSV has no marker, bone or rigid-body Position X,Y,Z columns")
    body = [r for r in rows[axis_at + 1 :] if any(c.strip() for c in r)]
    if not body:
        raise fail(display, "Motive CSV has no data rows")
    check_frame_count(display, len(body), max_frames)
    table = float_table(body, len(axes), display, axis_at + 2)
    raw = table[:, np.array([[c, c + 1, c + 2] for _, c in points])]
    unit, notes = resolve_units(
        display, meta.get("length units"), units, raw, what="'Length Units'"
    )
    times = table[:, 1] if len(axes) > 1 and axes[1].startswith("time") else None
    if rate is not None:
        frame_rate = check_rate(display, rate)
    else:
        declared = meta.get("export frame rate") or meta.get("capture frame rate")
        try:
            frame_rate = check_rate(display, float(declared)) if declared else 0.0
        except ValueError:
            frame_rate = 0.0
        if not frame_rate:
            guessed = rate_from_times(times) if times is not None else None
            if guessed is None:
                raise fail(display, "Motive CSV states no frame rate and has no times; pass rate=")
            frame_rate = guessed
    labels, label_notes = unique_labels([n for n, _ in points], len(points))
    version = meta.get("format version")
    if version:
        notes.insert(0, f"Motive CSV format {version}")
    good_times = times is not None and np.isfinite(times).all() and (np.diff(times) > 0).all()
    return build_capture(
        path=path,
        fmt="motive-csv",
        rate=frame_rate,
        labels=labels,
        raw=raw,
        gaps=np.asarray(~np.isfinite(raw).all(axis=2), dtype=bool),
        scale=UNIT_SCALE[unit],
        units=unit,
        notes=[*notes, *label_notes],
        times=(times - times[0]) if good_times and times is not None else None,
    )


register(FunctionReader("motive-csv", (".csv",), read_motive_csv, sniff=claims), by_content=True)
