"""The compiled DTW recursion (imported lazily by :mod:`mdb.retrieval.dtw`)."""

from __future__ import annotations

import numpy as np

from mdb._numba import njit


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


@njit(cache=True, nogil=True)
def _fit(
    Q: np.ndarray, W: np.ndarray, n: int, a: int, b: int, rotate: bool, scale: bool
) -> None:  # pragma: no cover
    """In place: turn the centred window ``W (n, 3)`` about the vertical (axes ``a``, ``b``
    horizontal) to the heading that best fits ``Q`` (least squares, ``rotate``), then divide it
    by its RMS radius (``scale``)."""
    if rotate:
        sc = 0.0
        ss = 0.0
        for j in range(n):
            sc += Q[j, a] * W[j, a] + Q[j, b] * W[j, b]
            ss += Q[j, b] * W[j, a] - Q[j, a] * W[j, b]
        norm = np.sqrt(sc * sc + ss * ss)
        if norm > 0:
            c = sc / norm
            s = ss / norm
            for j in range(n):
                wa = W[j, a]
                wb = W[j, b]
                W[j, a] = c * wa - s * wb
                W[j, b] = s * wa + c * wb
    if scale:
        r = 0.0
        for j in range(n):
            r += W[j, 0] ** 2 + W[j, 1] ** 2 + W[j, 2] ** 2
        r = np.sqrt(r / n)
        if r > 0:
            for j in range(n):
                for d in range(3):
                    W[j, d] /= r


@njit(cache=True, nogil=True)
def window_dtw_kernel(  # noqa: C901 - a compiled kernel: one loop nest
    Q: np.ndarray,
    times: np.ndarray,
    X: np.ndarray,
    starts: np.ndarray,
    lengths: np.ndarray,
    w: int,
    up: int,
    rotate: bool,
    scale: bool,
) -> np.ndarray:  # pragma: no cover
    """DTW of ``Q (n, 3)`` against windows of the path through ``(times, X)``.

    Window ``i`` is the path between ``starts[i]`` and ``starts[i] + lengths[i]`` sampled at
    ``n`` times uniformly, centred on its mean; with ``rotate`` turned about axis ``up`` to
    the angle that best fits ``Q`` (least squares, point ``j`` to point ``j``); with ``scale``
    divided by its RMS radius. Returns the least summed squared distance of each window.
    """
    n = Q.shape[0]
    K = times.shape[0]
    nw = starts.shape[0]
    a = 1 if up == 0 else 0
    b = 1 if up == 2 else 2
    out = np.empty(nw)
    W = np.empty((n, 3))
    prev = np.empty(n + 1)
    cur = np.empty(n + 1)
    for i in range(nw):
        p = np.searchsorted(times, starts[i], side="right") - 1
        if p < 0:
            p = 0
        mean0 = 0.0
        mean1 = 0.0
        mean2 = 0.0
        for j in range(n):
            t = starts[i] + lengths[i] * j / (n - 1)
            while p < K - 2 and times[p + 1] < t:
                p += 1
            if p >= K - 1:
                for d in range(3):
                    W[j, d] = X[K - 1, d]
            else:
                span = times[p + 1] - times[p]
                f = (t - times[p]) / span if span > 0 else 0.0
                if f < 0.0:
                    f = 0.0
                elif f > 1.0:
                    f = 1.0
                for d in range(3):
                    W[j, d] = X[p, d] + f * (X[p + 1, d] - X[p, d])
            mean0 += W[j, 0]
            mean1 += W[j, 1]
            mean2 += W[j, 2]
        mean0 /= n
        mean1 /= n
        mean2 /= n
        for j in range(n):
            W[j, 0] -= mean0
            W[j, 1] -= mean1
            W[j, 2] -= mean2
        _fit(Q, W, n, a, b, rotate, scale)
        for m in range(n + 1):
            prev[m] = np.inf
        prev[0] = 0.0
        for j in range(1, n + 1):
            lo = max(1, j - w)
            hi = min(n, j + w)
            cur[lo - 1] = np.inf
            left = np.inf
            for m in range(lo, hi + 1):
                e0 = Q[j - 1, 0] - W[m - 1, 0]
                e1 = Q[j - 1, 1] - W[m - 1, 1]
                e2 = Q[j - 1, 2] - W[m - 1, 2]
                best = prev[m - 1]
                if prev[m] < best:
                    best = prev[m]
                if left < best:
                    best = left
                left = e0 * e0 + e1 * e1 + e2 * e2 + best
                cur[m] = left
            if hi < n:
                cur[hi + 1] = np.inf
            prev, cur = cur, prev
        out[i] = prev[n]
    return out


@njit(cache=True, nogil=True)
def _span_path(
    times: np.ndarray, X: np.ndarray, lo: int, hi: int, start: float, length: float, W: np.ndarray
) -> None:  # pragma: no cover
    """``W (n, 3)``: the path through ``(times[lo:hi], X[lo:hi])`` at ``n`` times uniformly
    over ``[start, start + length]``, centred on its mean."""
    n = W.shape[0]
    p = lo
    for j in range(n):
        t = start + length * j / (n - 1)
        while p < hi - 2 and times[p + 1] < t:
            p += 1
        if hi - lo < 2:
            for d in range(3):
                W[j, d] = X[lo, d]
            continue
        span = times[p + 1] - times[p]
        f = (t - times[p]) / span if span > 0 else 0.0
        if f < 0.0:
            f = 0.0
        elif f > 1.0:
            f = 1.0
        for d in range(3):
            W[j, d] = X[p, d] + f * (X[p + 1, d] - X[p, d])
    for d in range(3):
        m = 0.0
        for j in range(n):
            m += W[j, d]
        m /= n
        for j in range(n):
            W[j, d] -= m


@njit(cache=True, nogil=True)
def span_paths_kernel(
    times: np.ndarray,
    X: np.ndarray,
    offsets: np.ndarray,
    starts: np.ndarray,
    lengths: np.ndarray,
    n: int,
) -> np.ndarray:  # pragma: no cover
    """``(nc, n, 3)``: path ``i`` (through ``times[offsets[i]:offsets[i+1]]`` and the same
    rows of ``X``) over ``[starts[i], starts[i] + lengths[i]]`` at ``n`` uniform times,
    centred."""
    nc = starts.shape[0]
    out = np.empty((nc, n, 3))
    for i in range(nc):
        _span_path(times, X, offsets[i], offsets[i + 1], starts[i], lengths[i], out[i])
    return out


@njit(cache=True, nogil=True)
def rerank_kernel(  # noqa: C901 - a compiled kernel: one loop nest
    Q: np.ndarray,
    upper: np.ndarray,
    lower: np.ndarray,
    paths: np.ndarray,
    extra: np.ndarray,
    w: int,
    penalty: float,
    up: int,
    rotate: bool,
    scale: bool,
    keep: int,
) -> np.ndarray:  # pragma: no cover
    """Warping-penalised DTW of ``Q (n, 3)`` against centred candidate paths
    ``(nc, n, 3)``, LB_Keogh-pruned, plus a fixed cost ``extra[i]`` per candidate.

    Each path is turned about axis ``up`` to the angle that best fits ``Q`` (``rotate``)
    and divided by its RMS radius (``scale``). The cost is the summed squared distance along
    a warping path within ``w`` of the diagonal plus ``penalty`` per horizontal or vertical
    step. ``upper``/``lower (n, 3)``: ``Q``'s envelope over the band (LB_Keogh). Paths are
    taken in the order given; one whose lower bound (or partial cost) reaches the
    ``keep``-th best cost so far is abandoned: its entry is ``inf``.
    """
    n = Q.shape[0]
    nc = paths.shape[0]
    a = 1 if up == 0 else 0
    b = 1 if up == 2 else 2
    out = np.full(nc, np.inf)
    best = np.full(max(keep, 1), np.inf)  # the keep smallest costs so far, ascending
    W = np.empty((n, 3))
    prev = np.empty(n + 1)
    cur = np.empty(n + 1)
    for i in range(nc):
        for j in range(n):
            for d in range(3):
                W[j, d] = paths[i, j, d]
        _fit(Q, W, n, a, b, rotate, scale)
        cutoff = best[-1] - extra[i]
        lb = 0.0
        for j in range(n):
            for d in range(3):
                v = W[j, d]
                if v > upper[j, d]:
                    lb += (v - upper[j, d]) ** 2
                elif v < lower[j, d]:
                    lb += (lower[j, d] - v) ** 2
        if lb >= cutoff:
            continue
        for m in range(n + 1):
            prev[m] = np.inf
        prev[0] = 0.0
        abandoned = False
        for j in range(1, n + 1):
            lo = max(1, j - w)
            hi = min(n, j + w)
            cur[lo - 1] = np.inf
            left = np.inf
            row_min = np.inf
            for m in range(lo, hi + 1):
                e0 = Q[j - 1, 0] - W[m - 1, 0]
                e1 = Q[j - 1, 1] - W[m - 1, 1]
                e2 = Q[j - 1, 2] - W[m - 1, 2]
                step = prev[m - 1]
                if prev[m] + penalty < step:
                    step = prev[m] + penalty
                if left + penalty < step:
                    step = left + penalty
                left = e0 * e0 + e1 * e1 + e2 * e2 + step
                cur[m] = left
                if left < row_min:
                    row_min = left
            if hi < n:
                cur[hi + 1] = np.inf
            prev, cur = cur, prev
            if row_min >= cutoff:
                abandoned = True
                break
        if abandoned:
            continue
        cost = prev[n] + extra[i]
        out[i] = cost
        if cost < best[-1]:
            k = best.shape[0] - 1
            while k > 0 and best[k - 1] > cost:
                best[k] = best[k - 1]
                k -= 1
            best[k] = cost
    return out
