"""Compiled kernel of the text readers: a delimited table of decimal numbers (numba,
``cache=True``).

Imported lazily by :func:`mdb.capture._common.parse_table`, so that ``import mdb.capture`` and
``mdb --help`` do not pay numba's import time.

Numbers are converted by Clinger's fast path: a decimal of at most 15 significant digits with a
power of ten within 1e22 is ``digits * 10**e`` or ``digits / 10**-e``, one correctly rounded
IEEE operation on exact operands, so it equals Python's ``float()`` to the bit. Every other cell
(more digits, ``inf``, ``NA``, text) is reported as *hard* and converted by the caller.
"""

from __future__ import annotations

import numpy as np

from mdb._numba import njit

_POW10 = np.array([10.0**k for k in range(23)])


@njit(cache=True, nogil=True)
def _number(buf, lo, hi, pow10):  # type: ignore[no-untyped-def]  # noqa: C901 - a compiled kernel: one loop nest
    """Value of ``buf[lo:hi]`` (stripped, not empty) and a status: 0 number, 1 NaN, 2 hard."""
    i = lo
    neg = False
    c = buf[i]
    if c == 43 or c == 45:  # + -
        neg = c == 45
        i += 1
    # "nan" in any case
    if hi - i == 3:
        a, b, d = buf[i] | 32, buf[i + 1] | 32, buf[i + 2] | 32
        if a == 110 and b == 97 and d == 110:
            return np.nan, 1
    mant = 0
    sig = 0
    exp = 0
    digits = 0
    while i < hi and 48 <= buf[i] <= 57:
        d = buf[i] - 48
        if sig > 0 or d != 0:
            sig += 1
            if sig <= 18:
                mant = mant * 10 + d
            else:
                exp += 1
        digits += 1
        i += 1
    if i < hi and buf[i] == 46:  # .
        i += 1
        while i < hi and 48 <= buf[i] <= 57:
            d = buf[i] - 48
            if sig > 0 or d != 0:
                sig += 1
                if sig <= 18:
                    mant = mant * 10 + d
                    exp -= 1
            else:
                exp -= 1
            digits += 1
            i += 1
    if digits == 0:
        return 0.0, 2
    if i < hi and (buf[i] == 101 or buf[i] == 69):  # e E
        i += 1
        eneg = False
        if i < hi and (buf[i] == 43 or buf[i] == 45):
            eneg = buf[i] == 45
            i += 1
        if i >= hi:
            return 0.0, 2
        e = 0
        while i < hi and 48 <= buf[i] <= 57:
            if e < 100000:
                e = e * 10 + (buf[i] - 48)
            i += 1
        exp += -e if eneg else e
    if i != hi or sig > 15:
        return 0.0, 2
    if mant == 0:
        value = 0.0
    elif exp >= 0:
        if exp > 22:
            return 0.0, 2
        value = float(mant) * pow10[exp]
    else:
        if exp < -22:
            return 0.0, 2
        value = float(mant) / pow10[-exp]
    return (-value if neg else value), 0


# Eight bytes at a time (SWAR): bytes XOR '0' are 0-9 exactly at the digits.
_ZEROS = np.uint64(0x3030303030303030)
_ADD_118 = np.uint64(0x7676767676767676)  # a byte >= 10 gains its high bit
_HIGH = np.uint64(0x8080808080808080)
_LOW7 = np.uint64(0x7F7F7F7F7F7F7F7F)  # x has a zero byte where ~((x & 7F) + 7F | x | 7F) has 80
_LFS = np.uint64(0x0A0A0A0A0A0A0A0A)
_BYTE_INDEX = np.uint64(0x0001020304050607)
_LOW_PAIRS = np.uint64(0x000000FF000000FF)
_PAIRS_1 = np.uint64(100 + (1_000_000 << 32))
_PAIRS_2 = np.uint64(1 + (10_000 << 32))
_POW10_INT = np.array([10**k for k in range(9)], dtype=np.uint64)


@njit(cache=True, nogil=True, inline="always")
def _load8(buf, p):  # type: ignore[no-untyped-def]
    """``buf[p:p + 8]`` as a little-endian uint64: one load once compiled (unsigned indices
    need no test for negative ones)."""
    q = np.uint64(p)
    word = np.uint64(0)
    for k in range(8):
        word |= np.uint64(buf[q + np.uint64(k)]) << np.uint64(8 * k)
    return word


@njit(cache=True, nogil=True, inline="always")
def _leading_digits(t):  # type: ignore[no-untyped-def]
    """How many bytes of ``t`` (bytes XOR '0', first byte lowest) lead as digits, 0-8."""
    high = ((t + _ADD_118) | t) & _HIGH  # carries only climb above the first non-digit
    if high == 0:
        return 8
    return _byte_index(high & (~high + np.uint64(1)))  # the first non-digit byte


@njit(cache=True, nogil=True, inline="always")
def _byte_index(bit):  # type: ignore[no-untyped-def]
    """Which byte (0-7) holds ``bit``, a word with the high bit of one byte set."""
    return np.int64(((bit >> np.uint64(7)) * _BYTE_INDEX) >> np.uint64(56))


@njit(cache=True, nogil=True, inline="always")
def _digits_value(t, n):  # type: ignore[no-untyped-def]
    """The integer that the first ``n`` (0-8) digit bytes of ``t`` spell."""
    if n == 0:
        return np.uint64(0)
    v = t << np.uint64(8 * (8 - n))  # the digits to the top, zeros (leading zeros) below
    v = v * np.uint64(10) + (v >> np.uint64(8))
    return ((v & _LOW_PAIRS) * _PAIRS_1 + ((v >> np.uint64(16)) & _LOW_PAIRS) * _PAIRS_2) >> (
        np.uint64(32)
    )


@njit(cache=True, nogil=True, inline="always")
def _plain_number(buf, pos, pow10):  # type: ignore[no-untyped-def]
    """The usual number at ``buf[pos]``, ``[-+]`` then at most 7 digits, a point and at most 7
    digits (or digits alone), read 8 bytes at a time; the caller checks what follows it.

    Returns ``(value, stop)``: ``stop`` is where the number ends, or -1 for anything else (the
    callers' byte loops read those). At most 14 digits and 10**7 are exact doubles, so the
    value is Clinger's exact one, as ``float()`` gives it.
    """
    n = buf.shape[0]
    c = buf[np.uint64(pos)]
    p = pos + 1 if c == 45 or c == 43 else pos
    if p + 8 > n:
        return 0.0, -1
    t = _load8(buf, p) ^ _ZEROS
    ni = _leading_digits(t)
    if ni == 8:
        return 0.0, -1
    q = p + ni  # < n
    if buf[np.uint64(q)] == 46:  # .
        if q + 9 > n:
            return 0.0, -1
        t2 = _load8(buf, q + 1) ^ _ZEROS
        nf = _leading_digits(t2)
        if nf == 8 or ni + nf == 0:
            return 0.0, -1
        value = float(_digits_value(t, ni) * _POW10_INT[nf] + _digits_value(t2, nf)) / pow10[nf]
        stop = q + 1 + nf
    else:
        if ni == 0:
            return 0.0, -1
        value = float(_digits_value(t, ni))
        stop = q
    return (-value if c == 45 else value), stop


@njit(cache=True, nogil=True, inline="always")
def _plain_cell(buf, pos, end, delim, pow10):  # type: ignore[no-untyped-def]
    """:func:`_plain_number` as a whole cell: ending at the delimiter or at the line's end
    (a CR before it allowed). Returns ``(value, stop)``, ``stop`` -1 for any other cell."""
    value, stop = _plain_number(buf, pos, pow10)
    if stop == end or (0 <= stop < end and buf[np.uint64(stop)] == delim):
        return value, stop
    if stop >= 0 and stop + 1 == end and buf[np.uint64(stop)] == 13:  # CRLF: the CR is a space
        return value, end
    return 0.0, -1


@njit(cache=True, nogil=True)
def parse_table(buf, starts, delim, n_cols, max_hard):  # type: ignore[no-untyped-def]  # noqa: C901, PLR0915 - a compiled kernel: one loop nest
    """Parse lines of delimited numbers, in one pass over the bytes.

    Args:
        buf: ``uint8`` bytes of the lines joined by LF.
        starts: ``(n_lines + 1,)`` int64 offset of each line in ``buf``; the last is the end.
        delim: the delimiter byte.
        n_cols: number of leading fields kept per line.
        max_hard: capacity of the hard-cell list.

    Returns:
        ``values`` ``(n_lines, n_cols)`` float64 (NaN for empty, missing and NaN cells, 0 at hard
        cells), ``fields`` ``(n_lines,)`` number of fields, ``blank`` ``(n_lines,)`` True where
        every field is empty, ``extra`` ``(n_lines,)`` True where a field beyond ``n_cols`` is not
        empty, ``hard`` ``(k, 4)`` int64 rows of (line, column, byte start, byte end) for the
        cells to convert in Python (only cells of the first ``n_cols``), and the total
        number of hard cells (more than ``max_hard`` means the list is incomplete).
    """
    n_lines = starts.shape[0] - 1
    values = np.full((n_lines, n_cols), np.nan)
    fields = np.zeros(n_lines, dtype=np.int64)
    blank = np.ones(n_lines, dtype=np.bool_)
    extra = np.zeros(n_lines, dtype=np.bool_)
    hard = np.zeros((max_hard, 4), dtype=np.int64)
    n_hard = 0
    pow10 = _POW10
    flat = values.reshape(-1)
    for r in range(n_lines):
        base = r * n_cols
        pos = starts[r]
        end = starts[r + 1]
        if end > pos and buf[end - 1] == 10:
            end -= 1
        col = 0
        while True:
            if pos < end and col < n_cols:  # the usual cell first
                value, stop = _plain_cell(buf, pos, end, delim, pow10)
                if stop >= 0:
                    flat[np.uint64(base + col)] = value
                    blank[r] = False
                    pos = stop
                    col += 1
                    if pos >= end:
                        break
                    pos += 1  # past the delimiter
                    continue
            # leading spaces
            while (
                pos < end
                and buf[pos] != delim
                and (buf[pos] == 32 or buf[pos] == 9 or buf[pos] == 13)
            ):
                pos += 1
            lo = pos
            if pos < end and buf[pos] != delim:
                blank[r] = False
                if col >= n_cols:
                    extra[r] = True
                    while pos < end and buf[pos] != delim:
                        pos += 1
                else:
                    ok = True
                    neg = False
                    c = buf[pos]
                    if c == 45 or c == 43:
                        neg = c == 45
                        pos += 1
                    mant = 0
                    sig = 0
                    exp = 0
                    digits = 0
                    while pos < end:
                        c = buf[pos]
                        if c < 48 or c > 57:
                            break
                        if sig > 0 or c != 48:
                            sig += 1
                            mant = mant * 10 + (c - 48)
                        digits += 1
                        pos += 1
                    if pos < end and buf[pos] == 46:
                        pos += 1
                        while pos < end:
                            c = buf[pos]
                            if c < 48 or c > 57:
                                break
                            if sig > 0 or c != 48:
                                sig += 1
                                mant = mant * 10 + (c - 48)
                            exp -= 1
                            digits += 1
                            pos += 1
                    if digits == 0 or sig > 15:
                        ok = False
                    if ok and pos < end and (buf[pos] == 101 or buf[pos] == 69):
                        pos += 1
                        eneg = False
                        if pos < end and (buf[pos] == 45 or buf[pos] == 43):
                            eneg = buf[pos] == 45
                            pos += 1
                        e = 0
                        edigits = 0
                        while pos < end:
                            c = buf[pos]
                            if c < 48 or c > 57:
                                break
                            if e < 100000:
                                e = e * 10 + (c - 48)
                            edigits += 1
                            pos += 1
                        if edigits == 0:
                            ok = False
                        exp += -e if eneg else e
                    # trailing spaces, then the delimiter or the end of the line
                    while (
                        pos < end
                        and buf[pos] != delim
                        and (buf[pos] == 32 or buf[pos] == 9 or buf[pos] == 13)
                    ):
                        pos += 1
                    if pos < end and buf[pos] != delim:
                        ok = False
                        while pos < end and buf[pos] != delim:
                            pos += 1
                    if ok and (exp > 22 or exp < -22) and mant != 0:
                        ok = False
                    if ok:
                        if mant == 0:
                            value = 0.0
                        elif exp >= 0:
                            value = float(mant) * pow10[exp]
                        else:
                            value = float(mant) / pow10[-exp]
                        values[r, col] = -value if neg else value
                    else:
                        hi = pos
                        while (
                            hi > lo
                            and (buf[hi - 1] == 32 or buf[hi - 1] == 9 or buf[hi - 1] == 13)
                            and buf[hi - 1] != delim
                        ):
                            hi -= 1
                        _, status = _number(buf, lo, hi, pow10)
                        if status == 1:
                            values[r, col] = np.nan
                        else:
                            values[r, col] = 0.0
                            if n_hard < max_hard:
                                hard[n_hard, 0] = r
                                hard[n_hard, 1] = col
                                hard[n_hard, 2] = lo
                                hard[n_hard, 3] = hi
                            n_hard += 1
            col += 1
            if pos >= end:
                break
            pos += 1  # past the delimiter
        fields[r] = col
    return values, fields, blank, extra, hard[: min(n_hard, max_hard)], n_hard


@njit(cache=True, nogil=True)
def parse_flat(buf):  # type: ignore[no-untyped-def]
    """Parse whitespace-separated numbers (the MOTION block of a BVH file).

    Returns:
        ``values`` float64 (one per token) and the index of the first token that is not a
        number the fast path takes (-1 when every one was), with its byte range.
    """
    n = buf.shape[0]
    out = np.empty(n // 2 + 1)
    k = 0
    i = 0
    pow10 = _POW10
    while i < n:
        c = buf[i]
        if c == 32 or c == 9 or c == 10 or c == 13 or c == 11 or c == 12:
            i += 1
            continue
        value, stop = _plain_number(buf, i, pow10)  # the usual token first
        if stop >= 0:
            c = buf[np.uint64(stop)] if stop < n else np.uint8(32)
            if c == 32 or c == 9 or c == 10 or c == 13 or c == 11 or c == 12:
                out[k] = value
                k += 1
                i = stop
                continue
        lo = i
        while i < n:
            c = buf[i]
            if c == 32 or c == 9 or c == 10 or c == 13 or c == 11 or c == 12:
                break
            i += 1
        value, status = _number(buf, lo, i, pow10)
        if status == 2:
            return out[:k], k, lo, i
        out[k] = value
        k += 1
    return out[:k], -1, 0, 0


@njit(cache=True, nogil=True)
def forward_kinematics(motion, parents, offsets, kinds, axes, columns, counts):  # type: ignore[no-untyped-def]  # noqa: C901 - a compiled kernel: one loop nest
    """World positions of every joint over all frames (see :mod:`mdb.capture.bvh`).

    Args:
        motion: ``(n_frames, n_channels)`` float64 channel values (degrees, file units).
        parents: ``(n_joints,)`` int64 parent index, -1 for a root; parents come first.
        offsets: ``(n_joints, 3)`` float64 OFFSETs.
        kinds: ``(n_joints, k)`` int64, 0 for a rotation channel, 1 for a position channel.
        axes: ``(n_joints, k)`` int64 axis of each channel (0 x, 1 y, 2 z).
        columns: ``(n_joints, k)`` int64 column of each channel in ``motion``.
        counts: ``(n_joints,)`` int64 number of channels of each joint.

    Returns:
        ``(n_frames, n_joints, 3)`` float64 positions in file units.
    """
    n = motion.shape[0]
    n_joints = parents.shape[0]
    pos = np.empty((n, n_joints, 3))
    rot = np.empty((n_joints, 3, 3))
    local = np.empty((3, 3))
    tmp = np.empty((3, 3))
    trans = np.empty(3)
    deg = np.pi / 180.0
    for f in range(n):
        for j in range(n_joints):
            for a in range(3):
                trans[a] = offsets[j, a]
                for b in range(3):
                    local[a, b] = 1.0 if a == b else 0.0
            for c in range(counts[j]):
                value = motion[f, columns[j, c]]
                axis = axes[j, c]
                if kinds[j, c] == 1:
                    trans[axis] = value
                    continue
                cs = np.cos(value * deg)
                sn = np.sin(value * deg)
                # local = local @ R_axis: only the two columns other than ``axis`` change.
                p = (axis + 1) % 3
                q = (axis + 2) % 3
                for a in range(3):
                    lp = local[a, p]
                    lq = local[a, q]
                    local[a, p] = lp * cs + lq * sn
                    local[a, q] = -lp * sn + lq * cs
            parent = parents[j]
            if parent < 0:
                for a in range(3):
                    pos[f, j, a] = trans[a]
                    for b in range(3):
                        rot[j, a, b] = local[a, b]
            else:
                for a in range(3):
                    acc = pos[f, parent, a]
                    for b in range(3):
                        acc += rot[parent, a, b] * trans[b]
                        s = 0.0
                        for m in range(3):
                            s += rot[parent, a, m] * local[m, b]
                        tmp[a, b] = s
                    pos[f, j, a] = acc
                for a in range(3):
                    for b in range(3):
                        rot[j, a, b] = tmp[a, b]
    return pos


@njit(cache=True, nogil=True)
def has_byte(buf, byte):  # type: ignore[no-untyped-def]
    """Whether ``byte`` occurs in ``buf``: blocks of 4 KiB compared without a branch (the
    compiler vectorises them), 3x faster than ``np.any(buf == byte)``, which builds a mask."""
    n = buf.shape[0]
    for lo in range(0, n, 4096):
        found = False
        for i in range(lo, min(n, lo + 4096)):
            found |= buf[i] == byte
        if found:
            return True
    return False


@njit(cache=True, nogil=True)
def scan_lines(buf):  # type: ignore[no-untyped-def]
    """Line starts of ``buf`` and whether its lines are plain.

    Returns:
        ``plain``: True when every line ends in LF or CRLF and no byte occurs at which
        ``str.splitlines`` also breaks (VT, FF, 0x1c-0x1e and, conservatively, 0x85 and 0xe2,
        which start NEL in Latin-1 and the line and paragraph separators in UTF-8); and
        ``starts`` ``(n_lines + 1,)`` int64, where each LF-separated line starts, then the
        end (a final LF ends the last line, it does not start an empty one).
    """
    n = buf.shape[0]
    # Counting passes without branches (the compiler vectorises them): 4-5x faster than one
    # pass that branches on every byte outside printable ASCII, tabs included.
    count = 0
    for i in range(n):
        count += buf[i] == 10
    cr = 0
    for i in range(n):
        cr += buf[i] == 13
    rare = False  # a control byte other than TAB, LF and CR, or one above 127
    for i in range(n):
        c = buf[i]
        rare |= ((c < 32) & (c != 9) & (c != 10) & (c != 13)) | (c > 127)
    trailing = n > 0 and buf[n - 1] == 10
    starts = np.empty(count + (1 if trailing else 2), dtype=np.int64)
    starts[0] = 0
    k = 1
    stop = n - 1 if trailing else n
    i = 0
    while i + 8 <= stop:  # 8 bytes at a time: the LFs are the zero bytes of x
        x = _load8(buf, i) ^ _LFS
        zero = ~(((x & _LOW7) + _LOW7) | x | _LOW7)
        while zero != 0:
            lowest = zero & (~zero + np.uint64(1))
            starts[k] = i + _byte_index(lowest) + 1
            k += 1
            zero ^= lowest
        i += 8
    for j in range(i, stop):
        if buf[j] == 10:
            starts[k] = j + 1
            k += 1
    starts[k] = n
    crlf = 0  # CRs right before an LF
    for j in range(1, count + 1):
        lf = starts[j] - 1 if j < k else n - 1  # the final LF, when the buffer ends in one
        crlf += lf > 0 and buf[lf] == 10 and buf[lf - 1] == 13
    plain = cr == crlf
    if plain and rare:
        for i in range(n):
            c = buf[i]
            if c == 11 or c == 12 or c == 28 or c == 29 or c == 30 or c == 0x85 or c == 0xE2:
                plain = False
                break
    return plain, starts


@njit(cache=True, nogil=True)
def c3d_raw_gaps(words, factor, raw, gaps):  # type: ignore[no-untyped-def]
    """The coordinates and gaps of C3D point words, in one pass.

    ``words`` ``(n, k, 4)``: X, Y, Z and residual of each point (float or integer, native
    byte order). Fills ``raw`` ``(n, k, 3)`` float64 with the coordinates times ``factor``
    (not multiplied where it is 1.0) and ``gaps`` ``(n, k)`` bool: a coordinate not finite,
    all three exactly 0, or a negative residual. The same operations as the numpy path of
    :func:`mdb.capture.c3d.raw_and_gaps`, value by value.
    """
    n, k = words.shape[0], words.shape[1]
    scaled = factor != 1.0
    for f in range(n):
        for j in range(k):
            x = np.float64(words[f, j, 0])
            y = np.float64(words[f, j, 1])
            z = np.float64(words[f, j, 2])
            if scaled:
                x *= factor
                y *= factor
                z *= factor
            raw[f, j, 0] = x
            raw[f, j, 1] = y
            raw[f, j, 2] = z
            finite = np.isfinite(x) and np.isfinite(y) and np.isfinite(z)
            zero = x == 0.0 and y == 0.0 and z == 0.0
            gaps[f, j] = not finite or zero or words[f, j, 3] < 0


@njit(cache=True, nogil=True)
def finish_positions(raw, gaps, scale, out_gaps, out, copy):  # type: ignore[no-untyped-def]
    """:func:`mdb.capture._common.build_capture`'s positions in one pass.

    ``out`` ``(n, k, 3)`` float64 gets the positions from ``raw`` (the same array, or with
    ``copy`` another, e.g. where ``raw`` is a strided view of a reader's table): NaN where
    ``out_gaps`` ``(n, k)`` is set (``gaps`` or a coordinate of ``raw`` not finite), else the
    value times ``scale`` (in place, not multiplied where it is 1.0).
    """
    n, k = raw.shape[0], raw.shape[1]
    scaled = scale != 1.0
    for f in range(n):
        for j in range(k):
            x, y, z = raw[f, j, 0], raw[f, j, 1], raw[f, j, 2]
            gap = gaps[f, j] or not (np.isfinite(x) and np.isfinite(y) and np.isfinite(z))
            out_gaps[f, j] = gap
            if gap:
                out[f, j, 0] = np.nan
                out[f, j, 1] = np.nan
                out[f, j, 2] = np.nan
            elif scaled:
                out[f, j, 0] = x * scale
                out[f, j, 1] = y * scale
                out[f, j, 2] = z * scale
            elif copy:
                out[f, j, 0] = x
                out[f, j, 1] = y
                out[f, j, 2] = z
