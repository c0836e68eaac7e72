"""Independent oracles for the DPPLA optimum: no prefix sums, no shared kernels."""

from __future__ import annotations

import itertools

import numpy as np

from mdb.dppla import squared_error


def chord_cost(X: np.ndarray, a: int, b: int) -> float:
    """Squared error of the chord a -> b over samples a..b, computed sample by sample."""
    t = np.arange(a, b + 1)
    w = ((t - a) / (b - a))[:, None]
    rec = X[a] * (1 - w) + X[b] * w
    return float(np.sum((X[a : b + 1] - rec) ** 2))


def exhaustive(X: np.ndarray, K: int, band: int) -> float:
    """Least SSE over every subset of K targets (tiny n only)."""
    n = len(X)
    best = np.inf
    for inner in itertools.combinations(range(1, n - 1), K - 2):
        idx = np.array((0, *inner, n - 1))
        if np.diff(idx).max() <= band:
            best = min(best, squared_error(X, idx))
    return best


def layered_python(X: np.ndarray, K: int, band: int) -> float:
    """The layered recursion in plain Python with direct chord costs: O(K n band)."""
    n = len(X)
    F = np.full((K, n), np.inf)
    F[0, 0] = 0.0
    for k in range(1, K):
        for b in range(1, n):
            for a in range(max(0, b - band), b):
                if np.isfinite(F[k - 1, a]):
                    F[k, b] = min(F[k, b], F[k - 1, a] + chord_cost(X, a, b))
    return float(F[K - 1, n - 1])
