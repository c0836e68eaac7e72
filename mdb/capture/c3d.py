"""C3D files, parsed by ezc3d.

Points that a model computed (Plug-in-Gait angles, forces, moments, powers, listed in the
``POINT:ANGLES`` ... parameters) are dropped: they are not positions. A point is a gap in a
frame when ezc3d gives NaN, its residual is negative, or all three coordinates are exactly 0.
"""

from __future__ import annotations

import os
import struct
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from mdb.capture._common import (
    MAX_FRAMES,
    UNIT_SCALE,
    build_capture,
    check_frame_count,
    check_rate,
    fail,
    file_size,
    resolve_units,
    unique_labels,
)
from mdb.capture.base import Capture
from mdb.capture.registry import FunctionReader, register

# POINT parameters whose labels name model outputs rather than markers.
_MODEL_OUTPUT_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS")
_MIPS = 86  # processor type byte of SGI/MIPS files (big-endian)


def _check_header(path: Path, display: str, size: int, max_frames: int) -> None:
    """Reject files that are not C3D, or whose header claims more data than the file holds,
    before ezc3d allocates anything."""
    if size < 512:
        raise fail(display, f"is not a C3D file (only {size} bytes, a header needs 512)")
    with path.open("rb") as fh:
        head = fh.read(512)
        param_block = head[0]
        processor = 0
        if param_block >= 1:
            fh.seek((param_block - 1) * 512 + 3)
            got = fh.read(1)
            processor = got[0] if got else 0
    if head[1] != 0x50:
        raise fail(display, "is not a C3D file (no 0x50 signature in the header)")
    endian = ">" if processor == _MIPS else "<"
    n_points, _, first, last = struct.unpack(endian + "hhHH", head[2:10])
    n_frames = last - first + 1
    if n_points > 0 and n_frames > 0:
        # The smallest encoding (16-bit integers) takes 8 bytes per point and frame.
        need = n_points * n_frames * 8
        if need > size:
            raise fail(
                display,
                f"header claims {n_points} points x {n_frames} frames ({need} bytes at least) "
                f"but the file has {size} bytes",
            )
        check_frame_count(display, n_frames, max_frames)


def _check_parameters(path: Path, display: str) -> None:
    """Walk the chain of the parameter section and reject a corrupt one (an entry whose name is
    not printable ASCII, or whose offset to the next entry is negative). ezc3d spends seconds
    on such files and can crash on them (c3d.org sample18)."""
    with path.open("rb") as fh:
        first = fh.read(1)
        if not first or first[0] < 1:
            return
        fh.seek((first[0] - 1) * 512)
        section = fh.read(4)
        if len(section) < 4:
            raise fail(display, "is truncated (the parameter section is missing)")
        section += fh.read(max(section[2], 1) * 512 - 4)
    endian = ">" if section[3] == _MIPS else "<"
    pos, entry = 4, 0
    while pos + 2 <= len(section):
        name_len = abs(struct.unpack("b", section[pos : pos + 1])[0])
        if name_len == 0:
            return
        name = section[pos + 2 : pos + 2 + name_len]
        at = pos + 2 + name_len
        if at + 2 > len(section):
            return
        step = struct.unpack(endian + "h", section[at : at + 2])[0]
        if any(ch < 0x20 or ch == 0x7F for ch in name) or step < 0:
            raise fail(
                display,
                f"corrupt parameter section: entry {entry + 1} (byte {pos}) has name "
                f"{name!r} and offset {step}",
            )
        if step == 0:
            return
        pos, entry = at + step, entry + 1


def _parse(path: Path, display: str, lenient: bool) -> Any:
    import ezc3d  # imported here so that the other readers do not load it

    with _utf8_path(path) as readable:
        try:
            return ezc3d.c3d(str(readable), ignore_bad_formatting=lenient)
        except (RuntimeError, OSError, ValueError, IndexError, TypeError) as exc:
            reason = str(exc).replace(": iostream error", "").strip() or type(exc).__name__
            raise fail(display, f"ezc3d cannot read it: {reason}") from None


@contextmanager
def _utf8_path(path: Path) -> Iterator[Path]:
    """``path``, or a temporary link to it when its name is not UTF-8 (ezc3d takes only
    UTF-8 strings, while a POSIX file name may hold any bytes)."""
    try:
        str(path).encode("utf-8")
    except UnicodeEncodeError:
        with tempfile.TemporaryDirectory(prefix="mdb-c3d-") as tmp:
            link = Path(tmp) / "capture.c3d"
            os.symlink(os.fsencode(path.absolute()), os.fsencode(link))
            yield link
        return
    yield path


def _values(group: dict[str, Any], name: str) -> list[Any]:
    entry = group.get(name)
    if not isinstance(entry, dict):
        return []
    value = entry.get("value")
    if value is None:
        return []
    return list(np.asarray(value).ravel()) if not isinstance(value, list) else value


def read_c3d(
    path: Path,
    *,
    display: str,
    units: str | None = None,
    rate: float | None = None,
    max_frames: int = MAX_FRAMES,
    lenient: bool = False,
) -> Capture:
    """Read a C3D file.

    Args:
        path: the file.
        display: the path as the caller wrote it, for messages.
        units: coordinate unit, overriding ``POINT:UNITS``.
        rate: frame rate (Hz), overriding ``POINT:RATE``.
        max_frames: refuse files with more frames.
        lenient: let ezc3d read files it finds "not standard" (``ignore_bad_formatting``).
            Corrupt parameter sections can then crash the process: use it only through
            :func:`mdb.capture.read_capture_isolated`.

    Returns:
        A Capture with ``positions`` ``(n_frames, n_points, 3)`` in metres.
    """
    size = file_size(path, display)
    _check_header(path, display, size, max_frames)
    _check_parameters(path, display)
    c3d = _parse(path, display, lenient)
    params = c3d["parameters"]
    point = params.get("POINT", {})
    points = np.asarray(c3d["data"]["points"], dtype=np.float64)  # (4, n_points, n_frames)
    if points.ndim != 3 or points.shape[1] == 0 or points.shape[2] == 0:
        n_p = points.shape[1] if points.ndim == 3 else 0
        n_f = points.shape[2] if points.ndim == 3 else 0
        raise fail(display, f"holds no 3D points ({n_p} points, {n_f} frames)")
    n_points, n_frames = points.shape[1], points.shape[2]
    check_frame_count(display, n_frames, max_frames)
    notes: list[str] = []

    raw_labels = [str(x) for x in _values(point, "LABELS")] + [
        str(x) for x in _values(point, "LABELS2")
    ]
    labels, label_notes = unique_labels(raw_labels, n_points)
    notes += label_notes

    model = {str(x).strip() for g in _MODEL_OUTPUT_GROUPS for x in _values(point, g)}
    keep = np.array(
        [
            raw_labels[i].strip() not in model if i < len(raw_labels) else True
            for i in range(n_points)
        ]
    )
    if not keep.any():
        raise fail(display, f"holds only model outputs ({n_points} angles, forces...), no markers")
    if not keep.all():
        notes.append(f"dropped {int((~keep).sum())} model outputs (angles, forces, moments...)")

    raw = np.ascontiguousarray(points[:3, keep, :].transpose(2, 1, 0))  # (n_frames, n, 3)
    gaps = ~np.isfinite(raw).all(axis=2) | (raw == 0.0).all(axis=2)
    residuals = c3d["data"]["meta_points"].get("residuals")
    if residuals is not None:
        res = np.asarray(residuals, dtype=np.float64)
        if res.shape == (1, n_points, n_frames):
            gaps |= (res[0, keep, :] < 0.0).T
    labels = tuple(lab for lab, k in zip(labels, keep, strict=True) if k)

    declared_list = _values(point, "UNITS")
    declared = str(declared_list[0]) if declared_list else None
    unit, unit_notes = resolve_units(display, declared, units, raw, what="POINT:UNITS")
    notes += unit_notes

    if rate is not None:
        frame_rate = check_rate(display, rate)
    else:
        rates = _values(point, "RATE")
        frame_rate = float(rates[0]) if rates else 0.0
        if not frame_rate > 0.0:
            frame_rate = float(c3d["header"]["points"].get("frame_rate", 0.0))
            if frame_rate > 0.0:
                notes.append("POINT:RATE missing; rate taken from the header")
        frame_rate = check_rate(display, frame_rate)
    return build_capture(
        path=path,
        fmt="c3d",
        rate=frame_rate,
        labels=labels,
        raw=raw,
        gaps=gaps,
        scale=UNIT_SCALE[unit],
        units=unit,
        notes=notes,
    )


register(FunctionReader("c3d", (".c3d",), read_c3d, lenient=True))
