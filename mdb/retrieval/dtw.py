"""Dynamic time warping between sequences of points (numba, imported on first use).

Our own ~30 lines rather than a dependency: the sequences are short (resampled target
paths, 64 points), multi-dimensional, and need a Sakoe-Chiba window; the common packages
are either univariate-first (dtaidistance), approximate (fastdtw) or heavy (tslearn).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def dtw(a: NDArray[np.float64], b: NDArray[np.float64], *, window: float = 0.1) -> float:
    """DTW distance between ``a (n, p)`` and ``b (m, p)``: the root of the least summed
    squared distance along a warping path that stays within ``window`` (a fraction of the
    longer length, at least the length difference) of the diagonal."""
    from mdb.retrieval._dtw_kernel import dtw_kernel

    A = np.ascontiguousarray(a, dtype=np.float64)
    B = np.ascontiguousarray(b, dtype=np.float64)
    w = max(abs(len(A) - len(B)), int(np.ceil(window * max(len(A), len(B)))))
    return float(np.sqrt(dtw_kernel(A, B, w)))
