"""Vicon Nexus CSV exports: the ``Trajectories`` section.

Layout (Nexus 1.x and 2.x): optional leading sections (``Devices`` for analog and force data,
then ``Joints``, ``Segments``, ``Model Outputs``), each headed by its name on a line of its own,
then its rate (Hz) on the next line, a row of names (``Subject:Marker`` at each marker's X
column, blanks under Y and Z), a row of column roles (``Frame,Sub Frame,X,Y,Z,...``), a units
row (``,,mm,mm,mm,...``) and data rows; a blank line ends a section. Only ``Trajectories`` is
read. Empty cells are gaps. Units from the units row (all markers share one); ``units=``
overrides. Claimed from the ``.csv`` suffix by content: the first non-empty line is one of the
section names.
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
from mdb.capture.tables import float_table

SECTIONS = ("trajectories", "devices", "joints", "segments", "model outputs")


def _first_word(line: str) -> str:
    return line.strip().strip(",").strip().lower()


def claims(head: bytes) -> bool:
    """Whether a ``.csv`` starts like a Nexus export (its first non-empty line is a section)."""
    text = head.decode("latin-1", errors="replace").lstrip("\ufeff")
    for line in text.splitlines():
        if line.strip().strip(","):
            return _first_word(line) in SECTIONS
    return False


def read_vicon_csv(
    path: Path,
    *,
    display: str,
    units: str | None = None,
    rate: float | None = None,
    max_frames: int = MAX_FRAMES,
) -> Capture:
    """Read the Trajectories section of a Vicon Nexus CSV (module docstring).

    Returns:
        A Capture with ``positions`` ``(n_frames, n_markers, 3)`` metres, NaN at gaps.
    """
    lines = read_lines(path, display)
    found = [i for i, ln in enumerate(lines) if _first_word(ln) in SECTIONS]
    start = next((i for i in found if _first_word(lines[i]) == "trajectories"), None)
    if start is None:
        present = ", ".join(sorted({_first_word(lines[i]) for i in found})) or "none"
        raise fail(display, f"Vicon CSV has no Trajectories section (sections: {present})")
    if start + 4 >= len(lines):
        raise fail(display, "truncated Vicon CSV Trajectories header (needs 4 lines)")
    rows = list(csv.reader(lines[start + 1 : start + 5]))
    try:
        file_rate = float(rows[0][0])
    except (IndexError, ValueError):
        raise fail(
            display, f"Vicon CSV Trajectories rate {lines[start + 1]!r} is not a number"
        ) from None
    names, unit_row = rows[1], rows[3]
    roles = [r.strip().lower() for r in rows[2]]
    markers: list[tuple[str, int]] = []
    for c, name in enumerate(names):
        if name.strip() and roles[c : c + 3] == ["x", "y", "z"]:
            markers.append((name.strip(), c))
    if not markers:
        raise fail(display, "Vicon CSV Trajectories section names no marker X,Y,Z columns")
    end = start + 5
    while end < len(lines) and lines[end].strip().strip(","):
        end += 1
    body = list(csv.reader(lines[start + 5 : end]))
    if not body:
        raise fail(display, "Vicon CSV Trajectories section has no data rows")
    check_frame_count(display, len(body), max_frames)
    width = max(len(roles), max(c for _, c in markers) + 3)
    table = float_table(body, width, display, start + 6)
    index = np.array([[c, c + 1, c + 2] for _, c in markers])
    raw = table[:, index]
    declared = next((u.strip() for u in unit_row[2:] if u.strip()), None)
    unit, notes = resolve_units(display, declared, units, raw, what="the units row")
    frame_rate = check_rate(display, rate if rate is not None else file_rate)
    labels, label_notes = unique_labels([n for n, _ in markers], len(markers))
    frames = table[:, 0]
    times = None
    if np.isfinite(frames).all() and len(frames) > 1 and (np.diff(frames) > 0).all():
        times = (frames - frames[0]) / frame_rate
        if not (np.diff(frames) == 1).all():
            notes.append("frame numbers skip: times follow them")
    return build_capture(
        path=path,
        fmt="vicon-csv",
        rate=frame_rate,
        labels=labels,
        raw=raw,
        gaps=np.asarray(~np.isfinite(raw).all(axis=2), dtype=bool),
        scale=UNIT_SCALE[unit],
        units=unit,
        notes=[*notes, *label_notes],
        times=times,
    )


register(FunctionReader("vicon-csv", (".csv",), read_vicon_csv, sniff=claims), by_content=True)
