"""C3D files: read with numpy where the file is the common case, else parsed by ezc3d.

Points that a model computed (Plug-in-Gait angles, forces, moments, powers, listed in the
``POINT:ANGLES`` ... parameters) are dropped: they are not positions. A point is a gap in a
frame when ezc3d gives NaN, its residual is negative, or all three coordinates are exactly 0.
"""

from __future__ import annotations

import logging
import os
import struct
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mdb.capture import small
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
from mdb.capture.c3d_points import Unsupported, read_points
from mdb.capture.registry import FunctionReader, register

log = logging.getLogger(__name__)

# POINT parameters whose labels name model outputs rather than markers.
_MODEL_OUTPUT_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS")
_MIPS = 86  # processor type byte of SGI/MIPS files (big-endian)


def _check_header(path: Path, display: str, size: int, max_frames: int) -> int | None:
    """Reject files that are not C3D, or whose header claims more points than the file can
    hold, before ezc3d allocates anything; return the header's frame count (None if none).

    A header that claims more *frames* than the file holds is not refused: both readers read
    the frames present (Optotrak exports claim their whole trial), with a note."""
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
    data_start = (struct.unpack(endian + "H", head[16:18])[0] - 1) * 512
    n_frames = last - first + 1
    if n_points > 0 and n_frames > 0:
        # The smallest encoding (16-bit integers) takes 8 bytes per point and frame.
        need = n_points * 8
        if need > size:
            raise fail(
                display,
                f"header claims {n_points} points ({need} bytes a frame at least) "
                f"but the file has {size} bytes",
            )
        if data_start + need > size:  # cut before its first frame (ezc3d can hang on it)
            raise fail(
                display,
                f"is truncated: its point data starts at byte {data_start}, and one frame "
                f"needs {need} bytes, but the file has {size} bytes",
            )
        if n_frames > max_frames and n_points * n_frames * 8 <= size:
            check_frame_count(display, n_frames, max_frames)
        return n_frames
    return None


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
    """Read a C3D file: with numpy (:mod:`mdb.capture.c3d_points`) where it can, else ezc3d.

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
    fast = read_c3d_fast(path, display=display, units=units, rate=rate, max_frames=max_frames)
    if fast is not None:
        return fast
    return read_c3d_ezc3d(
        path, display=display, units=units, rate=rate, max_frames=max_frames, lenient=lenient
    )


def read_c3d_fast(
    path: Path,
    *,
    display: str,
    units: str | None = None,
    rate: float | None = None,
    max_frames: int = MAX_FRAMES,
) -> Capture | None:
    """Read a C3D file with numpy only, or return None when it needs ezc3d.

    Pure numpy (with, where they are loaded, two compiled passes that write only the arrays
    allocated for them from the words' own shape): it cannot crash the process, and
    allocates no more than the file's size (times 6, for float64 from 16-bit integers), so
    it needs no isolation. Arguments and
    result are those of :func:`read_c3d`; a file it cannot make sense of (not C3D, a frame
    count over ``max_frames``) raises the same CaptureError as the ezc3d path would.
    """
    size = file_size(path, display)
    _check_header(path, display, size, max_frames)
    try:  # a corrupt parameter chain is Unsupported: the ezc3d path's check names it
        pts = read_points(path, size=size)
    except Unsupported as why:
        log.debug("%s: read by ezc3d (%s)", display, why)
        return None
    except OSError as exc:
        raise fail(display, f"cannot read it ({exc.strerror or exc})") from None
    check_frame_count(display, pts.words.shape[0], max_frames)
    return _assemble(
        path,
        display,
        raw_labels=list(pts.labels),
        model=pts.model,
        words=pts.words,
        factor=pts.factor,
        declared=pts.units,
        file_rate=pts.rate,
        header_rate=pts.header_rate,
        units=units,
        rate=rate,
        notes=list(pts.notes),
    )


def read_c3d_ezc3d(
    path: Path,
    *,
    display: str,
    units: str | None = None,
    rate: float | None = None,
    max_frames: int = MAX_FRAMES,
    lenient: bool = False,
) -> Capture:
    """Read a C3D file with ezc3d: the reference, and the reader of unusual files.

    Arguments and result as for :func:`read_c3d`.
    """
    size = file_size(path, display)
    claimed = _check_header(path, display, size, max_frames)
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
    if claimed is not None and n_frames < claimed < 65535:  # 65 535: the header's limit
        notes.append(
            f"the header claims {claimed} frames but the file holds {n_frames}: read those"
        )

    raw_labels: list[str] = []
    for suffix in ("", *(str(i) for i in range(2, 100))):
        if f"LABELS{suffix}" not in point:
            break
        raw_labels += [str(x) for x in _values(point, f"LABELS{suffix}")]
    model = frozenset(str(x).strip() for g in _MODEL_OUTPUT_GROUPS for x in _values(point, g))
    words = np.empty((n_frames, n_points, 4))  # X, Y, Z and the residual, as the numpy path
    words[:, :, :3] = points[:3].transpose(2, 1, 0)
    words[:, :, 3] = 0.0
    residuals = c3d["data"]["meta_points"].get("residuals")
    if residuals is not None:
        res = np.asarray(residuals, dtype=np.float64)
        if res.shape == (1, n_points, n_frames):
            words[:, :, 3] = res[0].T
    declared_list = _values(point, "UNITS")
    rates = _values(point, "RATE")
    return _assemble(
        path,
        display,
        raw_labels=raw_labels,
        model=model,
        words=words,
        factor=1.0,
        declared=str(declared_list[0]) if declared_list else None,
        file_rate=float(rates[0]) if rates else 0.0,
        header_rate=float(c3d["header"]["points"].get("frame_rate", 0.0)),
        units=units,
        rate=rate,
        notes=notes,
    )


def raw_and_gaps(
    words: NDArray[Any], factor: float
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The coordinates ``(n, k, 3)`` float64 of point words ``(n, k, 4)`` times ``factor``
    (not multiplied where it is 1.0), and the gaps ``(n, k)``: a coordinate not finite, all
    three exactly 0, or a negative residual.

    Where the compiled kernels are loaded (an ingest of several files) this is one pass of
    :func:`mdb.capture._kernels.c3d_raw_gaps`, else numpy; the two give the same bits.
    """
    if small.compiled_loaded() and words.dtype.isnative:
        from mdb.capture._kernels import c3d_raw_gaps

        # allocated here, so that build_capture may take raw as the positions (it owns them)
        raw = np.empty((*words.shape[:2], 3), dtype=np.float64)
        gaps = np.empty(words.shape[:2], dtype=bool)
        c3d_raw_gaps(words, factor, raw, gaps)
        return raw, gaps
    raw = words[:, :, :3].astype(np.float64)
    if factor != 1.0:
        raw *= factor
    x, y, z = raw[:, :, 0], raw[:, :, 1], raw[:, :, 2]  # (all(axis=2) is slow on 3 values)
    gaps = ~(np.isfinite(x) & np.isfinite(y) & np.isfinite(z))
    gaps |= (x == 0.0) & (y == 0.0) & (z == 0.0)
    gaps |= words[:, :, 3] < 0  # a negative residual
    return raw, gaps


def _assemble(
    path: Path,
    display: str,
    *,
    raw_labels: list[str],
    model: frozenset[str],
    words: NDArray[Any],
    factor: float,
    declared: str | None,
    file_rate: float,
    header_rate: float,
    units: str | None,
    rate: float | None,
    notes: list[str],
) -> Capture:
    """The Capture from what either reader found: labels, model outputs dropped, gaps
    (NaN, a negative residual, or exactly 0, 0, 0), units and rate.

    Args:
        words: ``(n_frames, n_points, 4)`` X, Y, Z and residual of each point, in file units
            divided by ``factor``.
    """
    n_points = words.shape[1]
    labels, label_notes = unique_labels(raw_labels, n_points)
    notes = notes + label_notes
    keep = np.array(
        [i >= len(raw_labels) or raw_labels[i].strip() not in model for i in range(n_points)]
    )
    if not keep.any():
        raise fail(display, f"holds only model outputs ({n_points} angles, forces...), no markers")
    if not keep.all():
        notes.append(f"dropped {int((~keep).sum())} model outputs (angles, forces, moments...)")
        kept = np.flatnonzero(keep)
        # before converting: model outputs are often half the points, and often all after
        # the markers (Plug-in Gait): a slice then, no copy
        words = words[:, : kept.size] if kept[-1] == kept.size - 1 else words[:, kept]
    raw, gaps = raw_and_gaps(words, factor)
    labels = tuple(lab for lab, k in zip(labels, keep, strict=True) if k)

    unit, unit_notes = resolve_units(display, declared, units, raw, what="POINT:UNITS")
    notes += unit_notes

    if rate is not None:
        frame_rate = check_rate(display, rate)
    else:
        frame_rate = file_rate
        if not frame_rate > 0.0:
            frame_rate = header_rate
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
