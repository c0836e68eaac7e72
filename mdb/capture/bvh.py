"""BVH files: a joint hierarchy and per-frame channels; joint positions by forward kinematics.

Conventions (those of the Biovision format and of the CMU, Mixamo and Blender exports):

* each joint's rotation is the product of its rotation channels *in the order listed*, so
  ``Zrotation Xrotation Yrotation`` gives ``R = Rz @ Rx @ Ry`` (angles in degrees);
* a joint's world rotation is ``R_world(parent) @ R``; its world position is
  ``p_world(parent) + R_world(parent) @ t``, where ``t`` is the joint's position channels when
  it has them (they replace the OFFSET; the root's channels are absolute) and its OFFSET
  otherwise;
* every joint and every End Site becomes a point; an End Site is named ``<joint>_End``;
* a ``Frames:`` count larger than the rows present is noted and the frames present are read.

Units: BVH does not state them. Without ``units=``, the reader builds the rest pose from the
OFFSETs alone (all rotations zero; position channels, which some exporters give every joint,
are ignored) below the first joint with two or more children (the hips: a root placed far
from the body, as in the Bandai-Namco files, does not count), measures its largest extent, and
picks the unit among m, cm, mm, in and cmu (the CMU database unit, 1/0.45 inch) that makes that
extent closest to 1.7 m (a human). The guess is then checked: the body must be 0.5 m to 2.6 m
tall and the hands (joints named hand or wrist, else all joints) must move slower than
30 m/s (99th percentile over frames); the next closest unit that passes is taken otherwise.
The guess is stated in ``Capture.notes`` as ``units guessed: cm (rest-pose height 1.72 m, peak
hand speed 3.4 m/s)``.

A first frame that is a rest pose (Xsens exports start with a T-pose): where the hands jump
more than 1 m between frames 0 and 1 but move less than a quarter of that between frames 1 and
2, frame 0 is dropped, with a note.

The MOTION numbers are parsed and the forward kinematics run in compiled loops
(:mod:`mdb.capture._kernels`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mdb.capture._common import (
    MAX_FRAMES,
    UNIT_SCALE,
    TextFile,
    build_capture,
    check_frame_count,
    check_rate,
    checked_unit,
    fail,
)
from mdb.capture.base import Capture
from mdb.capture.registry import FunctionReader, register
from mdb.capture.tables import snap_rate
from mdb.errors import CaptureError

_HUMAN_HEIGHT_M = 1.7
_HEIGHT_RANGE_M = (0.5, 2.6)  # a plausible rest-pose extent, children to tall adults
_MAX_HAND_SPEED_M_S = 30.0  # a pitcher's hand peaks near 25 m/s
_REST_JUMP_M = 1.0  # a first-frame jump of the hands this large is a rest pose, not motion
_GUESS_UNITS = ("m", "cm", "mm", "in", "cmu")
_AXES = {"x": 0, "y": 1, "z": 2}
_MOTION = re.compile(rb"^[ \t\r]*MOTION[ \t\r]*$", re.MULTILINE | re.IGNORECASE)
_MOTION_HEADER_LINES = 8  # lines decoded after MOTION to find 'Frames:' and 'Frame Time:'


@dataclass
class Joint:
    """One node of the hierarchy: ``parent`` is an index into the joint list (-1 for root)."""

    name: str
    parent: int
    offset: NDArray[np.float64]
    channels: list[str] = field(default_factory=list)
    first_channel: int = 0  # column of its first channel in a motion row


def _fail_at(display: str, what: str) -> Exception:
    return fail(display, f"malformed BVH hierarchy: {what}")


def parse_hierarchy(tokens: list[str], display: str) -> list[Joint]:  # noqa: C901, PLR0915 - one token grammar, read in one pass
    """Parse the whitespace-split HIERARCHY section into joints, parents before children."""
    joints: list[Joint] = []
    stack: list[int] = []
    pos = 0
    n_channels = 0

    def take(count: int) -> list[str]:
        nonlocal pos
        if pos + count > len(tokens):
            raise _fail_at(display, "unexpected end of the hierarchy")
        out = tokens[pos : pos + count]
        pos += count
        return out

    while pos < len(tokens):
        tok = take(1)[0]
        upper = tok.upper()
        if upper in ("ROOT", "JOINT", "END"):
            if upper == "ROOT" and joints and stack:
                raise _fail_at(display, "ROOT inside another joint")
            if upper != "ROOT" and not stack:
                raise _fail_at(display, f"{tok} outside ROOT")
            name_parts = []
            while pos < len(tokens) and tokens[pos] != "{":
                name_parts.append(take(1)[0])
            take(1)  # "{"
            parent = stack[-1] if stack else -1
            if upper == "END":
                name = f"{joints[parent].name}_End"
            else:
                name = " ".join(name_parts) or f"joint{len(joints)}"
            joints.append(Joint(name=name, parent=parent, offset=np.zeros(3)))
            stack.append(len(joints) - 1)
        elif upper == "OFFSET":
            if not stack:
                raise _fail_at(display, "OFFSET outside a joint")
            try:
                joints[stack[-1]].offset = np.array([float(v) for v in take(3)])
            except ValueError:
                raise _fail_at(display, f"bad OFFSET of {joints[stack[-1]].name}") from None
        elif upper == "CHANNELS":
            if not stack:
                raise _fail_at(display, "CHANNELS outside a joint")
            count_text = take(1)[0]
            if not count_text.isdigit():
                raise _fail_at(display, f"bad channel count {count_text!r}")
            names = take(int(count_text))
            for ch in names:
                low = ch.lower()
                if len(low) < 2 or low[0] not in _AXES or low[1:] not in ("rotation", "position"):
                    raise _fail_at(display, f"unknown channel {ch!r}")
            joint = joints[stack[-1]]
            joint.channels = [c.lower() for c in names]
            joint.first_channel = n_channels
            n_channels += len(names)
        elif tok == "}":
            if not stack:
                raise _fail_at(display, "unbalanced '}'")
            stack.pop()
        else:
            raise _fail_at(display, f"unexpected {tok!r}")
    if stack:
        raise _fail_at(display, "unbalanced '{'")
    if not joints:
        raise _fail_at(display, "no ROOT")
    return joints


def _channel_table(
    joints: list[Joint],
) -> tuple[NDArray[np.int64], ...]:
    """The hierarchy as arrays for the compiled forward kinematics."""
    k = max(1, max(len(j.channels) for j in joints))
    kinds = np.zeros((len(joints), k), dtype=np.int64)
    axes = np.zeros((len(joints), k), dtype=np.int64)
    columns = np.zeros((len(joints), k), dtype=np.int64)
    for i, joint in enumerate(joints):
        for c, ch in enumerate(joint.channels):
            kinds[i, c] = 0 if ch.endswith("rotation") else 1
            axes[i, c] = _AXES[ch[0]]
            columns[i, c] = joint.first_channel + c
    counts = np.array([len(j.channels) for j in joints], dtype=np.int64)
    parents = np.array([j.parent for j in joints], dtype=np.int64)
    return parents, kinds, axes, columns, counts


def forward_kinematics(joints: list[Joint], motion: NDArray[np.float64]) -> NDArray[np.float64]:
    """World positions of every joint over all frames.

    Args:
        joints: the hierarchy, parents before children.
        motion: ``(n_frames, n_channels)`` channel values (degrees, file units).

    Returns:
        ``(n_frames, n_joints, 3)`` positions in file units.
    """
    from mdb.capture import small

    if small.use_small(motion.shape[0] * len(joints), small.SMALL_MAX_JOINT_FRAMES):
        compiled = small.forward_kinematics
    else:
        from mdb.capture._kernels import forward_kinematics as compiled

    parents, kinds, axes, columns, counts = _channel_table(joints)
    offsets = np.array([j.offset for j in joints], dtype=np.float64).reshape(len(joints), 3)
    result: NDArray[np.float64] = compiled(
        np.ascontiguousarray(motion, dtype=np.float64),
        parents,
        offsets,
        kinds,
        axes,
        columns,
        counts,
    )
    return result


def rest_pose(joints: list[Joint]) -> NDArray[np.float64]:
    """``(n_joints, 3)`` positions (file units) from the OFFSETs alone, all rotations zero."""
    pos = np.zeros((len(joints), 3))
    for k, joint in enumerate(joints):
        pos[k] = joint.offset if joint.parent < 0 else pos[joint.parent] + joint.offset
    return pos


def _body(joints: list[Joint]) -> list[int]:
    """Indices of the subtree of the first joint with two or more children (the hips)."""
    children = [0] * len(joints)
    for joint in joints:
        if joint.parent >= 0:
            children[joint.parent] += 1
    top = next((k for k, c in enumerate(children) if c >= 2), 0)
    inside = {top}
    for k, joint in enumerate(joints):
        if joint.parent in inside:
            inside.add(k)
    return sorted(inside)


def _hands(labels: list[str]) -> list[int]:
    """Indices of the joints named hand or wrist (all joints when none is)."""
    words = ("hand", "wrist")
    found = [k for k, name in enumerate(labels) if any(w in name.lower() for w in words)]
    return found or list(range(len(labels)))


def _peak_speed(raw: NDArray[np.float64], hands: list[int], rate: float) -> float:
    """99th percentile over frames of the fastest hand's speed, file units per second."""
    if raw.shape[0] < 3:
        return 0.0
    step = np.linalg.norm(np.diff(raw[:, hands], axis=0), axis=2).max(axis=1)
    return float(np.percentile(step, 99.0)) * rate


def guess_bvh_units(
    joints: list[Joint], raw: NDArray[np.float64] | None = None, rate: float = 0.0
) -> tuple[str, str]:
    """Guess the unit from the rest pose and check it on the motion (see the module docstring).

    Args:
        joints: the hierarchy.
        raw: ``(n_frames, n_joints, 3)`` positions in file units, for the hand-speed check.
        rate: frame rate, Hz.

    Returns:
        ``(unit, note)``.
    """
    rest = rest_pose(joints)[_body(joints)]
    extent = float((rest.max(axis=0) - rest.min(axis=0)).max())
    if extent <= 0.0:
        return "m", "units unknown (rest-pose offsets have no extent); assumed m"
    speed = 0.0
    if raw is not None and rate > 0.0:
        speed = _peak_speed(raw, _hands([j.name for j in joints]), rate)
    ranked = sorted(
        _GUESS_UNITS, key=lambda u: abs(math.log(extent * UNIT_SCALE[u] / _HUMAN_HEIGHT_M))
    )
    plausible = [
        u
        for u in ranked
        if _HEIGHT_RANGE_M[0] <= extent * UNIT_SCALE[u] <= _HEIGHT_RANGE_M[1]
        and speed * UNIT_SCALE[u] <= _MAX_HAND_SPEED_M_S
    ]
    unit = plausible[0] if plausible else ranked[0]
    scale = UNIT_SCALE[unit]
    facts = f"rest-pose height {extent * scale:.2f} m"
    if raw is not None and raw.shape[0] >= 3:
        facts += f", peak hand speed {speed * scale:.1f} m/s"
    if not plausible:
        facts += "; implausible in every unit, pass units="
    elif unit != ranked[0]:
        facts += f"; {ranked[0]} would be implausible"
    return unit, f"units guessed: {unit} ({facts})"


def _rest_first_frame(positions: NDArray[np.float64], hands: list[int]) -> float | None:
    """The hands' jump (m) from frame 0 to 1 where frame 0 is a rest pose, else None."""
    if positions.shape[0] < 3:
        return None
    first = float(np.linalg.norm(positions[1, hands] - positions[0, hands], axis=1).max())
    second = float(np.linalg.norm(positions[2, hands] - positions[1, hands], axis=1).max())
    if first > _REST_JUMP_M and second < 0.25 * first:
        return first
    return None


def _motion_header(lines: list[str], start: int, display: str) -> tuple[int, float, int]:
    """Parse ``Frames:`` and ``Frame Time:`` after MOTION; return frames, frame time, data line."""
    frames = frame_time = None
    i = start
    while i < len(lines) and (frames is None or frame_time is None):
        text = lines[i].strip()
        low = text.lower()
        if low.startswith("frames:"):
            value = text.split(":", 1)[1].strip()
            if not value.isdigit():
                raise fail(display, f"bad BVH 'Frames:' value {value!r}")
            frames = int(value)
        elif low.startswith("frame time:"):
            value = text.split(":", 1)[1].strip()
            try:
                frame_time = float(value)
            except ValueError:
                raise fail(display, f"bad BVH 'Frame Time:' value {value!r}") from None
        elif text:
            raise fail(display, f"expected 'Frames:' and 'Frame Time:' after MOTION, got {text!r}")
        i += 1
    if frames is None or frame_time is None:
        raise fail(display, "BVH MOTION section lacks 'Frames:' or 'Frame Time:'")
    return frames, frame_time, i


def _motion_values(buf: NDArray[np.uint8], display: str) -> NDArray[np.float64]:
    """All numbers of the MOTION rows (their bytes), in order (one compiled pass, ``float()``
    for the rare tokens it does not take)."""
    from mdb.capture import small

    if small.use_small(buf.shape[0]):
        values = small.parse_flat(buf)
        if values is None:
            raise fail(display, "BVH motion data holds a value that is not a number")
        return values
    from mdb.capture._kernels import parse_flat

    parts: list[NDArray[np.float64]] = []
    while True:
        values, bad, lo, hi = parse_flat(buf)
        parts.append(values)
        if bad < 0:
            break
        try:
            parts.append(np.array([float(buf[lo:hi].tobytes().decode("utf-8"))]))
        except (ValueError, UnicodeDecodeError):
            raise fail(display, "BVH motion data holds a value that is not a number") from None
        buf = buf[hi:]
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def read_bvh(  # noqa: C901, PLR0915 - the reader's steps, each a call; the checks between them
    path: Path,
    *,
    display: str,
    units: str | None = None,
    rate: float | None = None,
    max_frames: int = MAX_FRAMES,
) -> Capture:
    """Read a BVH file and compute the positions of all joints and End Sites.

    Returns:
        A Capture with ``positions`` ``(n_frames, n_joints + n_end_sites, 3)`` in metres.
    """
    text = TextFile(path, display)
    head = text.head(1)
    if not head or head[0].strip().upper() != "HIERARCHY":
        raise fail(display, "is not a BVH file (no HIERARCHY on the first line)")
    found = _MOTION.search(text.data.data) if text.plain else None
    motion_at: int | None
    if found is not None:  # decode the hierarchy and the motion header only
        motion_at = text.line_at(found.start())
        lines = text.head(motion_at + _MOTION_HEADER_LINES)
    else:
        lines = text.lines
        motion_at = next((i for i, ln in enumerate(lines) if ln.strip().upper() == "MOTION"), None)
    if motion_at is None:
        raise fail(display, "BVH file has no MOTION section")
    joints = parse_hierarchy(" ".join(lines[1:motion_at]).split(), display)
    n_channels = sum(len(j.channels) for j in joints)
    if n_channels == 0:
        raise fail(display, "BVH hierarchy has no channels")
    try:
        frames, frame_time, data_at = _motion_header(lines, motion_at + 1, display)
    except CaptureError:
        if len(lines) == len(text.lines):
            raise
        lines = text.lines  # the motion header is further down than the lines decoded
        frames, frame_time, data_at = _motion_header(lines, motion_at + 1, display)
    notes: list[str] = []

    if text.plain:
        values = _motion_values(text.body(data_at), display)
    else:
        data = "\n".join(lines[data_at:]).encode("utf-8")
        values = _motion_values(np.frombuffer(data, dtype=np.uint8), display)
    if values.size % n_channels:
        raise fail(
            display,
            f"BVH motion data has {values.size} values, not a multiple of {n_channels} channels",
        )
    motion = values.reshape(-1, n_channels)
    if motion.shape[0] == 0:
        raise fail(display, "BVH file has no frames")
    check_frame_count(display, motion.shape[0], max_frames)
    if motion.shape[0] < frames:
        notes.append(
            f"'Frames: {frames}' but {motion.shape[0]} frames found: read the frames present"
        )
    elif motion.shape[0] != frames:
        notes.append(f"'Frames: {frames}' but {motion.shape[0]} frames found")
    if rate is None:
        if not frame_time > 0.0:
            raise fail(display, f"BVH 'Frame Time: {frame_time}' is not positive; pass rate=")
        frame_rate = snap_rate(1.0 / frame_time)
    else:
        frame_rate = check_rate(display, rate)

    raw = forward_kinematics(joints, motion)
    labels = tuple(j.name for j in joints)
    if units is None:
        unit, note = guess_bvh_units(joints, raw, frame_rate)
        notes.append(note)
    else:
        unit = checked_unit(display, units)
    jump = _rest_first_frame(raw[:3] * UNIT_SCALE[unit], _hands(list(labels)))
    if jump is not None:
        raw = raw[1:]
        notes.append(f"frame 0 dropped: a rest pose (the hands jump {jump:.2f} m to frame 1)")
    gaps = np.zeros(raw.shape[:2], dtype=bool)
    return build_capture(
        path=path,
        fmt="bvh",
        rate=frame_rate,
        labels=labels,
        raw=raw,
        gaps=gaps,
        scale=UNIT_SCALE[unit],
        units=unit,
        notes=notes,
        parents=[j.parent for j in joints],
    )


register(FunctionReader("bvh", (".bvh",), read_bvh))
