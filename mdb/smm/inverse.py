"""Kinematic inverses: the wrist Jacobian, learned from samples or exact, and its damped
pseudo-inverse.

:class:`KnnInverse` is the learned, non-parametric inverse: the k babbling samples nearest to
the current posture (a cKDTree on q) give a local linear model ``dx = J dq`` by least squares.
Experience (what the arm actually did during playback) goes into a second set whose tree is
rebuilt periodically; its nearest samples join the fit. They are kept apart because samples
along one path all displace the joints in nearly one direction: alone they would leave J
undetermined across the path. :class:`ExactInverse` is the reference: ``mj_jacSite``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from mdb.errors import InvalidInputError
from mdb.smm.babbling import Samples
from mdb.smm.model import Arm

if TYPE_CHECKING:
    import mujoco


class Inverse(ABC):
    """A source of the wrist Jacobian with respect to an arm's m position joints."""

    @abstractmethod
    def jacobian(self, q: NDArray[np.float64], data: mujoco.MjData) -> NDArray[np.float64]:
        """The wrist Jacobian at posture ``q`` ``(m,)`` radians: ``(3, m)``, metres/radian.

        ``data`` holds the simulated state (kinematics up to date), for inverses that use it.
        """

    def observe(
        self, q: NDArray[np.float64], dq: NDArray[np.float64], dx: NDArray[np.float64]
    ) -> None:
        """Learn from a movement the arm made: posture ``q`` and displacement ``dq`` ``(m,)``
        radians, and the wrist displacement ``dx`` ``(3,)`` metres. Default: ignore it."""
        return None


def damped_pinv(jac: NDArray[np.float64], damping: float) -> NDArray[np.float64]:
    """The damped least-squares inverse ``J^T (J J^T + damping^2 I)^-1``: ``(m, 3)``.

    Args:
        jac: ``(3, m)`` metres/radian.
        damping: metres; bounds the joint step near singular postures.
    """
    from mdb.smm._kernels import damped_pinv as compiled  # numba: 3x3 by cofactors

    return np.asarray(compiled(jac, float(damping)), dtype=np.float64)


class ExactInverse(Inverse):
    """The model's own wrist Jacobian (``mj_jacSite``), for the damped least-squares reference."""

    def __init__(self, model: mujoco.MjModel, arm: Arm) -> None:
        self._model = model
        self._site = arm.site
        self._cols = arm.dofs[arm.position]
        self._jac = np.zeros((3, model.nv))

    def jacobian(self, q: NDArray[np.float64], data: mujoco.MjData) -> NDArray[np.float64]:
        import mujoco

        mujoco.mj_jacSite(self._model, data, self._jac, None, self._site)
        return self._jac[:, self._cols]


class KnnInverse(Inverse):
    """The learned inverse: a local linear fit over nearest sensory-motor samples.

    Args:
        samples: the babbling set.
        k: babbling neighbours per fit (>= m + 1).
        k_experience: experience neighbours per fit (0 turns the incremental update off).
        rebuild_every: rebuild the experience tree after this many new samples.
        ridge: Tikhonov term of the normal equations, radians squared.
        refit: the fit is reused until the posture has moved this far (radians, Euclidean)
            or the experience tree is rebuilt; 0 refits at every call.
    """

    def __init__(
        self,
        samples: Samples,
        *,
        k: int = 16,
        k_experience: int = 8,
        rebuild_every: int = 50,
        ridge: float = 1e-8,
        refit: float = 0.0,
    ) -> None:
        m = samples.q.shape[1]
        if not m + 1 <= k <= len(samples):
            raise InvalidInputError(
                f"neighbours must be between {m + 1} and the babbling size {len(samples)}, not {k}"
            )
        self._samples = samples
        self._tree = cKDTree(samples.q)
        self._k = k
        self._ke = max(0, k_experience)
        self._rebuild_every = max(1, rebuild_every)
        self._ridge = ridge * np.eye(m)
        self._exp_q: list[NDArray[np.float64]] = []
        self._exp_dq: list[NDArray[np.float64]] = []
        self._exp_dx: list[NDArray[np.float64]] = []
        self._exp_tree: cKDTree | None = None
        self._exp_arrays: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        self._pending = 0
        self._refit = refit
        self._fit: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None

    @property
    def n_experience(self) -> int:
        """How many samples playback has added."""
        return len(self._exp_q)

    def jacobian(self, q: NDArray[np.float64], data: mujoco.MjData) -> NDArray[np.float64]:
        if self._fit is not None and np.sum((q - self._fit[0]) ** 2) < self._refit**2:
            return self._fit[1]
        jac = self._local_fit(q)
        self._fit = (q.copy(), jac)
        return jac

    def _local_fit(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        dist, idx = self._tree.query(q, self._k)
        dq = self._samples.dq[idx]
        dx = self._samples.dx[idx]
        if self._exp_tree is not None and self._exp_arrays is not None:
            k = min(self._ke, self._exp_tree.n)
            # only experience closer than the farthest babbling neighbour
            d_e, i_e = self._exp_tree.query(q, k, distance_upper_bound=float(dist[-1]))
            i_e = np.atleast_1d(i_e)[np.isfinite(np.atleast_1d(d_e))]
            if i_e.size:
                dq = np.vstack([dq, self._exp_arrays[0][i_e]])
                dx = np.vstack([dx, self._exp_arrays[1][i_e]])
        jt = np.linalg.solve(dq.T @ dq + self._ridge, dq.T @ dx)
        return jt.T

    def observe(
        self, q: NDArray[np.float64], dq: NDArray[np.float64], dx: NDArray[np.float64]
    ) -> None:
        if self._ke == 0 or not np.any(np.abs(dq) > 1e-4):  # a still arm teaches nothing
            return
        self._exp_q.append(q.copy())
        self._exp_dq.append(dq.copy())
        self._exp_dx.append(dx.copy())
        self._pending += 1
        if self._pending >= self._rebuild_every:
            self._rebuild()

    def _rebuild(self) -> None:
        self._exp_tree = cKDTree(np.array(self._exp_q))
        self._exp_arrays = (np.array(self._exp_dq), np.array(self._exp_dx))
        self._pending = 0
        self._fit = None


def solve_posture(
    model: mujoco.MjModel,
    arm: Arm,
    target: NDArray[np.float64],
    *,
    iterations: int = 200,
    damping: float = 0.01,
) -> NDArray[np.float64]:
    """A posture ``(d,)`` radians that puts the wrist at ``target`` ``(3,)`` metres, from rest.

    The start of playback: damped least squares on the model's kinematics, within the joint
    limits, with the forearm and wrist at rest. An unreachable target gives the closest posture.
    """
    import mujoco

    data = mujoco.MjData(model)
    q = arm.rest.copy()
    pos = arm.position
    jac = np.zeros((3, model.nv))
    for _ in range(iterations):
        data.qpos[arm.qpos] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        err = target - data.site_xpos[arm.site]
        if np.linalg.norm(err) < 1e-7:
            break
        mujoco.mj_jacSite(model, data, jac, None, arm.site)
        step = damped_pinv(jac[:, arm.dofs[pos]], damping) @ err
        q[pos] = np.clip(q[pos] + step, arm.lower[pos], arm.upper[pos])
    return q
