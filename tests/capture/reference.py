"""Independent readings of capture files, for the differential tests and
``scripts/diff_readers.py``: C3D by ezc3d and by the ``c3d`` package, BVH by a plain forward
kinematics on scipy rotations, TRC and CSV by ``np.genfromtxt``.

None of this uses mdb's readers: each function reads the file its own way and returns the
points in metres, so that :func:`compare` can say where mdb and the reference disagree.
"""

from __future__ import annotations

import contextlib
import io
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mdb.capture.base import Capture

METRES = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "in": 0.0254, "cmu": 0.0254 / 0.45}
MODEL_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS")


@dataclass
class Reference:
    """Points as an independent reader gives them.

    Attributes:
        reader: who read it ("ezc3d", "c3d", "scipy-fk", "genfromtxt").
        labels: point labels, stripped.
        positions: ``(n_frames, n_points, 3)`` float64 in metres, NaN where invalid.
        rate: Hz.
        units: the unit string the file declares (C3D) or "" .
        model: labels the file lists as model outputs (C3D ``POINT:ANGLES``...).
    """

    reader: str
    labels: list[str]
    positions: NDArray[np.float64]
    rate: float
    units: str = ""
    model: set[str] = field(default_factory=set)


def _unit(text: str) -> float:
    t = text.strip().lower()
    for key in ("mm", "cm", "m"):
        if t.startswith(key):
            return METRES[key]
    return 1e-3


def ezc3d_reference(path: Path) -> Reference:
    """Read a C3D with ezc3d (NaN where ezc3d gives NaN or the residual is negative)."""
    import ezc3d

    c = ezc3d.c3d(str(path))
    point = c["parameters"]["POINT"]
    labels = [str(x).strip() for x in point["LABELS"]["value"]]
    if "LABELS2" in point:
        labels += [str(x).strip() for x in point["LABELS2"]["value"]]
    pts = np.asarray(c["data"]["points"], dtype=np.float64)[:3].transpose(2, 1, 0)
    res = c["data"]["meta_points"].get("residuals")
    if res is not None and np.asarray(res).shape[1:] == pts.shape[1::-1]:
        pts[np.asarray(res)[0].T < 0] = np.nan
    declared = point.get("UNITS", {}).get("value") or ["mm"]
    units = str(declared[0])
    model = set()
    for group in MODEL_GROUPS:
        if group in point:
            model |= {str(x).strip() for x in point[group]["value"]}
    rate = float(point["RATE"]["value"][0]) if "RATE" in point else 0.0
    return Reference("ezc3d", labels[: pts.shape[1]], pts * _unit(units), rate, units, model)


def c3d_reference(path: Path) -> Reference:
    """Read a C3D with the ``c3d`` package (NaN where the residual is negative)."""
    import c3d

    with path.open("rb") as fh, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reader = c3d.Reader(fh)
        labels = [str(x).strip() for x in reader.point_labels]
        frames = [p[:, :4].copy() for _, p, _ in reader.read_frames(copy=False)]
        units = reader.get("POINT:UNITS")
        unit_text = units.string_value if units is not None else "mm"
        model = set()
        for group in MODEL_GROUPS:
            param = reader.get(f"POINT:{group}")
            if param is not None:
                with contextlib.suppress(AttributeError, TypeError, ValueError):
                    model |= {str(x).strip() for x in param.string_array}
        rate = float(reader.point_rate)
    data = np.array(frames, dtype=np.float64).reshape(len(frames), -1, 4)
    pts = data[..., :3].copy()
    pts[data[..., 3] < 0] = np.nan
    labels = labels[: pts.shape[1]]
    return Reference("c3d", labels, pts * _unit(unit_text or "mm"), rate, unit_text, model)


def _rot(axis: str, degrees: NDArray[np.float64]) -> NDArray[np.float64]:
    from scipy.spatial.transform import Rotation

    rotation = Rotation.from_euler(axis, degrees[:, None], degrees=True)
    matrices: NDArray[np.float64] = rotation.as_matrix()
    return matrices


def bvh_reference(path: Path, scale: float) -> Reference:
    """Joint positions of a BVH by a plain, per-joint forward kinematics (scipy rotations).

    The hierarchy is read with a regular expression per line; each joint's local rotation is
    the product of its rotation channels in the order listed (intrinsic, ``R = R1 R2 R3``),
    its translation the position channels where it has them, else the OFFSET.
    """
    text = path.read_text(errors="replace")
    head, motion = re.split(r"^\s*MOTION\s*$", text, maxsplit=1, flags=re.M)
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[list[str]] = []
    stack: list[int] = []
    pending = ""
    for line in head.splitlines()[1:]:
        words = line.split()
        if not words:
            continue
        key = words[0].upper()
        if key in ("ROOT", "JOINT"):
            pending = " ".join(words[1:])
        elif key == "END":
            pending = names[stack[-1]] + "_End"
        elif key == "{":
            names.append(pending)
            parents.append(stack[-1] if stack else -1)
            offsets.append([0.0, 0.0, 0.0])
            channels.append([])
            stack.append(len(names) - 1)
        elif key == "}":
            stack.pop()
        elif key == "OFFSET":
            offsets[stack[-1]] = [float(v) for v in words[1:4]]
        elif key == "CHANNELS":
            channels[stack[-1]] = [w.lower() for w in words[2 : 2 + int(words[1])]]
    lines = motion.strip().splitlines()
    frame_time = float(lines[1].split(":")[1])
    data = np.genfromtxt(io.StringIO("\n".join(lines[2:])), dtype=np.float64)
    data = data.reshape(-1, sum(len(c) for c in channels))
    n = data.shape[0]
    world_rot: list[NDArray[np.float64]] = []
    world_pos = np.zeros((n, len(names), 3))
    column = 0
    for k in range(len(names)):
        rot = np.broadcast_to(np.eye(3), (n, 3, 3))
        trans = np.tile(np.asarray(offsets[k]), (n, 1))
        for ch in channels[k]:
            values = data[:, column]
            column += 1
            if ch.endswith("rotation"):
                rot = rot @ _rot(ch[0], values)
            else:
                trans[:, "xyz".index(ch[0])] = values
        parent = parents[k]
        if parent < 0:
            world_rot.append(rot)
            world_pos[:, k] = trans
        else:
            world_pos[:, k] = world_pos[:, parent] + np.einsum(
                "nij,nj->ni", world_rot[parent], trans
            )
            world_rot.append(world_rot[parent] @ rot)
    return Reference("scipy-fk", names, world_pos * scale, 1.0 / frame_time)


def trc_reference(path: Path, scale: float) -> Reference:
    """A TRC by ``np.genfromtxt`` of the rows after the 5 header lines (tab or comma)."""
    lines = path.read_text(errors="replace").splitlines()
    delim = "," if "\t" not in lines[1] and "," in lines[1] else "\t"
    names = [x.strip() for x in lines[3].split(delim)[2:] if x.strip()]
    rows = [ln for ln in lines[5:] if ln.strip(" \t\r" + delim)]
    width = 2 + 3 * len(names)
    table = np.genfromtxt(
        io.StringIO("\n".join(rows)),
        delimiter=delim,
        usecols=range(width),
        dtype=np.float64,
        invalid_raise=False,
        filling_values=np.nan,
        ndmin=2,
    )
    pts = table[:, 2:width].reshape(len(rows), len(names), 3)
    pts[(pts == 0.0).all(axis=2)] = np.nan
    rate = float(lines[2].split(delim)[0])
    return Reference("genfromtxt", names, pts * scale, rate)


def csv_reference(path: Path, scale: float) -> Reference:
    """A CSV by ``np.genfromtxt`` with its header row, ``<label>_x`` (or ``.X``, `` X``,
    ``[0]``) columns."""
    table = np.genfromtxt(path, delimiter=",", names=None, dtype=np.float64, skip_header=1)
    header = [h.strip() for h in path.read_text().splitlines()[0].split(",")]
    labels: list[str] = []
    cols: list[list[int]] = []
    for i, name in enumerate(header):
        m = re.match(r"^(.+?)(?:[_.\s]([xX])|\[0\])$", name)
        if m:
            label = m.group(1)
            labels.append(label)
            cols.append([i, i + 1, i + 2])
    pts = np.stack([table[:, c] for c in cols], axis=1)
    time_col = next(i for i, h in enumerate(header) if h.lower() in ("time", "t", "time_s"))
    step = float(np.median(np.diff(table[:, time_col])))
    return Reference("genfromtxt", labels, pts * scale, 1.0 / step)


@dataclass
class Comparison:
    """How mdb's Capture and a Reference differ.

    Attributes:
        shared: labels read by both.
        only_reference: labels the reference has and mdb dropped.
        only_mdb: labels mdb has and the reference lacks.
        max_error_m: largest position difference on points both give (metres).
        extra_gaps: points mdb calls gaps where the reference gives a position.
        missing_gaps: points the reference calls invalid where mdb gives a position.
        zero_gaps: of ``extra_gaps``, those at exactly (0, 0, 0) in the reference.
        frames: ``(mdb, reference)`` frame counts.
    """

    shared: int
    only_reference: list[str]
    only_mdb: list[str]
    max_error_m: float
    extra_gaps: int
    missing_gaps: int
    zero_gaps: int
    frames: tuple[int, int]


def _base(label: str) -> str:
    return label.split("#")[0]


def compare(capture: Capture, ref: Reference) -> Comparison:
    """Match points by label (mdb's ``#2`` suffixes by order) and compare positions."""
    seen: dict[str, int] = {}
    ref_index: dict[str, int] = {}
    for i, lab in enumerate(ref.labels):
        seen[lab] = seen.get(lab, 0) + 1
        key = lab if seen[lab] == 1 else f"{lab}#{seen[lab]}"
        ref_index[key] = i
    mine = {lab: i for i, lab in enumerate(capture.labels)}
    # mdb names an empty label P<i>: match those by position
    for i, lab in enumerate(ref.labels):
        if not lab and f"P{i + 1}" in mine:
            ref_index[f"P{i + 1}"] = i
    shared = [lab for lab in capture.labels if lab in ref_index]
    only_ref = [lab for lab in ref_index if lab not in mine and lab]
    only_mdb = [lab for lab in capture.labels if lab not in ref_index]
    n = min(capture.n_frames, ref.positions.shape[0])
    if not shared or n == 0:
        return Comparison(0, only_ref, only_mdb, 0.0, 0, 0, 0, (capture.n_frames, n))
    a = capture.positions[:n, [mine[lab] for lab in shared]]
    b = ref.positions[:n, [ref_index[lab] for lab in shared]]
    a_gap = ~np.isfinite(a).all(axis=2)
    b_gap = ~np.isfinite(b).all(axis=2)
    both = ~a_gap & ~b_gap
    err = float(np.abs(a[both] - b[both]).max()) if both.any() else 0.0
    extra = a_gap & ~b_gap
    zero = extra & (b == 0.0).all(axis=2)
    return Comparison(
        shared=len(shared),
        only_reference=only_ref,
        only_mdb=only_mdb,
        max_error_m=err,
        extra_gaps=int(extra.sum()),
        missing_gaps=int((~a_gap & b_gap).sum()),
        zero_gaps=int(zero.sum()),
        frames=(capture.n_frames, int(ref.positions.shape[0])),
    )


def tolerance(ref: Reference) -> float:
    """Float32 rounding of the largest coordinate, in metres (C3D stores float32 at most)."""
    finite = ref.positions[np.isfinite(ref.positions)]
    peak = float(np.abs(finite).max()) if finite.size else 1.0
    return max(peak, 1e-6) * 2.0**-22


def classify(capture: Capture, ref: Reference) -> tuple[str, ...]:
    """The differences between mdb and a reference, as tags (empty: they agree).

    Tags: ``model outputs dropped`` (labels only the reference has, all listed in its
    ``POINT:ANGLES``... groups), ``0 0 0 read as gaps`` (mdb's gaps where the reference gives
    exactly the origin), ``labels differ``, ``frames differ``, ``gaps differ``,
    ``positions differ``.
    """
    cmp = compare(capture, ref)
    tags: list[str] = []
    if cmp.only_reference:
        if set(cmp.only_reference) <= ref.model:
            tags.append("model outputs dropped")
        else:
            tags.append("labels differ")
    if cmp.only_mdb:
        tags.append("labels differ")
    if cmp.frames[0] != cmp.frames[1]:
        tags.append("frames differ")
    if cmp.zero_gaps:
        tags.append("0 0 0 read as gaps")
    if cmp.extra_gaps > cmp.zero_gaps or cmp.missing_gaps:
        tags.append("gaps differ")
    if cmp.max_error_m > tolerance(ref):
        tags.append("positions differ")
    return tuple(dict.fromkeys(tags))
