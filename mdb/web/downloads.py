"""The files the pages offer for download: a clip's capture file, its samples and targets
(CSV, JSON), and a composition (CSV, C3D). No HTTP here: each function returns the bytes,
their media type and a file name (``mdb.web.app`` sends them as attachments).

CSV files are what ``mdb ingest`` reads back: a ``time`` column (s) and ``<label>_x``,
``_y``, ``_z`` columns in millimetres, one triple per stored point (``Clip.points``).
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mdb.errors import MdbError, UnknownClipError
from mdb.targets import target_times

if TYPE_CHECKING:
    from mdb.compose.records import Composition
    from mdb.store import Clip, ClipData, Store

#: The downloads of a clip: the route's suffix -> (what, format).
CLIP_FILES = {
    "samples.csv": ("samples", "csv"),
    "samples.json": ("samples", "json"),
    "targets.csv": ("targets", "csv"),
    "targets.json": ("targets", "json"),
}
#: The downloads of a composition (``mdb compose --out``'s formats but JSON, which
#: ``/compose.json`` already is).
COMPOSITION_FORMATS = ("csv", "c3d")


@dataclass(frozen=True)
class Download:
    """A file to send: its bytes, media type and the name to save it under."""

    body: bytes
    media_type: str
    filename: str


class CaptureGone(UnknownClipError):
    """The capture file of a clip is no longer where it was ingested from, or has changed
    (a 404: the store keeps the clip, not the file)."""


def _stem(name: str) -> str:
    """A file-name stem for a clip name: path separators and control characters replaced."""
    text = "".join("_" if c in '/\\:*?"<>|' or ord(c) < 32 else c for c in name)
    return text.strip(". ") or "clip"


def columns(clip: Clip) -> list[str]:
    """The coordinate column names of a clip's samples: ``<point>_x, _y, _z`` for each
    stored point when they make up its ``dims`` columns, else ``c0 .. c{p-1}``."""
    if clip.points and 3 * len(clip.points) == clip.dims:
        return [f"{p}_{a}" for p in clip.points for a in "xyz"]
    if clip.dims == 3:
        return ["x", "y", "z"]
    return [f"c{i}" for i in range(clip.dims)]


def _csv(header: list[str], table: NDArray[np.float64], fmt: list[str]) -> bytes:
    lines = [",".join(_csv_field(h) for h in header)]
    row = ",".join(fmt)
    lines += [row % tuple(r) for r in table]
    return ("\n".join(lines) + "\n").encode("utf-8", "surrogateescape")


def _csv_field(text: str) -> str:
    return '"' + text.replace('"', '""') + '"' if any(c in text for c in ',"\n') else text


def clip_file(data: ClipData, what: str, fmt: str) -> Download:
    """A clip's samples (every frame, gaps filled as stored, with the ``filled`` flag) or its
    targets (time, frame index, position), as CSV (mm) or JSON (m).

    Args:
        data: the clip with its arrays.
        what: ``"samples"`` or ``"targets"``.
        fmt: ``"csv"`` or ``"json"``.
    """
    clip = data.clip
    cols = columns(clip)
    if what == "samples":
        times, coords = data.times, data.samples
        extra_name, extra = "filled", data.filled.astype(np.float64)
    else:
        times = target_times(clip.start_time, data.target_frames, clip.rate)
        coords = data.targets
        extra_name, extra = "frame", data.target_frames.astype(np.float64)
    stem = f"{_stem(clip.name)}.{what}"
    if fmt == "json":
        body: dict[str, Any] = {
            "name": clip.name,
            "rate": clip.rate,
            "frame": clip.frame,
            "vertical": clip.vertical,
            "columns": cols,
            "units": "m",
            "times": times.tolist(),
            "coords": _rows(coords),
            **(
                {"filled": data.filled.tolist()}
                if what == "samples"
                else {"frames": data.target_frames.tolist()}
            ),
        }
        text = json.dumps(body, ensure_ascii=False, allow_nan=False)
        return Download(text.encode("utf-8", "surrogateescape"), "application/json", f"{stem}.json")
    table = np.column_stack([times, coords * 1000.0, extra])
    header = ["time", *cols, extra_name]
    fmt_row = ["%.6f"] + ["%.4f"] * len(cols) + ["%d"]
    return Download(_csv(header, table, fmt_row), "text/csv", f"{stem}.csv")


def _rows(coords: NDArray[np.float64]) -> list[list[float | None]]:
    """Rows of a ``(n, p)`` array as lists, gaps (NaN) as ``null``."""
    rows: list[list[float | None]] = coords.tolist()
    for i in np.flatnonzero(~np.isfinite(coords).all(axis=1)):
        rows[i] = [float(v) if np.isfinite(v) else None for v in coords[i]]
    return rows


def capture_file(store: Store, clip: Clip) -> Path:
    """The capture file a clip was ingested from, when it is still there, unchanged.

    Raises:
        CaptureGone: the file is missing or its content is not what was ingested.
    """
    from mdb.ingest import file_hash

    path = Path(clip.path)
    if not path.is_file():
        raise CaptureGone(f"{clip.name}: the capture file is no longer at {clip.path}")
    try:
        sha256, _ = file_hash(path)
    except OSError as exc:
        raise CaptureGone(
            f"{clip.name}: cannot read the capture file {clip.path} ({exc})"
        ) from None
    if sha256 != store.capture_hash(clip.path):
        raise CaptureGone(f"{clip.name}: the capture file {clip.path} has changed since ingest")
    return path


def composition_file(comp: Composition, fmt: str) -> Download:
    """A composition as ``mdb compose --out composed.csv|.c3d`` writes it (mm, the output
    rate; one point per wrist)."""
    from mdb.compose.output import write_c3d, write_csv

    if fmt not in COMPOSITION_FORMATS:
        raise MdbError(f"a composition downloads as {' or '.join(COMPOSITION_FORMATS)}, not {fmt}")
    with tempfile.TemporaryDirectory(prefix="mdb-download-") as tmp:
        path = Path(tmp) / f"composition.{fmt}"
        (write_csv if fmt == "csv" else write_c3d)(comp, path)
        body = path.read_bytes()
    media_type = "text/csv" if fmt == "csv" else "application/octet-stream"
    return Download(body, media_type, f"composition.{fmt}")
