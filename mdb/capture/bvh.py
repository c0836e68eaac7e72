"""BVH files: a joint hierarchy and per-frame channels; joint positions by forward kinematics.

Conventions (those of the Biovision format and of the CMU, Mixamo and Blender exports):

* each joint's rotation is the product of its rotation channels *in the order listed*, so
  ``Zrotation Xrotation Yrotation`` gives ``R = Rz @ Rx @ Ry`` (angles in degrees);
* a joint's world rotation is ``R_world(parent) @ R``; its world position is
  ``p_world(parent) + R_world(parent) @ t``, where ``t`` is the joint's position channels when
  it has them (they replace the OFFSET; the root's channels are absolute) and its OFFSET
  otherwise;
* every joint and every End Site becomes a point; an End Site is named ``<joint>_End``.

Units: BVH does not state them. Without ``units=``, the reader takes the rest pose (all
rotations zero), measures its largest extent, and picks the unit among m, cm, mm, in and
cmu (the CMU database unit, 1/0.45 inch) that makes that extent closest to 1.7 m (a human);
the guess is recorded in ``Capture.notes``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mdb.capture._common import (
    MAX_FRAMES,
    UNIT_SCALE,
    build_capture,
    check_frame_count,
    check_rate,
    checked_unit,
    fail,
    file_size,
    read_lines,
)
from mdb.capture.base import Capture
from mdb.capture.registry import FunctionReader, register

_HUMAN_HEIGHT_M = 1.7
_GUESS_UNITS = ("m", "cm", "mm", "in", "cmu")
_AXES = {"x": 0, "y": 1, "z": 2}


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


def _axis_rotation(axis: int, degrees: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(n, 3, 3)`` rotation matrices about one axis."""
    rad = np.deg2rad(degrees)
    c, s = np.cos(rad), np.sin(rad)
    out = np.zeros((degrees.shape[0], 3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[:, axis, axis] = 1.0
    out[:, i, i] = c
    out[:, j, j] = c
    out[:, i, j] = -s
    out[:, j, i] = s
    return out


def forward_kinematics(joints: list[Joint], motion: NDArray[np.float64]) -> NDArray[np.float64]:
    """World positions of every joint over all frames (vectorised over frames).

    Args:
        joints: the hierarchy, parents before children.
        motion: ``(n_frames, n_channels)`` channel values (degrees, file units).

    Returns:
        ``(n_frames, n_joints, 3)`` positions in file units.
    """
    n = motion.shape[0]
    rot = np.empty((len(joints), n, 3, 3))
    pos = np.empty((n, len(joints), 3))
    for k, joint in enumerate(joints):
        local = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        trans = np.broadcast_to(joint.offset, (n, 3)).copy()
        for c, ch in enumerate(joint.channels):
            values = motion[:, joint.first_channel + c]
            axis = _AXES[ch[0]]
            if ch.endswith("rotation"):
                local = local @ _axis_rotation(axis, values)
            else:  # a position channel replaces the offset on its axis
                trans[:, axis] = values
        if joint.parent < 0:
            rot[k] = local
            pos[:, k] = trans
        else:
            parent_rot = rot[joint.parent]
            rot[k] = parent_rot @ local
            pos[:, k] = pos[:, joint.parent] + np.einsum("nij,nj->ni", parent_rot, trans)
    return pos


def guess_bvh_units(joints: list[Joint]) -> tuple[str, str]:
    """Guess the unit from the rest-pose extent (see the module docstring)."""
    rest = forward_kinematics(joints, np.zeros((1, sum(len(j.channels) for j in joints))))[0]
    extent = float((rest.max(axis=0) - rest.min(axis=0)).max())
    if extent <= 0.0:
        return "m", "units unknown (rest pose has no extent); assumed m"
    unit = min(
        _GUESS_UNITS,
        key=lambda u: abs(math.log(extent * UNIT_SCALE[u] / _HUMAN_HEIGHT_M)),
    )
    metres = extent * UNIT_SCALE[unit]
    return unit, (
        f"units guessed as {unit} from the rest-pose extent ({extent:.3g} file units "
        f"= {metres:.2f} m)"
    )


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


def _rate_from_frame_time(frame_time: float) -> float:
    rate = 1.0 / frame_time
    # ".0083333" means 120 Hz: snap to a whole rate within 0.01 %.
    return float(round(rate)) if abs(rate - round(rate)) < 1e-4 * rate else rate


def read_bvh(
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
    size = file_size(path, display)
    lines = read_lines(path, display)
    if not lines or lines[0].strip().upper() != "HIERARCHY":
        raise fail(display, "is not a BVH file (no HIERARCHY on the first line)")
    motion_at = next((i for i, ln in enumerate(lines) if ln.strip().upper() == "MOTION"), None)
    if motion_at is None:
        raise fail(display, "BVH file has no MOTION section")
    joints = parse_hierarchy(" ".join(lines[1:motion_at]).split(), display)
    n_channels = sum(len(j.channels) for j in joints)
    if n_channels == 0:
        raise fail(display, "BVH hierarchy has no channels")
    frames, frame_time, data_at = _motion_header(lines, motion_at + 1, display)
    if frames * n_channels * 2 > size:
        raise fail(
            display,
            f"'Frames: {frames}' of {n_channels} channels is more than the {size}-byte file "
            "can hold",
        )
    check_frame_count(display, frames, max_frames)
    notes: list[str] = []

    rows = [ln for ln in lines[data_at:] if ln.strip()]
    try:
        values = np.array(" ".join(rows).split(), dtype=np.float64)
    except ValueError:
        raise fail(display, "BVH motion data holds a value that is not a number") from None
    if values.size % n_channels:
        raise fail(
            display,
            f"BVH motion data has {values.size} values, not a multiple of {n_channels} channels",
        )
    motion = values.reshape(-1, n_channels)
    if motion.shape[0] == 0:
        raise fail(display, "BVH file has no frames")
    if motion.shape[0] != frames:
        notes.append(f"'Frames: {frames}' but {motion.shape[0]} frames found")
    if rate is None:
        if not frame_time > 0.0:
            raise fail(display, f"BVH 'Frame Time: {frame_time}' is not positive; pass rate=")
        frame_rate = _rate_from_frame_time(frame_time)
    else:
        frame_rate = check_rate(display, rate)

    if units is None:
        unit, note = guess_bvh_units(joints)
        notes.append(note)
    else:
        unit = checked_unit(display, units)
    raw = forward_kinematics(joints, motion)
    labels = tuple(j.name for j in joints)
    gaps = np.zeros(raw.shape[:2], dtype=bool)
    capture = build_capture(
        path=path,
        fmt="bvh",
        rate=frame_rate,
        labels=labels,
        raw=raw,
        gaps=gaps,
        scale=UNIT_SCALE[unit],
        units=unit,
        notes=notes,
    )
    return replace(capture, parents=tuple(j.parent for j in joints))


register(FunctionReader("bvh", (".bvh",), read_bvh))
