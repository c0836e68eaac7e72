"""The points of a C3D file read directly with numpy: header, parameter section, point block.

This is the fast path of :func:`mdb.capture.c3d.read_c3d`. It reads the common case (Intel,
DEC or SGI/MIPS processor formats; 16-bit integer or float storage; ``POINT:SCALE``;
residuals; frame counts above the header's 65 535 from ``POINT:FRAMES`` as a float or from
``TRIAL:ACTUAL_START_FIELD``/``ACTUAL_END_FIELD``) and raises :class:`Unsupported` for anything
else, or for any disagreement inside the file that it does not know how ezc3d resolves; the
caller then hands the file to ezc3d, the reference. Pure numpy cannot crash the process, so it
runs in-process; every count is checked against the file size before anything is allocated.

The one disagreement it does resolve: a header (or ``POINT:FRAMES``) that claims more frames
than the point block holds (Optotrak exports): the frames present are read, with a note.
"""

from __future__ import annotations

import math
import re
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

_INTEL, _DEC, _MIPS = 84, 85, 86
_BLOCK = 512
_PRINTABLE = re.compile(rb"[\x20-\x7e]+")
_READ_GROUPS = frozenset({"POINT", "ANALOG", "TRIAL"})
#: the character parameters :func:`read_points` reads (of POINT); the others of the groups
#: read (descriptions: as many strings as labels) are checked, not split into strings
_TEXT_READ = re.compile(r"POINT:(LABELS\d*|UNITS|ANGLES|FORCES|MOMENTS|POWERS|SCALARS|REACTIONS)")


class Unsupported(Exception):  # noqa: N818  (not an error: a reason to use ezc3d)
    """The file is outside what this reader handles; ``str()`` says why (for logs)."""


@dataclass(frozen=True)
class C3DPoints:
    """What the fast reader gives.

    Attributes:
        words: ``(n_frames, n_points, 4)`` the file's X, Y, Z and residual word of each point
            (a view of the file's bytes: float32 or int16); coordinates are ``words[..., :3]``
            times ``factor``.
        factor: ``POINT:SCALE`` (as float32) for integer storage, 1.0 for float storage.
        labels: ``POINT:LABELS``, ``LABELS2``, ... in order (trailing spaces removed).
        model: the labels listed by the model-output parameters (``POINT:ANGLES`` ...).
        units: ``POINT:UNITS``'s first string, or None.
        rate: ``POINT:RATE`` in Hz, or 0.0 when absent.
        header_rate: the header's frame rate in Hz.
        notes: what was noticed while reading (a frame count the data does not hold).
    """

    words: NDArray[Any]
    factor: float
    labels: tuple[str, ...]
    model: frozenset[str]
    units: str | None
    rate: float
    header_rate: float
    notes: tuple[str, ...]


#: parameter values: strings for character parameters, a 1-D array for numbers
Value = list[str] | NDArray[np.float64]


def dec_to_float(buf: bytes | NDArray[np.uint8]) -> NDArray[np.float32]:
    """Convert DEC (VAX F-floating) 32-bit floats to IEEE ``float32``.

    A DEC float is stored as two little-endian 16-bit words, the high word first, with an
    exponent bias of 128 and a hidden ``0.1`` mantissa: swapping the words gives the IEEE bit
    pattern of 4 times the value. An exponent of 0 is zero.
    """
    words = np.frombuffer(buf, dtype="<u2").reshape(-1, 2)
    swapped = np.ascontiguousarray(words[:, ::-1]).view("<f4").ravel()
    out = (swapped / np.float32(4.0)).astype(np.float32)
    out[(words[:, 0] & 0x7F80) == 0] = 0.0
    return out


def _floats(buf: bytes, processor: int) -> NDArray[np.float32]:
    if processor == _DEC:
        return dec_to_float(buf)
    return np.frombuffer(buf, dtype=">f4" if processor == _MIPS else "<f4").astype(np.float32)


def _parameters(section: bytes, processor: int) -> dict[tuple[str, str], Value]:
    """Parse the parameter section (without its 4-byte header) into ``{(GROUP, NAME): value}``
    for the groups :func:`read_points` reads, with the character parameters it reads.

    Raises:
        Unsupported: an entry runs past the section, a name is not printable ASCII, a
            character value is not UTF-8, or a parameter names an unknown group.
    """
    end = ">" if processor == _MIPS else "<"
    order: Literal["big", "little"] = "big" if processor == _MIPS else "little"
    groups: dict[int, str] = {}
    raw: list[tuple[int, str, int, bytes, tuple[int, ...]]] = []
    pos, n = 0, len(section)
    # bytes indexed directly (an int each), signed where C3D says so: a few struct calls per
    # entry were half of this function's time
    while pos + 2 <= n:
        name_len = section[pos]
        name_len = 256 - name_len if name_len > 127 else name_len  # abs() of a signed byte
        if name_len == 0:
            break
        group_id = section[pos + 1]
        group_id = group_id - 256 if group_id > 127 else group_id
        name_bytes = section[pos + 2 : pos + 2 + name_len]
        at = pos + 2 + name_len
        if at + 2 > n or not _PRINTABLE.fullmatch(name_bytes):
            raise Unsupported(f"parameter entry at byte {pos} is malformed")
        name = name_bytes.decode("ascii").upper()
        step = int.from_bytes(section[at : at + 2], order, signed=True)
        if step < 0:
            raise Unsupported(f"parameter {name} has a negative offset")
        if group_id < 0:
            groups[-group_id] = name
        elif group_id > 0:
            if at + 4 > n:
                raise Unsupported(f"parameter {name} runs past the section")
            kind = section[at + 2]
            kind = kind - 256 if kind > 127 else kind
            n_dims = section[at + 3]
            dims = tuple(section[at + 4 : at + 4 + n_dims])
            start = at + 4 + n_dims
            count = math.prod(dims) if n_dims else 1
            size = abs(kind) * count
            if kind not in (-1, 1, 2, 4) or len(dims) != n_dims or start + size > n:
                raise Unsupported(f"parameter {name} runs past the section or has type {kind}")
            raw.append((group_id, name, kind, section[start : start + size], dims))
        if step == 0:
            break
        pos = at + step
    out: dict[tuple[str, str], Value] = {}
    for group_id, name, kind, data, dims in raw:
        group = groups.get(group_id)
        if group is None:
            raise Unsupported(f"parameter {name} belongs to no group ({group_id})")
        if group not in _READ_GROUPS:  # never looked at: not decoded
            continue
        if kind != -1 or _TEXT_READ.fullmatch(f"{group}:{name}"):
            out[(group, name)] = _value(data, kind, dims, processor, end)
        else:
            _text(data)  # not read, but a text that is not ASCII still goes to ezc3d
    return out


def _text(data: bytes) -> str:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise Unsupported("a character parameter is not UTF-8") from None
    if len(text) != len(data):  # multi-byte characters: let ezc3d decide the split
        raise Unsupported("a character parameter holds non-ASCII text")
    return text


def _value(data: bytes, kind: int, dims: tuple[int, ...], processor: int, end: str) -> Value:
    if kind == -1:
        width = dims[0] if dims else 1
        text = _text(data)
        if width == 0:
            return []
        # ezc3d ends a string at its first NUL and drops trailing spaces; so does this
        return [
            text[i : i + width].split("\x00", 1)[0].rstrip(" ") for i in range(0, len(text), width)
        ]
    if kind == 1:
        return np.frombuffer(data, dtype=np.int8).astype(np.float64)
    if kind == 2:
        return np.frombuffer(data, dtype=end + "i2").astype(np.float64)
    return _floats(data, processor).astype(np.float64)


def _number(params: dict[tuple[str, str], Value], key: tuple[str, str]) -> float | None:
    value = params.get(key)
    if isinstance(value, np.ndarray) and value.size:
        return float(value[0])
    return None


def _strings(params: dict[tuple[str, str], Value], key: tuple[str, str]) -> list[str]:
    value = params.get(key)
    if value is None:
        return []
    if not isinstance(value, list):
        raise Unsupported(f"{key[0]}:{key[1]} is not text")
    return value


def _long_field(params: dict[tuple[str, str], Value], name: str) -> int | None:
    """A TRIAL field stored as two 16-bit words (low, high) of an unsigned 32-bit count."""
    value = params.get(("TRIAL", name))
    if not isinstance(value, np.ndarray) or value.size != 2:
        return None
    low, high = (int(v) & 0xFFFF for v in value)
    return low + (high << 16)


def _claims(params: dict[tuple[str, str], Value], first: int, last: int) -> list[tuple[int, str]]:
    """The frame counts the file claims, each with where it says so (one, or two that
    disagree); :func:`_frames` checks them against the data."""
    header = last - first + 1 if last >= first else 0
    frames = params.get(("POINT", "FRAMES"))
    param: int | None = None
    if isinstance(frames, np.ndarray) and frames.size == 1:
        value = float(frames[0])
        param = int(value) if value >= 0 else int(value) & 0xFFFF  # int16 used as unsigned
    start, stop = _long_field(params, "ACTUAL_START_FIELD"), _long_field(params, "ACTUAL_END_FIELD")
    trial = stop - start + 1 if start is not None and stop is not None and stop >= start else None
    if last != 65535 and header > 0:
        if param is None or param == header:
            return [(header, "the header")]
        return [(header, "the header"), (param, "POINT:FRAMES")]
    # the header is at its 16-bit limit (or empty): the extensions say how many there are
    if trial is not None and trial > 0 and (param is None or param in (trial, trial & 0xFFFF)):
        return [(trial, "TRIAL:ACTUAL_END_FIELD")]
    if param is not None and param > 0 and trial is None:
        return [(param, "POINT:FRAMES")]
    raise Unsupported(
        f"frame counts disagree (header {header}, POINT:FRAMES {param}, TRIAL {trial})"
    )


def _frames(claims: list[tuple[int, str]], present: int) -> tuple[int, list[str]]:
    """The frames to read, given the claims and the whole frames the point block holds."""
    if present == 0:
        raise Unsupported("no complete frame")
    if len(claims) == 1:
        claim, source = claims[0]
        if claim <= present:
            return claim, []
        return present, [f"{source} claims {claim} frames but the file holds {present}: read those"]
    # two claims that disagree: resolvable only when the data decides between them
    over = [(c, s) for c, s in claims if c > present]
    exact = [(c, s) for c, s in claims if c == present]
    if len(over) == 2 or (len(over) == 1 and exact):
        claim, source = max(over)
        return present, [f"{source} claims {claim} frames but the file holds {present}: read those"]
    raise Unsupported(f"frame counts disagree: {claims}, the data holds {present}")


def read_points(path: Path, *, size: int) -> C3DPoints:  # noqa: C901, PLR0915 - header, parameters, point block: one format
    """Read a C3D file's points with numpy.

    Args:
        path: the file (already checked to be a C3D of ``size`` bytes with a sound header).
        size: its size in bytes.

    Returns:
        The points and what the parameters say about them.

    Raises:
        Unsupported: anything this reader does not handle or any inconsistency; the caller
            reads the file with ezc3d instead.
        OSError: the file cannot be read.
    """
    with path.open("rb") as fh:
        head = fh.read(_BLOCK)
        if len(head) < _BLOCK or head[1] != 0x50 or head[0] < 1:
            raise Unsupported("no C3D header")
        end = "<"
        param_at = (head[0] - 1) * _BLOCK
        fh.seek(param_at)
        first4 = fh.read(4)
        if len(first4) < 4 or first4[2] < 1:
            raise Unsupported("no parameter section")
        processor = first4[3]
        if processor not in (_INTEL, _DEC, _MIPS):
            raise Unsupported(f"processor type {processor}")
        end = ">" if processor == _MIPS else "<"
        data_block = struct.unpack(end + "H", head[16:18])[0]
        # The section runs to the point data: its block count (byte 3) is sometimes too small.
        length = (data_block - 1) * _BLOCK - param_at
        if length < first4[2] * _BLOCK:
            raise Unsupported(f"data start block {data_block} overlaps the parameters")
        section = first4 + fh.read(length - 4)
    if len(section) < length:
        raise Unsupported("the parameter section is truncated")
    n_points, n_analog, first, last, _gap = struct.unpack(end + "HHHHH", head[2:12])
    header_scale = float(_floats(head[12:16], processor)[0])
    header_rate = float(_floats(head[20:24], processor)[0])
    params = _parameters(section[4:], processor)

    used = _number(params, ("POINT", "USED"))
    if used is None or int(used) != n_points or n_points == 0:
        raise Unsupported(f"POINT:USED {used} and the header's {n_points} points disagree")
    scale = _number(params, ("POINT", "SCALE"))
    if scale is None or scale == 0.0 or (scale < 0) != (header_scale < 0):
        raise Unsupported(f"POINT:SCALE {scale} and the header's {header_scale} disagree")
    start = _number(params, ("POINT", "DATA_START"))
    if start is not None and int(start) & 0xFFFF != data_block:
        raise Unsupported(f"POINT:DATA_START {start} and the header's {data_block} disagree")
    analog_used = _number(params, ("ANALOG", "USED"))
    if analog_used is None and n_analog == 0:
        analog_used = 0.0  # no ANALOG group and no analog data
    per_sample = struct.unpack(end + "H", head[18:20])[0]
    if analog_used is None or n_analog != int(analog_used) * (per_sample if analog_used else 0):
        # ezc3d sizes the analog block from the parameters: follow it only where they agree
        raise Unsupported(
            f"ANALOG:USED {analog_used} x {per_sample} disagrees with the header's {n_analog}"
        )
    if analog_used:
        analog_rate = _number(params, ("ANALOG", "RATE"))
        point_rate = _number(params, ("POINT", "RATE"))
        if not analog_rate or not point_rate or analog_rate != per_sample * point_rate:
            raise Unsupported(f"ANALOG:RATE {analog_rate} is not {per_sample} x POINT:RATE")
    claims = _claims(params, first, last)

    is_float = scale < 0
    width = 4 if is_float else 2
    per_frame = 4 * n_points + n_analog  # values per frame: X Y Z residual per point, analogs
    frame_bytes = per_frame * width
    offset = (data_block - 1) * _BLOCK
    present = max(size - offset, 0) // frame_bytes
    n_frames, notes = _frames(claims, present)
    count = n_frames * per_frame
    with path.open("rb") as fh:
        fh.seek(offset)
        buf = fh.read(count * width)
    if len(buf) != count * width:
        raise Unsupported("the point block is shorter than the file size says")
    # (n_frames, n_points, 4) words of each point, the analog samples left out before converting
    frames = np.frombuffer(buf, dtype=np.uint8).reshape(n_frames, frame_bytes)
    words = frames[:, : 4 * width * n_points].reshape(n_frames, n_points, 4 * width)
    pts: NDArray[Any]
    if is_float and processor == _DEC:
        pts = dec_to_float(np.ascontiguousarray(words)).reshape(n_frames, n_points, 4)
    else:
        kind = ("<" if processor != _MIPS else ">") + ("f4" if is_float else "i2")
        pts = words.view(kind)  # a view: no copy
    labels: list[str] = []
    for suffix in ("", *(str(i) for i in range(2, 100))):
        key = ("POINT", f"LABELS{suffix}")
        if key not in params:
            break
        labels += _strings(params, key)
    model_groups = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS")
    model = frozenset(s.strip() for g in model_groups for s in _strings(params, ("POINT", g)))
    unit_list = _strings(params, ("POINT", "UNITS"))
    rate = _number(params, ("POINT", "RATE"))
    return C3DPoints(
        words=pts,
        factor=1.0 if is_float else float(np.float32(scale)),
        labels=tuple(labels),
        model=model,
        units=unit_list[0] if unit_list else None,
        rate=rate if rate is not None else 0.0,
        header_rate=header_rate,
        notes=tuple(notes),
    )
