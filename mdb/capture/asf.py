"""Acclaim ASF/AMC (the CMU motion capture database's own format): an ``.asf`` skeleton and
``.amc`` motions; joint positions by forward kinematics.

The ``.amc`` is what is read (the registry's suffix); its skeleton is found beside it
(:func:`find_skeleton`): ``<stem>.asf``, then CMU's naming (``02_01.amc`` -> ``02.asf``), then
the longest ``.asf`` stem that begins the motion's stem (``charleston1.amc`` ->
``charleston.asf``), then the only ``.asf`` of the folder.

Kinematics (the Acclaim convention, as CMU's files use it): each bone has an ``axis`` (three
angles, degrees, in the order named, e.g. ``XYZ``) giving the matrix ``C``; a frame gives the
bone's ``dof`` angles, whose rotation ``M`` applies them in the order listed (``rx ry rz``:
``M = Rz @ Ry @ Rx``). The bone's local rotation is ``L = C @ M @ C^-1`` and its world
rotation ``R = R_parent @ L``; the bone ends at ``start + R @ (direction * length)`` and starts
where its parent ends (the root's children start at the root position). The root's ``order``
line names which AMC values are its translation and rotation.

Points: ``root`` and one point per bone at its **start** (its proximal joint: ``rhumerus`` is
the shoulder, ``rradius`` the elbow, ``rwrist`` the wrist, as BVH names a joint by the segment
it starts), plus ``<bone>_End`` at the end of each leaf bone. ``Capture.parents`` follows the
bone hierarchy.

Units: ``:units length L`` means one file unit is ``1 / L`` inch (CMU: ``length 0.45``, units
``"cmu"``, see http://mocap.cs.cmu.edu/faqs.php); ``units=`` overrides. Rate: an AMC does not
state it; CMU's are 120 Hz, which is assumed with a note unless ``rate=`` is given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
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

#: Frame rate assumed for AMC files (CMU's), Hz.
AMC_RATE = 120.0
#: ASF files larger than this are refused (real ones are ~7 KB).
MAX_ASF_BYTES = 4 << 20
_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass
class Bone:
    """One ASF bone: ``parent`` indexes the bone list (-1: the root)."""

    name: str
    direction: NDArray[np.float64]
    length: float
    axis: NDArray[np.float64]  # degrees
    axis_order: str
    dof: list[str] = field(default_factory=list)
    parent: int = -1


@dataclass
class Skeleton:
    bones: list[Bone]
    root_order: list[str]
    root_axis: str
    root_position: NDArray[np.float64]
    root_orientation: NDArray[np.float64]
    length_unit: float


def _rot(axis: int, degrees: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(n, 3, 3)`` rotations about one axis."""
    a = np.deg2rad(degrees)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros((a.shape[0], 3, 3))
    i, j = [(1, 2), (0, 2), (0, 1)][axis]
    out[:, axis, axis] = 1.0
    out[:, i, i] = c
    out[:, j, j] = c
    sign = -1.0 if axis == 1 else 1.0  # R_y has its sine signs the other way round
    out[:, i, j] = -s * sign
    out[:, j, i] = s * sign
    return out


def _euler(order: str, angles: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(n, 3, 3)``: rotations applied in ``order`` (``"xyz"``: ``Rz @ Ry @ Rx``);
    ``angles`` ``(n, len(order))`` degrees."""
    out = np.broadcast_to(np.eye(3), (angles.shape[0], 3, 3)).copy()
    for k, ch in enumerate(order):
        out = _rot(_AXES[ch], angles[:, k]) @ out
    return out


def parse_asf(path: Path, display: str) -> Skeleton:  # noqa: C901 - one keyword grammar, one pass
    """Read an ASF skeleton; raise a one-line CaptureError naming ``display`` if malformed."""
    size = file_size(path, display)
    if size > MAX_ASF_BYTES:
        raise fail(display, f"ASF skeleton of {size} bytes is too large to be one")
    lines = read_lines(path, display)
    section = ""
    bones: list[Bone] = []
    current: dict[str, list[str]] | None = None
    root: dict[str, list[str]] = {}
    length_unit = 1.0
    hierarchy: list[list[str]] = []
    reading_limits = False
    for raw in lines:
        text = raw.split("#", 1)[0].strip()
        if not text:
            continue
        if text.startswith(":"):
            section = text.split()[0][1:].lower()
            continue
        words = text.split()
        key = words[0].lower()
        if section == "units" and key == "length" and len(words) > 1:
            length_unit = float(words[1])
        elif section == "root":
            root[key] = words[1:]
        elif section == "bonedata":
            if key == "begin":
                current = {}
                reading_limits = False
            elif key == "end":
                if current is None:
                    raise fail(display, "malformed ASF: 'end' without 'begin'")
                bones.append(_bone(current, display))
                current = None
            elif current is not None:
                if key == "limits" or (reading_limits and key.startswith("(")):
                    reading_limits = True
                    continue
                reading_limits = False
                current[key] = words[1:]
        elif section == "hierarchy" and key not in ("begin", "end"):
            hierarchy.append(words)
    if not bones:
        raise fail(display, "is not an ASF skeleton (no :bonedata bones)")
    index = {b.name: i for i, b in enumerate(bones)}
    for words in hierarchy:
        parent = words[0]
        for child in words[1:]:
            if child not in index:
                raise fail(display, f"malformed ASF: hierarchy names unknown bone {child!r}")
            bones[index[child]].parent = -1 if parent.lower() == "root" else index[parent]
    try:
        order = [w.lower() for w in root.get("order", ["TX", "TY", "TZ", "RX", "RY", "RZ"])]
        root_axis = root.get("axis", ["XYZ"])[0].lower()
        position = np.array([float(v) for v in root.get("position", ["0", "0", "0"])[:3]])
        orientation = np.array([float(v) for v in root.get("orientation", ["0", "0", "0"])[:3]])
    except ValueError:
        raise fail(display, "malformed ASF :root section") from None
    if not math.isfinite(length_unit) or length_unit <= 0:
        raise fail(display, f"ASF ':units length {length_unit}' is not positive")
    return Skeleton(bones, order, root_axis, position, orientation, length_unit)


def _bone(fields: dict[str, list[str]], display: str) -> Bone:
    try:
        name = fields["name"][0]
        direction = np.array([float(v) for v in fields["direction"][:3]])
        length = float(fields["length"][0])
        axis_words = fields.get("axis", ["0", "0", "0", "XYZ"])
        axis = np.array([float(v) for v in axis_words[:3]])
        axis_order = axis_words[3].lower() if len(axis_words) > 3 else "xyz"
    except (KeyError, IndexError, ValueError):
        raise fail(display, f"malformed ASF bone {fields.get('name', ['?'])[0]!r}") from None
    dof = [d.lower() for d in fields.get("dof", [])]
    return Bone(name, direction, length, axis, axis_order, dof)


def find_skeleton(amc: Path) -> Path | None:
    """The ``.asf`` for a motion file (module docstring for the order), or None."""
    folder = amc.parent
    try:
        skeletons = sorted(p for p in folder.iterdir() if p.suffix.lower() == ".asf")
    except OSError:
        return None
    by_stem = {p.stem.lower(): p for p in skeletons}
    stem = amc.stem.lower()
    if stem in by_stem:
        return by_stem[stem]
    if "_" in stem and stem.rsplit("_", 1)[0] in by_stem:
        return by_stem[stem.rsplit("_", 1)[0]]
    prefixes = [s for s in by_stem if stem.startswith(s)]
    if prefixes:
        return by_stem[max(prefixes, key=len)]
    return skeletons[0] if len(skeletons) == 1 else None


def _frames(lines: list[str], display: str, max_frames: int) -> list[dict[str, list[float]]]:
    frames: list[dict[str, list[float]]] = []
    current: dict[str, list[float]] | None = None
    for number, raw in enumerate(lines, start=1):
        text = raw.strip()
        if not text or text.startswith(("#", ":")):
            continue
        if text.isdigit():
            current = {}
            frames.append(current)
            if len(frames) > max_frames:
                check_frame_count(display, len(frames), max_frames)
            continue
        if current is None:
            raise fail(display, f"line {number}: AMC data before the first frame number")
        words = text.split()
        try:
            current[words[0]] = [float(v) for v in words[1:]]
        except ValueError:
            raise fail(display, f"line {number}: AMC value is not a number") from None
    return frames


def read_amc(  # noqa: C901, PLR0915 - checks, then frames, then FK: one reader
    path: Path,
    *,
    display: str,
    units: str | None = None,
    rate: float | None = None,
    max_frames: int = MAX_FRAMES,
) -> Capture:
    """Read an AMC motion with the ASF skeleton beside it (module docstring).

    Returns:
        A Capture with ``positions`` ``(n_frames, 1 + n_bones + n_leaves, 3)`` metres and
        ``parents`` set.
    """
    file_size(path, display)
    asf = find_skeleton(path)
    if asf is None:
        raise fail(
            display,
            f"no ASF skeleton beside it (looked for {path.stem}.asf, "
            f"{path.stem.rsplit('_', 1)[0]}.asf, or a single .asf in the folder)",
        )
    skeleton = parse_asf(asf, str(path.parent / asf.name))
    lines = read_lines(path, display)
    frames = _frames(lines, display, max_frames)
    if not frames:
        raise fail(display, "AMC file has no frames")
    n = len(frames)
    bones = skeleton.bones
    notes = [f"skeleton {asf.name}"]

    def values(name: str, count: int) -> NDArray[np.float64]:
        out = np.zeros((n, count))
        missing = 0
        for i, frame in enumerate(frames):
            row = frame.get(name)
            if row is None:
                missing += 1
                continue
            if len(row) < count:
                raise fail(display, f"frame {i + 1}: {name!r} has {len(row)} of {count} values")
            out[i] = row[:count]
        if missing and missing < n:
            notes.append(f"{name} missing in {missing} frames (taken as 0)")
        return out

    root_values = values("root", len(skeleton.root_order))
    translation = np.tile(skeleton.root_position, (n, 1))
    root_angles = np.zeros((n, 3))
    rot_order = ""
    for k, ch in enumerate(skeleton.root_order):
        if ch.startswith("t"):
            translation[:, _AXES[ch[1]]] = root_values[:, k]
        elif ch.startswith("r"):
            root_angles[:, len(rot_order)] = root_values[:, k]
            rot_order += ch[1]
    c_root = _euler(skeleton.root_axis, skeleton.root_orientation[None, :])[0]
    m_root = _euler(rot_order or "xyz", root_angles[:, : max(1, len(rot_order))])
    world = {-1: c_root @ m_root @ c_root.T}
    start = {-1: translation}
    end: dict[int, NDArray[np.float64]] = {}
    for b, bone in enumerate(bones):  # ASF lists parents before children
        if bone.parent not in world:
            raise fail(display, f"ASF bone {bone.name!r} comes before its parent")
        c = _euler(bone.axis_order, bone.axis[None, :])[0]
        rot_dof = [d for d in bone.dof if d.startswith("r")]
        raw = values(bone.name, len(bone.dof)) if bone.dof else np.zeros((n, 0))
        angles = np.stack([raw[:, bone.dof.index(d)] for d in rot_dof], axis=1) if rot_dof else None
        local = (
            c @ _euler("".join(d[1] for d in rot_dof), angles) @ c.T
            if angles is not None
            else np.broadcast_to(c @ c.T, (n, 3, 3))
        )
        world[b] = world[bone.parent] @ local
        start[b] = end[bone.parent] if bone.parent >= 0 else translation
        end[b] = start[b] + world[b] @ (bone.direction * bone.length)
    labels = ["root"] + [b.name for b in bones]
    parents = [-1] + [0 if b.parent < 0 else b.parent + 1 for b in bones]
    points = [translation] + [start[b] for b in range(len(bones))]
    has_child = {b.parent for b in bones}
    for b, bone in enumerate(bones):
        if b not in has_child:
            labels.append(f"{bone.name}_End")
            parents.append(b + 1)
            points.append(end[b])
    raw_positions = np.stack(points, axis=1)
    if units is not None:
        unit = checked_unit(display, units)
        scale = UNIT_SCALE[unit]
    else:
        scale = 0.0254 / skeleton.length_unit
        unit = "cmu" if abs(skeleton.length_unit - 0.45) < 1e-9 else "in"
        if unit == "in" and skeleton.length_unit != 1.0:
            notes.append(
                f"ASF ':units length {skeleton.length_unit:g}': 1/{skeleton.length_unit:g} in"
            )
    if rate is None:
        frame_rate = AMC_RATE
        notes.append(f"an AMC states no frame rate: {AMC_RATE:g} Hz assumed (CMU's); pass rate=")
    else:
        frame_rate = check_rate(display, rate)
    return build_capture(
        path=path,
        fmt="asf",
        rate=frame_rate,
        labels=tuple(labels),
        raw=raw_positions,
        gaps=np.zeros(raw_positions.shape[:2], dtype=bool),
        scale=scale,
        units=unit,
        notes=notes,
        parents=parents,
    )


register(FunctionReader("asf", (".amc",), read_amc))
