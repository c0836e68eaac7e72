"""The exact DPPLA optimum of a small problem in plain numpy: no numba.

For a clip of a few hundred samples the solve itself takes microseconds, but the compiled
solver (:mod:`mdb.dppla._kernels`) first costs numba's start-up, about 1.1 s: ``import
numba`` and the one-time loading of the cached kernels. :func:`mdb.dppla.solve.approximate`
sends small problems here while those kernels are not loaded (see ``SMALL_MAX_WORK`` there
and ``docs/dppla.md``). Same problem, same optimum: the paper's layered recursion, each layer
one vectorised step over every (end sample, segment length) pair, on a cost table computed
with the compiled ``cost_table``'s formula and summation order.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def cost_table(X: NDArray[np.float64], band: int) -> NDArray[np.float64]:
    """``C[b, L - 1]``: the chord error of ``b - L -> b``, ``inf`` where ``b - L < 0``.

    The formula of :func:`mdb.dppla._kernels.cost_table` (sums accumulated backwards from
    ``b`` relative to ``X[b]``), vectorised over ``b`` and ``L``, with the same order of
    operations so that the rounding is the same.
    """
    n, p = X.shape
    b = np.arange(n)[:, None]
    L = np.arange(1, band + 1)[None, :]
    valid = b - L >= 0
    a = np.where(valid, b - L, 0)
    Lf = L.astype(np.float64)
    za2 = np.zeros((n, band))
    zb = np.zeros((n, band))
    for d in range(p):  # one column at a time: the compiled kernel's order of the sums
        z = X[a, d] - X[b, d]
        za2 += z * z
        zb += z * np.cumsum(L * z, axis=1)
    A = np.cumsum(za2, axis=1)
    Q = L * (L + 1) * (2 * L + 1) / 6.0
    c = A - 2.0 * zb / Lf + za2 * Q / (L * L)
    return np.where(valid, np.maximum(c, 0.0), np.inf)


class Layers:
    """The layered recursion ``F[k, b] = min_L F[k - 1, b - L] + C[b, L - 1]``, one layer at a
    time, with back-pointers (the segment length, the shortest among ties)."""

    def __init__(self, C: NDArray[np.float64]) -> None:
        n, band = C.shape
        self.C = C
        self.rows = np.arange(n)
        self.pred = np.maximum(self.rows[:, None] - np.arange(1, band + 1)[None, :], 0)
        self.F = np.full(n, np.inf)
        self.F[0] = 0.0
        self.back: list[NDArray[np.intp]] = []

    @property
    def segments(self) -> int:
        return len(self.back)

    @property
    def cost(self) -> float:
        """The least cost of reaching the last sample with ``segments`` segments."""
        return float(self.F[-1])

    def step(self) -> None:
        """One more segment."""
        V = self.F[self.pred] + self.C  # inf where b - L < 0: C is inf there
        arg = np.argmin(V, axis=1)
        self.F = V[self.rows, arg]
        self.back.append(arg)

    def path(self) -> NDArray[np.int64]:
        """The targets of the optimum for ``segments`` segments, ascending."""
        m = self.segments
        out = np.empty(m + 1, np.int64)
        b = self.rows.shape[0] - 1
        out[m] = b
        for k in range(m, 0, -1):
            b -= int(self.back[k - 1][b]) + 1
            out[k - 1] = b
        return out


def exact(C: NDArray[np.float64], m: int) -> NDArray[np.int64]:
    """Optimal targets for exactly ``m`` segments (feasible: ``m * band >= n - 1``)."""
    layers = Layers(C)
    for _ in range(m):
        layers.step()
    return layers.path()


def fewest_within(C: NDArray[np.float64], threshold: float) -> NDArray[np.int64]:
    """Optimal targets for the fewest segments whose least cost is ``<= threshold`` (all the
    samples, ``n - 1`` segments, have cost 0)."""
    n, band = C.shape
    fewest = -(-(n - 1) // band)
    layers = Layers(C)
    while layers.segments < fewest or (layers.cost > threshold and layers.segments < n - 1):
        layers.step()
    if layers.cost > threshold:  # threshold < 0: only every sample will do
        return np.arange(n, dtype=np.int64)
    return layers.path()


def direct_sse(X: NDArray[np.float64], idx: NDArray[np.int64]) -> float:
    """SSE of the chord interpolation through ``X[idx]`` from the residuals, with the formula
    of :func:`mdb.dppla._kernels.direct_sse` (the targets themselves count 0)."""
    n = X.shape[0]
    t = np.arange(n)
    seg = np.clip(np.searchsorted(idx, t, side="right") - 1, 0, len(idx) - 2)
    a, b = idx[seg], idx[seg + 1]
    w = ((t - a) / (b - a))[:, None]
    e = X - (X[a] + w * (X[b] - X[a]))
    e[idx] = 0.0
    return float(np.sum(e * e))
