"""Kinematic controllers: from a desired wrist path to a joint reference, per arm.

Every control period ``h`` the controller asks its :class:`~mdb.smm.inverse.Inverse` for the
wrist Jacobian at the measured posture and moves the joint reference by

    dq = J+ (x_des(t + h) - x_des(t) + h k_task (x_des(t) - x))
         + h k_null (I - J+ J) (q_rest - q_ref)

(``J+`` the damped pseudo-inverse): the path's own displacement, a correction of the sensed
wrist error, and a slow pull of the redundant elbow swivel toward rest. The forearm and wrist
joints hold their neutral (rest) posture. The PID of :mod:`mdb.smm.pid` tracks the reference.
Controllers are registered by name in :data:`CONTROLLERS`: ``knn`` (learned) and ``dls``
(exact Jacobian, damped least squares).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mdb.smm.babbling import cached_babble
from mdb.smm.inverse import ExactInverse, Inverse, KnnInverse, damped_pinv
from mdb.smm.model import Arm

if TYPE_CHECKING:
    import mujoco


@dataclass(frozen=True)
class KinematicGains:
    """The kinematic layer's constants.

    Attributes:
        task: gain of the sensed wrist error, 1/s.
        null: pull of the null space toward rest, 1/s.
        damping: of the pseudo-inverse, metres.
        margin: the reference keeps this far inside the joint limits, radians.
    """

    task: float = 80.0
    null: float = 1.0
    damping: float = 0.005
    margin: float = 0.02


@dataclass(frozen=True)
class Learning:
    """How the learned inverse is built.

    Attributes:
        size: babbling samples.
        seed: babbling seed.
        neighbours: babbling neighbours per local fit.
        experience: experience neighbours per fit; 0 turns the incremental update off.
        rebuild_every: new experience samples between rebuilds of its tree.
        cache_dir: the babbling cache (None: the default folder).
        xml_hash: the model's hash, the cache key.
        refit: reuse a local fit until the posture moves this far, radians.
    """

    size: int = 8000
    seed: int = 0
    neighbours: int = 32
    experience: int = 8
    rebuild_every: int = 50
    cache_dir: Path | None = None
    xml_hash: str = ""
    refit: float = 0.03


class ArmController:
    """The kinematic layer of one arm.

    Args:
        arm: the arm.
        inverse: its Jacobian source.
        gains: the kinematic constants.
    """

    def __init__(self, arm: Arm, inverse: Inverse, gains: KinematicGains) -> None:
        self.arm = arm
        self.inverse = inverse
        self.gains = gains
        pos = arm.position
        self._pos = pos
        self._lo = arm.lower[pos] + gains.margin
        self._hi = arm.upper[pos] - gains.margin
        self._rest = arm.rest[pos]
        self._eye = np.eye(pos.size)
        self.q_ref = arm.rest.copy()
        self._last: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None

    def reset(self, q: NDArray[np.float64]) -> None:
        """Start from rest at posture ``q`` ``(d,)`` radians."""
        self.q_ref = q.copy()
        self._last = None

    def update(
        self,
        q: NDArray[np.float64],
        x: NDArray[np.float64],
        x_now: NDArray[np.float64],
        x_next: NDArray[np.float64],
        h: float,
        data: mujoco.MjData,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One control period.

        Args:
            q: ``(d,)`` measured posture, radians.
            x: ``(3,)`` sensed wrist, metres.
            x_now, x_next: ``(3,)`` desired wrist now and one period ahead, metres.
            h: the control period, seconds.
            data: the simulation state (for the exact inverse).

        Returns:
            The new joint reference ``(d,)`` rad and its velocity ``(d,)`` rad/s.
        """
        g = self.gains
        qp = q[self._pos]
        if self._last is not None:
            self.inverse.observe(self._last[0], qp - self._last[0], x - self._last[1])
        self._last = (qp.copy(), x.copy())
        jac = self.inverse.jacobian(qp, data)
        pinv = damped_pinv(jac, g.damping)
        ref = self.q_ref[self._pos]
        dx = x_next - x_now + (h * g.task) * (x_now - x)
        dq = pinv @ dx + (self._eye - pinv @ jac) @ ((h * g.null) * (self._rest - ref))
        new = np.clip(ref + dq, self._lo, self._hi)
        qd = np.zeros_like(self.q_ref)
        qd[self._pos] = (new - ref) / h
        self.q_ref[self._pos] = new
        return self.q_ref.copy(), qd


def _knn(model: mujoco.MjModel, arm: Arm, learning: Learning) -> tuple[Inverse, dict[str, object]]:
    samples, cached = cached_babble(
        model,
        arm,
        xml_hash=learning.xml_hash,
        n=learning.size,
        seed=learning.seed,
        cache_dir=learning.cache_dir,
    )
    inverse = KnnInverse(
        samples,
        k=learning.neighbours,
        k_experience=learning.experience,
        rebuild_every=learning.rebuild_every,
        refit=learning.refit,
    )
    return inverse, {"size": len(samples), "seed": learning.seed, "cached": cached}


def _dls(model: mujoco.MjModel, arm: Arm, learning: Learning) -> tuple[Inverse, dict[str, object]]:
    return ExactInverse(model, arm), {}


#: controller name -> builder of its inverse (and a note on how it was built)
CONTROLLERS: dict[
    str, Callable[[mujoco.MjModel, Arm, Learning], tuple[Inverse, dict[str, object]]]
] = {"knn": _knn, "dls": _dls}
