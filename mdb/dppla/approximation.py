"""The :class:`Approximation` record that every DPPLA solver returns."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True, eq=False)
class Approximation:
    """K targets chosen among the samples of a trajectory, and how well they fit it.

    Attributes:
        indices: ``(K,)`` int64, ascending sample indices of the targets; first 0, last n - 1.
        points: ``(K, p)`` float64, the samples at ``indices`` (the trajectory's units).
        n_samples: n, the length of the approximated trajectory.
        sse: sum over all n samples of the squared distance to the reconstruction
            (units squared).
        band: the longest segment allowed, in samples (``indices`` gaps are ``<= band``).
        solver: how the optimum was found: ``"lagrangian"`` (a penalised recursion that
            yielded exactly K targets), ``"restricted"`` (the exact recursion over the
            near-optimal states the penalised bounds leave), ``"fewest"``, ``"all"``,
            ``"small"`` (the layered recursion in numpy, for a small problem before the
            compiled kernels are loaded), or ``"windowed"`` (independent windows, each solved
            exactly).
    """

    indices: NDArray[np.int64]
    points: NDArray[np.float64]
    n_samples: int
    sse: float
    band: int
    solver: str

    @property
    def n_targets(self) -> int:
        """K, the number of targets."""
        return int(self.indices.shape[0])

    @property
    def rms(self) -> float:
        """Root mean square error per sample, ``sqrt(sse / n)`` (the trajectory's units)."""
        return math.sqrt(self.sse / self.n_samples)

    @property
    def rate(self) -> float:
        """The compression rate ``1 - K / n``."""
        return 1.0 - self.n_targets / self.n_samples

    def reconstruct(self) -> NDArray[np.float64]:
        """The time-linear interpolation of the targets at every sample: ``(n, p)`` float64."""
        return interpolate(self.indices, self.points, self.n_samples)


def interpolate(
    indices: NDArray[np.int64], points: NDArray[np.float64], n: int
) -> NDArray[np.float64]:
    """Linear-in-time interpolation of targets at samples ``0..n-1``.

    Args:
        indices: ``(K,)`` ascending sample indices, first 0, last ``n - 1``.
        points: ``(K, p)`` values at those samples.
        n: number of samples to reconstruct.

    Returns:
        ``(n, p)`` float64.
    """
    t = np.arange(n, dtype=np.float64)
    seg = np.searchsorted(indices, t, side="right") - 1
    seg = np.clip(seg, 0, len(indices) - 2)
    a = indices[seg]
    b = indices[seg + 1]
    w = ((t - a) / (b - a))[:, None]
    return points[seg] * (1.0 - w) + points[seg + 1] * w


def squared_error(X: NDArray[np.float64], indices: NDArray[np.int64]) -> float:
    """SSE of the chord interpolation through ``X[indices]``, computed directly: O(n p)."""
    rec = interpolate(indices, X[indices], X.shape[0])
    return float(np.sum((X - rec) ** 2))
