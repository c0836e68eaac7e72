"""Compiled kernel of the per-step PID (numba, ``cache=True``).

Imported lazily by :class:`mdb.smm.pid.Pid`, so that ``import mdb.smm`` does not pay numba's
import time. One call per 2 ms physics step replaces some fifteen small numpy operations:
the simulation loop's largest Python cost.
"""

from __future__ import annotations

import numpy as np

from mdb._numba import njit


@njit(cache=True, nogil=True)
def pid_step(
    q_ref: np.ndarray,
    qd_ref: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    ff: np.ndarray,
    bias: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    kidt: np.ndarray,
    integral: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    bound: np.ndarray,
    tau: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """``tau = clip(Kp e + Kd (qd_ref - qd) + I + ff + bias, lower, upper)`` for ``(d,)`` arrays;
    ``I`` (in place) integrates ``Ki dt e`` while the output is not saturated, within
    ``+-bound``."""
    for i in range(q.shape[0]):
        e = q_ref[i] - q[i]
        raw = kp[i] * e + kd[i] * (qd_ref[i] - qd[i]) + integral[i] + ff[i] + bias[i]
        out = min(max(raw, lower[i]), upper[i])
        tau[i] = out
        if out == raw:
            integral[i] = min(max(integral[i] + kidt[i] * e, -bound[i]), bound[i])


@njit(cache=True, nogil=True)
def damped_pinv(jac: np.ndarray, damping: float) -> np.ndarray:  # pragma: no cover - compiled
    """``J^T (J J^T + damping^2 I)^-1`` of a ``(3, m)`` matrix: ``(m, 3)`` (3x3 by cofactors)."""
    m = jac.shape[1]
    a = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            for r in range(m):
                a[i, j] += jac[i, r] * jac[j, r]
        a[i, i] += damping * damping
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    inv = np.empty((3, 3))
    inv[0, 0] = c00 / det
    inv[1, 0] = c01 / det
    inv[2, 0] = c02 / det
    inv[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) / det
    inv[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) / det
    inv[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) / det
    inv[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) / det
    inv[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) / det
    inv[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) / det
    out = np.empty((m, 3))
    for r in range(m):
        for c in range(3):
            out[r, c] = jac[0, r] * inv[0, c] + jac[1, r] * inv[1, c] + jac[2, r] * inv[2, c]
    return out
