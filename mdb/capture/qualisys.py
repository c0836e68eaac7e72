"""Qualisys Track Manager TSV exports of 3D data (``.tsv``).

Layout: header lines of a key and tab-separated values (``NO_OF_FRAMES``, ``NO_OF_MARKERS``,
``FREQUENCY``, ``TIME_STAMP``, ``DATA_INCLUDED 3D``, ``MARKER_NAMES`` with one name per marker,
``TRAJECTORY_TYPES``...), then either a column row (``Frame Time LFHD X LFHD Y ...``, QTM 2.x)
or the data directly (older exports: three values per marker, or with frame and time in front).
QTM writes missing markers as ``0 0 0`` (or empty cells): both are gaps. Units: QTM exports
millimetres; ``units=`` overrides. Rate: ``FREQUENCY``. 6DOF and skeleton exports (no
``MARKER_NAMES``) are refused with a one-line error.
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
    is_number,
    read_lines,
    unique_labels,
)
from mdb.capture.base import Capture
from mdb.capture.registry import FunctionReader, register
from mdb.capture.tables import float_table


def read_qualisys(
    path: Path,
    *,
    display: str,
    units: str | None = None,
    rate: float | None = None,
    max_frames: int = MAX_FRAMES,
) -> Capture:
    """Read a QTM 3D TSV export (module docstring).

    Returns:
        A Capture with ``positions`` ``(n_frames, n_markers, 3)`` metres, NaN at gaps.
    """
    size = file_size(path, display)
    lines = read_lines(path, display)
    meta: dict[str, list[str]] = {}
    at = 0
    while at < len(lines):
        cells = lines[at].rstrip("\r\n").split("\t")
        key = cells[0].strip()
        if not key or not key.replace("_", "").isalpha() or not key.isupper():
            break
        meta[key] = [c.strip() for c in cells[1:]]
        at += 1
    if "MARKER_NAMES" not in meta:
        kinds = ", ".join(meta.get("DATA_INCLUDED", [])) or "no MARKER_NAMES"
        raise fail(display, f"not a Qualisys 3D TSV export ({kinds}); export 3D data")
    names = [n for n in meta["MARKER_NAMES"] if n]
    if not names:
        raise fail(display, "Qualisys TSV MARKER_NAMES is empty")
    columns = None
    if at < len(lines) and not is_number(lines[at].split("\t")[0]):
        columns = [c.strip() for c in lines[at].split("\t")]
        at += 1
    body = [ln.split("\t") for ln in lines[at:] if ln.strip()]
    if not body:
        raise fail(display, "Qualisys TSV has no data rows")
    claimed = _int(meta.get("NO_OF_FRAMES"))
    if claimed is not None and claimed * len(names) * 3 * 2 > size:
        notes_frames = f"NO_OF_FRAMES {claimed} is more than the file holds; rows present read"
    else:
        notes_frames = ""
    check_frame_count(display, len(body), max_frames)
    width = max(len(r) for r in body)
    table = float_table(body, width, display, at + 1)
    if columns is not None and f"{names[0]} X" in columns:
        first = columns.index(f"{names[0]} X")
    else:
        first = width - 3 * len(names)  # frame/time columns, if any, come first
    if first < 0:
        raise fail(display, f"rows hold {width} values, fewer than 3 x {len(names)} markers")
    raw = table[:, first : first + 3 * len(names)].reshape(len(body), len(names), 3)
    gaps = ~np.isfinite(raw).all(axis=2) | (raw == 0.0).all(axis=2)
    notes = [notes_frames] if notes_frames else []
    unit = checked_unit(display, units) if units is not None else "mm"
    if units is None:
        notes.append("QTM exports millimetres: units mm")
    file_rate = _float(meta.get("FREQUENCY"))
    if rate is not None:
        frame_rate = check_rate(display, rate)
    elif file_rate is None:
        raise fail(display, "Qualisys TSV has no FREQUENCY; pass rate=")
    else:
        frame_rate = check_rate(display, file_rate)
    labels, label_notes = unique_labels(names, len(names))
    return build_capture(
        path=path,
        fmt="qualisys",
        rate=frame_rate,
        labels=labels,
        raw=raw,
        gaps=gaps,
        scale=UNIT_SCALE[unit],
        units=unit,
        notes=[*notes, *label_notes],
    )


def _int(values: list[str] | None) -> int | None:
    try:
        return int(values[0]) if values else None
    except ValueError:
        return None


def _float(values: list[str] | None) -> float | None:
    try:
        return float(values[0]) if values else None
    except ValueError:
        return None


register(FunctionReader("qualisys", (".tsv",), read_qualisys))
