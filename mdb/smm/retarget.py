"""Retargeting: a captured wrist path into the arm's space.

Two ways, reported as :attr:`Retargeting.kind`:

* ``"shoulder"``: with a shoulder (a marker, or the origin of a body-frame clip), the wrist
  relative to the shoulder, scaled by the arm-length ratio (:data:`REACH` of the model's
  straight-arm length over the subject's, taken as the longest shoulder-wrist distance in the
  capture), is placed at the model's shoulder.
* ``"centred"``: otherwise (stored clips hold the wrist only) the path's bounding-box centre
  goes to the centre of the arm's workspace ball and the path is scaled down, never up, to
  fit in the ball. Arms played together share the smallest scale.

Both first turn the capture's axes into the model's (x forward, y left, z up): ``up="z"``
keeps them, ``up="y"`` maps a y-up capture (BVH: x left, y up, z forward) to z-up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mdb.errors import InvalidInputError
from mdb.smm.model import Arm

#: The subject's longest shoulder-wrist distance maps to this share of the model's straight
#: arm. Not 1: the straight arm is singular, and near it the learned inverse's local fits
#: degrade; at 0.99 the CMU 131 walks played with bursts of 40-200 mm error, at 0.9 the elbow
#: keeps about 0.5 rad of flexion and they play at 5-16 mm (docs/smm.md).
REACH = 0.9

#: capture axes -> model axes, as a matrix applied to column vectors
AXES: dict[str, NDArray[np.float64]] = {
    "z": np.eye(3),
    "y": np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
}


@dataclass(frozen=True, eq=False)
class Retargeting:
    """``model = offset + scale * (rotation @ capture - origin)``.

    Attributes:
        kind: ``"shoulder"`` or ``"centred"``.
        scale: dimensionless.
        rotation: ``(3, 3)`` capture axes to model axes.
        origin: ``(3,)`` metres, the rotated capture point that maps to ``offset``.
        offset: ``(3,)`` metres, model frame.
    """

    kind: str
    scale: float
    rotation: NDArray[np.float64]
    origin: NDArray[np.float64]
    offset: NDArray[np.float64]

    def apply(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Map ``(n, 3)`` capture points (metres) into the model frame: ``(n, 3)``."""
        return self.offset + self.scale * (points @ self.rotation.T - self.origin)


def _axes(up: str) -> NDArray[np.float64]:
    if up not in AXES:
        raise InvalidInputError(f"up must be one of {', '.join(AXES)}, not {up!r}")
    return AXES[up]


def centred(
    paths: Sequence[NDArray[np.float64]], arms: Sequence[Arm], *, up: str = "z"
) -> list[Retargeting]:
    """Centre each path ``(n_i, 3)`` metres in its arm's workspace, scaled to fit (one scale)."""
    rot = _axes(up)
    origins, scale = [], 1.0
    for path, arm in zip(paths, arms, strict=True):
        p = path @ rot.T
        origin = 0.5 * (p.min(axis=0) + p.max(axis=0))
        extent = float(np.max(np.linalg.norm(p - origin, axis=1)))
        if extent > arm.radius:
            scale = min(scale, arm.radius / extent)
        origins.append(origin)
    return [
        Retargeting("centred", scale, rot, origin, arm.centre.copy())
        for origin, arm in zip(origins, arms, strict=True)
    ]


def from_shoulder(
    wrist: NDArray[np.float64], shoulder: NDArray[np.float64], arm: Arm, *, up: str = "z"
) -> Retargeting:
    """The shoulder-relative retargeting of a wrist track ``(n, 3)`` with its shoulder ``(n, 3)``.

    The map applies to the wrist *relative to the shoulder*, ``wrist - shoulder`` frame by
    frame (its origin is zero), so a moving shoulder is followed.
    """
    if wrist.shape != shoulder.shape:
        raise InvalidInputError(
            f"wrist and shoulder tracks differ in shape: {wrist.shape} and {shoulder.shape}"
        )
    reach = float(np.max(np.linalg.norm(wrist - shoulder, axis=1)))
    if not reach > 0.0:
        raise InvalidInputError("the shoulder marker coincides with the wrist")
    rot = _axes(up)
    scale = arm.length * REACH / reach
    return Retargeting("shoulder", scale, rot, np.zeros(3), arm.shoulder.copy())
