"""The compiled DTW recursion (imported lazily by :mod:`mdb.dtw`)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def dtw_kernel(A: np.ndarray, B: np.ndarray, w: int) -> float:  # pragma: no cover
    """Least summed squared distance over warping paths within ``w`` of the diagonal."""
    n, m = A.shape[0], B.shape[0]
    p = A.shape[1]
    prev = np.full(m + 1, np.inf)
    cur = np.full(m + 1, np.inf)
    prev[0] = 0.0
    for i in range(1, n + 1):
        cur[:] = np.inf
        lo = max(1, i - w)
        hi = min(m, i + w)
        for j in range(lo, hi + 1):
            d = 0.0
            for k in range(p):
                e = A[i - 1, k] - B[j - 1, k]
                d += e * e
            best = prev[j - 1]
            if prev[j] < best:
                best = prev[j]
            if cur[j - 1] < best:
                best = cur[j - 1]
            cur[j] = d + best
        prev, cur = cur, prev
    return float(prev[m])
