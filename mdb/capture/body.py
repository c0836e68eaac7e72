"""The body frame: an end-effector relative to its shoulder, in the torso's axes.

The axes, frame by frame: **z** up (the capture's vertical, found from the data by
:func:`find_up`); **y** from the right shoulder to the left one, made horizontal; **x** = y x z,
forward. The origin is the same-side shoulder: the right wrist is expressed relative to the
right shoulder, the left wrist to the left one, both in the same torso axes. These are the axes
of the simulated humanoid (``mdb/smm/humanoid.xml``: x forward, y left, z up), so a body-frame
path plays on the arm as it is, at the arm-length ratio.

A shoulder missing for some frames, while the other shoulder, the neck and the chest are all
there, is carried across the gap with them as one rigid body (:func:`rigid_fill`, as a
lab's "rigid body fill", with the shoulder's offset from those three interpolated across
the gap): the frame then exists in those frames, and the track is not cut there. Its note
says how many frames were filled so. On the tennis serve with its right shoulder knocked out
in 145 frames (gaps up to 0.84 s; the corpus' ``kinematics_tennis_serve_nan.c3d`` against
the complete file), the filled shoulder is off by 8.9 mm median, 46 mm at worst: the
acromion marker moves 10-16 cm against the thorax in a serve.

What the frame removes: where the person stands in the room and which way they face (a walk's
heading changes do not leak into the path); what it keeps: the arm's motion about its shoulder,
including what the torso's own lean adds (the axes follow the shoulders' line, not the spine).

The vertical is the room axis along which the torso points: the mean, over the frames, of the
vector from the pelvis (else the chest) to the shoulders' midpoint (else the neck, else the
head); its largest component, with its sign, is up, when the torso is upright enough (that
component at least :data:`UPRIGHT` of the vector's length). A capture with no torso points
takes its format's convention (:func:`mdb.capture.vertical.vertical_axis`), and says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from mdb.capture.base import Capture
from mdb.capture.landmarks import Landmark, Landmarks
from mdb.capture.pchip import pchip
from mdb.capture.vertical import vertical_axis
from mdb.targets import AXES

#: The vertical's share of the mean torso vector below which the torso is not taken as upright.
UPRIGHT = 0.7
#: Shoulders closer than this horizontally (metres) give no heading: the frame is missing there.
MIN_SHOULDER_SPAN = 0.05
#: The share of frames that must have a frame for a capture to be played in the body frame.
MIN_COVERAGE = 0.5

_LETTERS = "xyz"


@dataclass(frozen=True)
class Up:
    """The capture's vertical: the room ``axis`` (0, 1, 2) that points up, its ``sign``, and
    how it was found."""

    axis: int
    sign: float
    how: str

    @property
    def letter(self) -> str:
        """``"x"``, ``"y"`` or ``"z"``."""
        return _LETTERS[self.axis]

    @property
    def vector(self) -> NDArray[np.float64]:
        """``(3,)`` the unit vector up, room coordinates."""
        v = np.zeros(3)
        v[self.axis] = self.sign
        return v

    @property
    def text(self) -> str:
        """``"+z"``, ``"-y"``..."""
        return ("+" if self.sign > 0 else "-") + self.letter

    @classmethod
    def parse(cls, text: str) -> Up:
        """The vertical as a track stores it (:attr:`text`: ``"+z"``, ``"-y"``...)."""
        return cls(AXES[text[-1]], -1.0 if text[0] == "-" else 1.0, text)


def _mean_point(capture: Capture, mark: Landmark) -> NDArray[np.float64] | None:
    """``(n, 3)`` positions of a landmark (NaN where missing), or None when not found."""
    if not mark:
        return None
    return np.asarray(capture.positions[:, list(mark.indices), :].mean(axis=1), dtype=np.float64)


def rigid_fill(
    point: NDArray[np.float64], refs: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Fill a point's missing frames by carrying it with three reference points.

    The references ``a, b, c`` make a frame at each time (origin their centroid, axes from
    ``a - b`` and ``c - b`` by Gram-Schmidt). Where the point and all references are present,
    the point's coordinates in that frame are known; across a gap (the point missing, the
    references present) they are interpolated by PCHIP through the known ones, and held at
    the nearest known value before the first and after the last, and the point is put back in
    the room. A rigid body moving any way is recovered exactly; a point that also moves
    against the references (a shoulder against the thorax) follows their trend across the gap.

    Args:
        point: ``(n, 3)`` positions, NaN where missing.
        refs: ``(n, 3, 3)`` the three references per frame, NaN where missing.

    Returns:
        The filled copy ``(n, 3)`` and which frames were filled ``(n,)``.
    """
    out = np.array(point, dtype=np.float64)
    filled = np.zeros(len(out), dtype=bool)
    have = np.isfinite(out).all(axis=1)
    if have.all():  # no gap to fill (the usual shoulder): the references are not needed
        return out, filled
    origin, axes = _triad(np.asarray(refs, dtype=np.float64))
    ref_ok = np.isfinite(axes).all(axis=(1, 2))
    known, todo = np.flatnonzero(have & ref_ok), np.flatnonzero(~have & ref_ok)
    if len(known) == 0 or len(todo) == 0:
        return out, filled
    local = np.einsum("nji,nj->ni", axes[known], out[known] - origin[known])
    if len(known) == 1:
        at = np.repeat(local, len(todo), axis=0)
    else:
        at = pchip(known.astype(np.float64), local, np.clip(todo, known[0], known[-1]))
    out[todo] = origin[todo] + np.einsum("nij,nj->ni", axes[todo], at)
    filled[todo] = True
    return out, filled


def _triad(refs: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Origin ``(n, 3)`` and axes ``(n, 3, 3)`` (columns) of three points per frame; NaN where
    they are missing or too close to a line."""
    a, b, c = refs[:, 0], refs[:, 1], refs[:, 2]
    u = a - b
    nu = np.linalg.norm(u, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        e1 = u / nu[:, None]
        v = c - b
        v = v - np.sum(v * e1, axis=1)[:, None] * e1
        nv = np.linalg.norm(v, axis=1)
        e2 = v / nv[:, None]
    axes = np.stack([e1, e2, np.cross(e1, e2)], axis=2)
    flat = ~(nv > _FLAT * nu) | ~(nu > 0)
    axes[flat] = np.nan
    return refs.mean(axis=1), axes


#: Three references whose third lies closer than this share of the first two's distance to
#: their line give no frame.
_FLAT = 0.05


def _filled_shoulders(
    capture: Capture, marks: Landmarks, right: NDArray[np.float64], left: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], str]:
    """The shoulders with their gaps rigid-filled from the other shoulder, the neck and the
    chest (:func:`rigid_fill`), and a note of what was filled (``""``: nothing)."""
    neck, chest = _mean_point(capture, marks.neck), _mean_point(capture, marks.chest)
    if neck is None or chest is None or set(marks.neck.indices) & set(marks.chest.indices):
        return right, left, ""
    by_side = {"R": marks.shoulder, "L": marks.other_shoulder}
    if marks.side != "R":
        by_side = {"R": marks.other_shoulder, "L": marks.shoulder}
    right_f, fr = rigid_fill(right, np.stack([left, neck, chest], axis=1))
    left_f, fl = rigid_fill(left, np.stack([right, neck, chest], axis=1))
    notes = [
        f"{by_side[s].name} filled in {int(f.sum())} frames as a rigid body with "
        f"{by_side['L' if s == 'R' else 'R'].name}, {marks.neck.name}, {marks.chest.name}"
        for s, f in (("R", fr), ("L", fl))
        if f.any()
    ]
    return right_f, left_f, "; ".join(notes)


def find_up(capture: Capture, marks: Landmarks) -> Up:
    """The capture's vertical (see the module docstring)."""
    low = _mean_point(capture, marks.pelvis)
    low_name = "pelvis"
    if low is None:
        low, low_name = _mean_point(capture, marks.chest), "chest"
    high, high_name = None, ""
    right, left = _mean_point(capture, marks.shoulder), _mean_point(capture, marks.other_shoulder)
    if right is not None and left is not None:
        high, high_name = 0.5 * (right + left), "shoulders"
    for mark, name in ((marks.neck, "neck"), (marks.head, "head")):
        if high is None:
            high, high_name = _mean_point(capture, mark), name
    if low is not None and high is not None:
        d = high - low
        ok = np.isfinite(d).all(axis=1)
        if ok.any():
            mean = d[ok].mean(axis=0)
            length = float(np.linalg.norm(mean))
            axis = int(np.argmax(np.abs(mean)))
            if length > 0 and abs(mean[axis]) >= UPRIGHT * length:
                sign = 1.0 if mean[axis] > 0 else -1.0
                text = ("+" if sign > 0 else "-") + _LETTERS[axis]
                return Up(axis, sign, f"{text}: {low_name} to {high_name}")
    letter = vertical_axis(capture)
    return Up(AXES[letter], 1.0, f"+{letter}: the {capture.format} convention (no torso points)")


@dataclass(frozen=True, eq=False)
class BodyFrame:
    """The torso's axes at every frame of a capture.

    Attributes:
        up: the capture's vertical.
        right: ``(n, 3)`` the right shoulder, room coordinates, metres (NaN where missing).
        left: ``(n, 3)`` the left shoulder, likewise.
        how: what the frame was made from, e.g. ``"shoulders RSHO / LSHO, up +z: pelvis to
            shoulders"``.
    """

    up: Up
    right: NDArray[np.float64]
    left: NDArray[np.float64]
    how: str

    def axes(self) -> NDArray[np.float64]:
        """``(n, 3, 3)``: per frame the rows x (forward), y (left), z (up) as room unit
        vectors; NaN where a shoulder is missing or the shoulders are too close horizontally.
        Read-only: computed once per frame object (each track's points are turned by it)."""
        return self._axes

    @cached_property
    def _axes(self) -> NDArray[np.float64]:
        z = self.up.vector
        s = self.left - self.right
        y = s - np.outer(s @ z, z)
        norm = np.linalg.norm(y, axis=1)
        bad = ~(norm >= MIN_SHOULDER_SPAN)  # NaN compares False: missing frames are bad
        y = y / np.where(bad, 1.0, norm)[:, None]
        x = np.cross(y, z)
        out = np.stack([x, y, np.broadcast_to(z, x.shape)], axis=1)
        out[bad] = np.nan
        out.flags.writeable = False
        return out

    def shoulder(self, side: str) -> NDArray[np.float64]:
        """``(n, 3)`` the shoulder of ``side`` (``"R"`` or ``"L"``), room coordinates."""
        return self.right if side == "R" else self.left

    def to_body(self, points: NDArray[np.float64], side: str) -> NDArray[np.float64]:
        """Room points ``(n, 3)`` (one per frame) relative to the shoulder of ``side``, in the
        torso's axes: ``(n, 3)`` metres, NaN where the frame or the point is missing."""
        rel = points - self.shoulder(side)
        return np.asarray(np.einsum("nij,nj->ni", self.axes(), rel))

    def coverage(self) -> float:
        """The share of frames that have a frame."""
        return float(np.mean(np.isfinite(self.axes()[:, 0, 0])))


def body_frame(capture: Capture, marks: Landmarks) -> BodyFrame | str:
    """The body frame of a capture, from the landmarks of either side; or why there is none
    (a one-line reason, for the note of a track kept in the room's frame)."""
    own, other = _mean_point(capture, marks.shoulder), _mean_point(capture, marks.other_shoulder)
    if own is None or other is None:
        missing = [
            w for w, m in ((marks.side, marks.shoulder), ("other", marks.other_shoulder)) if not m
        ]
        which = " and ".join(
            "the " + ("right" if w == "R" else "left" if w == "L" else "other") for w in missing
        )
        return f"no body frame: {which} shoulder not found"
    right, left = (own, other) if marks.side == "R" else (other, own)
    up = find_up(capture, marks)
    names = (marks.shoulder.name, marks.other_shoulder.name)
    if marks.side != "R":
        names = names[::-1]
    right, left, fill = _filled_shoulders(capture, marks, right, left)
    how = f"shoulders {names[0]} / {names[1]}, up {up.how}" + (f"; {fill}" if fill else "")
    frame = BodyFrame(up, right, left, how)
    covered = frame.coverage()
    if covered < MIN_COVERAGE:
        return (
            f"no body frame: the shoulders ({names[0]}, {names[1]}) are present in only "
            f"{100 * covered:.0f} % of the frames"
        )
    return frame


def other_shoulder_in_body(
    kept: dict[str, NDArray[np.float64]], side: str, up: str
) -> NDArray[np.float64] | None:
    """The other shoulder ``(n, 3)`` metres relative to the shoulder of ``side``, in the
    torso's axes, from what a body-frame track keeps beside it (``Store.track_points``: the
    room's ``shoulder`` and ``other_shoulder``) and its vertical ``up`` (``"+z"``...); None
    when they are not kept."""
    if "shoulder" not in kept or "other_shoulder" not in kept or not up:
        return None
    own, far = kept["shoulder"], kept["other_shoulder"]
    right, left = (own, far) if side == "R" else (far, own)
    return BodyFrame(Up.parse(up), right, left, "").to_body(far, side)
