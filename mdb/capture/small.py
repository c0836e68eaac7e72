"""The text readers' kernels for small files in numpy and plain Python: no numba.

A small TRC, CSV or BVH file is read in milliseconds, but the compiled kernels
(:mod:`mdb.capture._kernels`) first cost numba's start-up, about 1 s: ``import numba`` and the
one-time loading of the cached kernels. While those kernels are not loaded, the readers send
files of at most ``SMALL_MAX_BYTES`` here (:func:`use_small`). Each function returns what its
compiled namesake returns, to the bit: numbers are converted by ``float()``, which the
compiled parser matches, and the forward kinematics does the same operations in the same
order (with ``math.cos`` and ``math.sin``, the C library's, as numba's).
"""

from __future__ import annotations

import math
import re
import sys

import numpy as np
from numpy.typing import NDArray

#: Files (or MOTION blocks, or tables) of at most this many bytes take the Python path while
#: the compiled kernels are not loaded: it reads 15-30 MB/s, so at most about 10 ms.
SMALL_MAX_BYTES = 200_000
#: Forward kinematics over at most this many (frame, joint) pairs: at most about 15 ms.
SMALL_MAX_JOINT_FRAMES = 20_000
#: The module whose presence in ``sys.modules`` means numba's start-up is already paid.
_KERNELS = "mdb.capture._kernels"

_WHITESPACE = b" \t\r"
_PLAIN_NUMBER_BYTES = b"0123456789+-."
_NUMBER = re.compile(rb"([+-]?)([0-9]*)(?:\.([0-9]*))?(?:[eE]([+-]?)([0-9]*))?")
_NAN = re.compile(rb"[+-]?[nN][aA][nN]")


def compiled_loaded() -> bool:
    """Whether the compiled kernels are loaded: numba's start-up is paid, so the readers'
    whole-array passes (:func:`mdb.capture.c3d.raw_and_gaps`, the positions of
    :func:`mdb.capture._common.build_capture`) take them, whatever the size."""
    return _KERNELS in sys.modules


def use_small(size: int, limit: int | None = None) -> bool:
    """Whether a job of ``size`` (bytes, or another unit with its ``limit``) goes to the Python
    path: it is small, and the compiled kernels are not loaded (then they are the faster)."""
    most = SMALL_MAX_BYTES if limit is None else limit
    return size <= most and not compiled_loaded()


def scan_lines(buf: NDArray[np.uint8]) -> tuple[bool, NDArray[np.int64]]:
    """:func:`mdb.capture._kernels.scan_lines` in numpy: ``(plain, starts)``."""
    n = buf.shape[0]
    odd = np.isin(buf, np.array([11, 12, 28, 29, 30, 0x85, 0xE2], dtype=np.uint8))
    cr = np.flatnonzero(buf == 13)
    lone_cr = cr[(cr + 1 >= n) | (buf[np.minimum(cr + 1, max(n - 1, 0))] != 10)]
    plain = not odd.any() and lone_cr.size == 0
    lf = np.flatnonzero(buf == 10)
    trailing = n > 0 and buf[n - 1] == 10
    inner = lf[:-1] if trailing else lf
    starts = np.empty(inner.size + 2, dtype=np.int64)
    starts[0], starts[-1] = 0, n
    starts[1:-1] = inner + 1
    return plain, starts


def _fast(cell: bytes) -> bool:
    """Whether the compiled parser converts ``cell`` (stripped, not empty) itself: a decimal
    of at most 15 significant digits whose power of ten is within 1e22."""
    m = _NUMBER.fullmatch(cell)
    if m is None:
        return False
    whole, frac = m.group(2), m.group(3) or b""
    if not whole and not frac:
        return False
    if m.group(5) == b"":
        return False  # "1e" or "1e+": no exponent digits
    digits = (whole + frac).lstrip(b"0")
    if len(digits) > 15:
        return False
    if not digits:
        return True  # zero, whatever the exponent
    # the compiled parser stops reading exponent digits at 100000 or more: six of them
    e = int((m.group(5) or b"").lstrip(b"0")[:6] or b"0")
    exp = (-e if m.group(4) == b"-" else e) - len(frac)
    return -22 <= exp <= 22


def _hard(cell: bytes) -> bool:
    """Whether the compiled parser hands ``cell`` to ``float()`` (not fast, not NaN)."""
    return not _fast(cell) and _NAN.fullmatch(cell) is None


def empty_is_safe(empty: frozenset[str]) -> bool:
    """Whether :func:`parse_table` may try ``float()`` before ``empty`` (as it does): no entry
    of ``empty`` is a number that ``float()`` takes, other than a NaN."""
    for e in empty:
        try:
            if not math.isnan(float(e)):
                return False
        except ValueError:
            pass
    return True


def parse_table(
    buf: NDArray[np.uint8],
    starts: NDArray[np.int64],
    delim: int,
    n_cols: int,
    empty: frozenset[str],
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.bool_], NDArray[np.bool_]] | None:
    """:func:`mdb.capture._kernels.parse_table` and the conversion of its hard cells by
    ``mdb.capture._common._parse_bytes``: ``(values, fields, blank, extra)``, or None where
    the compiled path gives None (a cell that is not a number, or too many hard cells).

    ``empty`` must pass :func:`empty_is_safe`: a cell is tried with ``float()`` first.
    """
    from mdb.capture._common import decode

    data = buf.tobytes()
    n_lines = starts.shape[0] - 1
    values = np.full((n_lines, n_cols), np.nan)
    fields = np.zeros(n_lines, dtype=np.int64)
    blank = np.ones(n_lines, dtype=bool)
    extra = np.zeros(n_lines, dtype=bool)
    sep = bytes([delim])
    max_hard = max(1024, n_lines)
    n_hard = 0
    bounds = starts.tolist()
    for r in range(n_lines):
        line = data[bounds[r] : bounds[r + 1]]
        if line.endswith(b"\n"):
            line = line[:-1]
        cells = [c.strip(_WHITESPACE) for c in line.split(sep)]
        fields[r] = len(cells)
        blank[r] = not any(cells)
        extra[r] = any(cells[n_cols:])
        head = cells[:n_cols]
        full = all(head)
        given = head if full else [c for c in head if c]
        try:  # the usual line: its numbers at once
            numbers = list(map(float, given))
        except ValueError:
            pass
        else:
            if full:
                values[r, : len(head)] = numbers
            elif given:
                values[r, [i for i, c in enumerate(head) if c]] = numbers
            if given and (
                max(map(len, given)) > 15 or b"".join(given).translate(None, _PLAIN_NUMBER_BYTES)
            ):
                # else every one is a number of at most 15 digits, 14 decimals: not hard
                n_hard += sum(map(_hard, given))
            continue
        for col, cell in enumerate(head):
            if not cell:
                continue
            try:
                values[r, col] = float(cell)
            except ValueError:  # a hard cell for the compiled parser too
                n_hard += 1
                text = decode(cell)
                if text in empty:
                    values[r, col] = np.nan
                    continue
                try:
                    values[r, col] = float(text)
                except ValueError:
                    return None
                continue
            n_hard += _hard(cell)
    if n_hard > max_hard:
        return None
    values[np.isnan(values)] = np.nan  # "-nan" is the compiled parser's NaN too
    return values, fields, blank, extra


def parse_flat(buf: NDArray[np.uint8]) -> NDArray[np.float64] | None:
    """Every whitespace-separated number of ``buf``, as the compiled ``parse_flat`` and its
    caller's ``float()`` of the tokens it does not take give them; None where a token is not
    a number."""
    out = []
    for token in buf.tobytes().split():
        try:
            out.append(float(token))
        except ValueError:
            try:
                out.append(float(token.decode("utf-8")))
            except (ValueError, UnicodeDecodeError):
                return None
    values = np.array(out, dtype=np.float64)
    values[np.isnan(values)] = np.nan  # "-nan" is the compiled parser's NaN too
    return values


def forward_kinematics(
    motion: NDArray[np.float64],
    parents: NDArray[np.int64],
    offsets: NDArray[np.float64],
    kinds: NDArray[np.int64],
    axes: NDArray[np.int64],
    columns: NDArray[np.int64],
    counts: NDArray[np.int64],
) -> NDArray[np.float64]:
    """:func:`mdb.capture._kernels.forward_kinematics`, vectorised over frames."""
    n = motion.shape[0]
    n_joints = parents.shape[0]
    pos = np.empty((n, n_joints, 3))
    rot = np.empty((n_joints, n, 3, 3))
    deg = np.pi / 180.0
    for j in range(n_joints):
        trans = np.repeat(offsets[j][None, :], n, axis=0)
        local = np.repeat(np.eye(3)[None], n, axis=0)
        for c in range(int(counts[j])):
            value = motion[:, columns[j, c]]
            axis = int(axes[j, c])
            if kinds[j, c] == 1:
                trans[:, axis] = value
                continue
            angle = (value * deg).tolist()
            cs = np.array([math.cos(x) for x in angle])[:, None]
            sn = np.array([math.sin(x) for x in angle])[:, None]
            p, q = (axis + 1) % 3, (axis + 2) % 3
            lp, lq = local[:, :, p].copy(), local[:, :, q].copy()
            local[:, :, p] = lp * cs + lq * sn
            local[:, :, q] = -lp * sn + lq * cs
        parent = int(parents[j])
        if parent < 0:
            pos[:, j] = trans
            rot[j] = local
            continue
        R = rot[parent]
        acc = pos[:, parent].copy()
        for b in range(3):
            acc += R[:, :, b] * trans[:, b, None]
        tmp = np.zeros((n, 3, 3))
        for m in range(3):
            tmp += R[:, :, m, None] * local[:, None, m, :]
        pos[:, j] = acc
        rot[j] = tmp
    return pos
