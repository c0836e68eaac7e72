"""What an arm can reach: a shell around its shoulder, and the nearest reachable point.

The wrist of a shoulder-elbow arm lies between two spheres about the shoulder: the outer one
(the arm straight, ``Arm.length``) and the inner one (the elbow at its flexion limit). The
straight arm is singular (no joint moves the wrist along the arm), so the shell's outer
radius is kept :data:`OUTER_MARGIN` (a fraction of the arm's length) inside it: for the
humanoid 5.7 mm, which keeps the elbow bent by at least 0.28 rad, where the damped inverse
still moves the wrist radially. A desired path is projected onto the shell point by point
(radially: the nearest point of the shell), and the arm tracks the projection; the distance
from a desired point to its projection is what the arm cannot reach. The learned inverse
(``knn``) babbles over the whole joint ranges, so its region is the same shell. Directions the
shoulder's joint limits exclude are not part of the shell: there the kinematic loop's
joint-limit clipping stops the arm at the closest posture it finds
(:mod:`mdb.smm.controllers`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mdb.smm.model import Arm

if TYPE_CHECKING:
    import mujoco

#: The shell's outer radius is this fraction of the arm's length inside the straight arm.
OUTER_MARGIN = 0.01
#: The shell's inner radius is this far (metres) outside the fully flexed elbow's.
INNER_MARGIN = 0.005
#: Seeded random postures the radii are measured on.
POSTURES = 2000


def _clamp(
    points: NDArray[np.float64], centre: NDArray[np.float64], inner: float, outer: float
) -> NDArray[np.float64]:
    """``points`` ``(n, 3)`` moved radially into the shell ``inner <= |p - centre| <= outer``."""
    rel = points - centre
    r = np.linalg.norm(rel, axis=-1, keepdims=True)
    clamped = np.clip(r, inner, outer)
    scale = np.where(r > 0, clamped / np.where(r > 0, r, 1.0), 1.0)
    return np.asarray(centre + rel * scale, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class Reach:
    """The shell ``inner <= |x - centre| <= outer`` (metres) the wrist reaches.

    Attributes:
        centre: ``(3,)`` the shoulder, metres (world frame).
        inner, outer: radii, metres.
    """

    centre: NDArray[np.float64]
    inner: float
    outer: float

    def project(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """The nearest reachable point of each of ``points`` ``(n, 3)`` metres: ``(n, 3)``
        (reachable points are returned unchanged)."""
        return _clamp(points, self.centre, self.inner, self.outer)

    def outside(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(n,)`` metres: how far each of ``points`` ``(n, 3)`` lies beyond reach."""
        return np.asarray(np.linalg.norm(points - self.project(points), axis=-1), dtype=np.float64)


def arm_reach(model: mujoco.MjModel, arm: Arm) -> Reach:
    """The reach of ``arm``: the shell between the extreme shoulder-wrist distances over
    seeded random postures of its position joints (and the straight arm), less the margins.

    For the humanoid (a ball shoulder, so the distance depends on the elbow only) the radii are
    0.182 m and 0.570 m before the margins."""
    import mujoco

    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    pos = arm.position
    q = arm.rest.copy()
    lo, hi = arm.lower[pos], arm.upper[pos]
    distances = []
    for u in rng.random((POSTURES, pos.size)):
        q[pos] = lo + u * (hi - lo)
        data.qpos[arm.qpos] = q
        mujoco.mj_kinematics(model, data)
        distances.append(float(np.linalg.norm(data.site_xpos[arm.site] - arm.shoulder)))
    far = max(arm.length, max(distances))
    near = min(distances)
    return Reach(arm.shoulder.copy(), near + INNER_MARGIN, far * (1.0 - OUTER_MARGIN))
