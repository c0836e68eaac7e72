"""Dynamics inversion: a PID per joint turns a joint reference into motor torques.

``tau = Kp (q_ref - q) + Kd (qd_ref - qd) + I + tau_ff``, with ``I`` integrating ``Ki e dt``
and ``tau_ff`` the player's feed-forward (by default the inverse dynamics of the reference).
Anti-windup: ``I`` is clamped to ``windup`` times the larger torque limit, and does not
integrate while the output is saturated (conditional integration). The output is clipped to
the torque limits, which may differ by direction (a shoulder adducts with twice the torque it
abducts with).

Default gains, per joint role (Kp N m/rad, Ki N m/(rad s), Kd N m s/rad); "soft" is the
human-like option (``feedforward=True``). They were chosen for a critically damped to
over-damped response with the segment inertias of the humanoid
(shoulder ~0.35 kg m^2, elbow ~0.08, forearm and wrist ~0.006 with armature) and stay stable
with the explicit 2 ms step (``Kd dt / I < 1``):

============  =====  =====  ====  ==============  ====  ====  ====
role          stiff (default)                     soft (``feedforward``)
------------  ----------------------------------  ----------------
..            Kp     Ki     Kd                    Kp    Ki    Kd
shoulder      400    1000   20                    100   100   10
shoulder_rot  200    500    6                     50    50    3
elbow         300    800    10                    75    80    5
forearm/wrist 30     50     1                     8     5     0.5
============  =====  =====  ====  ==============  ====  ====  ====
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: role -> (Kp, Ki, Kd) without and with feed-forward
_STIFF = {
    "shoulder_rot": (200.0, 500.0, 6.0),
    "shoulder": (400.0, 1000.0, 20.0),
    "elbow": (300.0, 800.0, 10.0),
    "distal": (30.0, 50.0, 1.0),
}
_SOFT = {
    "shoulder_rot": (50.0, 50.0, 3.0),
    "shoulder": (100.0, 100.0, 10.0),
    "elbow": (75.0, 80.0, 5.0),
    "distal": (8.0, 5.0, 0.5),
}


def _role(joint: str) -> str:
    name = joint.split("_", 1)[-1]
    if name.startswith("shoulder_rot"):
        return "shoulder_rot"
    if name.startswith("shoulder"):
        return "shoulder"
    if name.startswith("elbow"):
        return "elbow"
    return "distal"


@dataclass(frozen=True, eq=False)
class PidGains:
    """Per-joint gains.

    Attributes:
        kp: ``(d,)`` N m/rad.
        ki: ``(d,)`` N m/(rad s).
        kd: ``(d,)`` N m s/rad.
        windup: the integral's bound as a fraction of the torque limit.
    """

    kp: NDArray[np.float64]
    ki: NDArray[np.float64]
    kd: NDArray[np.float64]
    windup: float = 0.5

    @classmethod
    def default(cls, joints: Sequence[str], *, feedforward: bool = False) -> PidGains:
        """The documented gains for joints named ``<side>_<role>...``."""
        table = _SOFT if feedforward else _STIFF
        rows = np.array([table[_role(j)] for j in joints], dtype=np.float64).reshape(-1, 3)
        return cls(kp=rows[:, 0], ki=rows[:, 1], kd=rows[:, 2])


class Pid:
    """A vector of joint PIDs with anti-windup.

    Args:
        gains: per-joint gains, d of them.
        limit: ``(d,)`` torque limits in the positive direction, N m.
        dt: the control period, seconds (one physics step).
        lower: ``(d,)`` torque limits in the negative direction (negative numbers), N m;
            None: ``-limit``.
    """

    def __init__(
        self,
        gains: PidGains,
        limit: NDArray[np.float64],
        dt: float,
        lower: NDArray[np.float64] | None = None,
    ) -> None:
        self.gains = gains
        self.limit = np.asarray(limit, dtype=np.float64)
        self.lower = -self.limit if lower is None else np.asarray(lower, dtype=np.float64)
        self.dt = dt
        self.integral = np.zeros_like(self.limit)
        self._bound = gains.windup * np.maximum(self.limit, -self.lower)
        self._tau = np.zeros_like(self.limit)
        self._kernel: Callable[..., None] | None = None
        self._kidt = gains.ki * dt

    def step(
        self,
        q_ref: NDArray[np.float64],
        qd_ref: NDArray[np.float64],
        q: NDArray[np.float64],
        qd: NDArray[np.float64],
        feedforward: NDArray[np.float64],
        bias: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Torques for references and measurements ``(d,)`` rad and rad/s: ``clip(Kp e +
        Kd (qd_ref - qd) + I + feedforward + bias, lower, limit)``, the integral ``I`` advancing
        by ``Ki dt e`` only while the output does not saturate (conditional anti-windup),
        within ``+-windup`` times the larger limit. Compiled (one call per physics step;
        ``mdb.smm._kernels``).

        Returns:
            The torques ``(d,)`` N m, in an array reused by the next call.
        """
        if self._kernel is None:
            from mdb.smm._kernels import pid_step

            self._kernel = pid_step
        g = self.gains
        self._kernel(
            q_ref, qd_ref, q, qd, feedforward, bias, g.kp, g.kd, self._kidt,
            self.integral, self.lower, self.limit, self._bound, self._tau,
        )  # fmt: skip
        return self._tau

    def reset(self, integral: NDArray[np.float64] | None = None) -> None:
        """Clear the integral, or preset it (N m) for a bumpless start, e.g. to gravity."""
        self.integral = (
            np.zeros_like(self.limit)
            if integral is None
            else np.clip(integral, -self._bound, self._bound)
        )
