"""Compiled kernels of the DPPLA solvers (numba, ``cache=True``).

This module is imported lazily by :mod:`mdb.dppla.solve`, so that ``import mdb`` and
``mdb --help`` do not pay numba's import time. Every kernel works on a *cost table*
``C`` of shape ``(n, band)``: ``C[b, L - 1]`` is the squared error of the chord from sample
``b - L`` to sample ``b`` over the samples it spans, and ``inf`` where ``b - L < 0``.
Targets are nodes ``0..n-1``; a segment is an edge ``a -> b`` with ``1 <= b - a <= band``.
"""

from __future__ import annotations

import numpy as np

from mdb._numba import njit

INF = np.inf


@njit(cache=True, nogil=True)
def cost_table(X: np.ndarray, band: int) -> np.ndarray:  # pragma: no cover - compiled
    """Chord errors of every segment of at most ``band`` samples, O(n band p).

    For a segment ending at ``b``, the sums are accumulated backwards from ``b`` in
    coordinates relative to ``X[b]`` (``Z_t = X_t - X_b``, ``s = b - t``): with
    ``A = sum |Z_t|^2``, ``B = sum s Z_t`` and ``Q = sum s^2`` over ``t in [a, b]``, the chord
    error is ``A - 2 Z_a.B / L + |Z_a|^2 Q / L^2``. Local origins keep the cancellation to the
    scale of the segment itself rather than of the whole clip.
    """
    n, p = X.shape
    C = np.full((n, band), INF)
    Bv = np.empty(p)
    for b in range(n):
        A = 0.0
        for d in range(p):
            Bv[d] = 0.0
        lmax = min(band, b)
        for L in range(1, lmax + 1):
            a = b - L
            za2 = 0.0
            zb = 0.0
            for d in range(p):
                z = X[a, d] - X[b, d]
                za2 += z * z
                Bv[d] += L * z
                zb += z * Bv[d]
            A += za2
            Q = L * (L + 1) * (2 * L + 1) / 6.0
            c = A - 2.0 * zb / L + za2 * Q / (L * L)
            C[b, L - 1] = c if c > 0.0 else 0.0
    return C


@njit(cache=True, nogil=True)
def penalized(C: np.ndarray, lam: float) -> tuple:  # pragma: no cover - compiled
    """Best path for ``cost + lam * segments``, O(n band).

    Returns ``(G, count, back)``: ``G[b]`` the best penalised value from 0 to ``b``, ``count[b]``
    its number of segments, ``back[b]`` its predecessor. Any optimum will do (every optimum
    of the penalised problem is exact for its own count), so the inner loop is a plain
    branch-free minimum.
    """
    n, band = C.shape
    G = np.empty(n)
    cnt = np.zeros(n, np.int64)
    back = np.zeros(n, np.int64)
    G[0] = 0.0
    for b in range(1, n):
        best = INF
        ba = b - 1
        row = C[b]
        for L in range(1, min(band, b) + 1):
            v = G[b - L] + row[L - 1]
            ba = b - L if v < best else ba
            best = min(best, v)
        G[b] = best + lam
        back[b] = ba
        cnt[b] = cnt[ba] + 1
    return G, cnt, back


@njit(cache=True, nogil=True)
def penalized_backward(C: np.ndarray, lam: float) -> np.ndarray:  # pragma: no cover
    """``H[a]``: the best penalised value of a path from ``a`` to ``n - 1``."""
    n, band = C.shape
    H = np.empty(n)
    H[n - 1] = 0.0
    for a in range(n - 2, -1, -1):
        best = INF
        for L in range(1, min(band, n - 1 - a) + 1):
            b = a + L
            v = H[b] + C[b, L - 1] + lam
            if v < best:
                best = v
        H[a] = best
    return H


@njit(cache=True, nogil=True)
def fewest(C: np.ndarray) -> tuple:  # pragma: no cover - compiled
    """The path with the fewest segments, and the least cost among those: ``(cost, back)``."""
    n, band = C.shape
    G = np.empty(n)
    cnt = np.zeros(n, np.int64)
    back = np.zeros(n, np.int64)
    G[0] = 0.0
    for b in range(1, n):
        best = INF
        bc = n + 1
        ba = b - 1
        for L in range(1, min(band, b) + 1):
            a = b - L
            c = cnt[a] + 1
            v = G[a] + C[b, L - 1]
            if c < bc or (c == bc and v < best):
                best = v
                bc = c
                ba = a
        G[b] = best
        cnt[b] = bc
        back[b] = ba
    return G[n - 1], back


@njit(cache=True, nogil=True)
def path_from_back(back: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Target indices, ascending, from predecessor pointers ending at ``n - 1``."""
    n = back.shape[0]
    m = 1
    b = n - 1
    while b > 0:
        b = back[b]
        m += 1
    out = np.empty(m, np.int64)
    b = n - 1
    for i in range(m - 1, -1, -1):
        out[i] = b
        if b > 0:
            b = back[b]
    return out


@njit(cache=True, nogil=True)
def path_cost(C: np.ndarray, idx: np.ndarray) -> float:  # pragma: no cover - compiled
    s = 0.0
    for j in range(1, idx.shape[0]):
        s += C[idx[j], idx[j] - idx[j - 1] - 1]
    return s


@njit(cache=True, nogil=True)
def _merge_delta(
    C: np.ndarray, idx: np.ndarray, alive_prev: np.ndarray, alive_next: np.ndarray, j: int
) -> float:  # pragma: no cover
    band = C.shape[1]
    a = idx[alive_prev[j]]
    m = idx[j]
    b = idx[alive_next[j]]
    if b - a > band:
        return INF
    return C[b, b - a - 1] - C[m, m - a - 1] - C[b, b - m - 1]


@njit(cache=True, nogil=True)
def greedy_remove(C: np.ndarray, idx: np.ndarray, k: int) -> np.ndarray:  # pragma: no cover
    """Drop targets from ``idx`` one at a time, cheapest merge first, until ``k`` remain.

    A feasible upper bound for the exact search; returns an empty array when the band
    blocks every further merge.
    """
    m = idx.shape[0]
    prev = np.arange(-1, m - 1)
    nxt = np.arange(1, m + 1)
    alive = np.ones(m, np.bool_)
    delta = np.full(m, INF)
    for j in range(1, m - 1):
        delta[j] = _merge_delta(C, idx, prev, nxt, j)
    left = m
    while left > k:
        j = int(np.argmin(delta))
        if delta[j] == INF:
            return np.empty(0, np.int64)
        alive[j] = False
        delta[j] = INF
        pj = prev[j]
        nj = nxt[j]
        nxt[pj] = nj
        prev[nj] = pj
        if pj > 0:
            delta[pj] = _merge_delta(C, idx, prev, nxt, pj)
        if nj < m - 1:
            delta[nj] = _merge_delta(C, idx, prev, nxt, nj)
        left -= 1
    return idx[alive]


@njit(cache=True, nogil=True)
def _best_split(C: np.ndarray, a: int, b: int) -> tuple:  # pragma: no cover
    best = INF
    bm = -1
    base = C[b, b - a - 1]
    for m in range(a + 1, b):
        v = C[m, m - a - 1] + C[b, b - m - 1] - base
        if v < best:
            best = v
            bm = m
    return best, bm


@njit(cache=True, nogil=True)
def greedy_insert(C: np.ndarray, idx: np.ndarray, k: int) -> np.ndarray:  # pragma: no cover
    """Add targets to ``idx`` one at a time, best split first, until there are ``k``."""
    n = C.shape[0]
    chosen = np.zeros(n, np.bool_)
    for i in idx:
        chosen[i] = True
    # gain and split point of the segment ending at each chosen target
    gain = np.full(n, INF)
    split = np.full(n, -1)
    for j in range(1, idx.shape[0]):
        g, s = _best_split(C, idx[j - 1], idx[j])
        gain[idx[j]] = g
        split[idx[j]] = s
    have = idx.shape[0]
    while have < k:
        b = int(np.argmin(gain))
        if gain[b] == INF:
            return np.empty(0, np.int64)
        s = int(split[b])
        chosen[s] = True
        a = s - 1
        while not chosen[a]:
            a -= 1
        g, t = _best_split(C, a, s)
        gain[s] = g
        split[s] = t
        g, t = _best_split(C, s, b)
        gain[b] = g
        split[b] = t
        have += 1
    return np.nonzero(chosen)[0].astype(np.int64)


@njit(cache=True, nogil=True)
def restricted(  # noqa: C901, PLR0915 - a compiled kernel: one loop nest
    C: np.ndarray,
    lam: float,
    G: np.ndarray,
    H: np.ndarray,
    n_seg: int,
    threshold: float,
    max_states: int,
) -> tuple:  # pragma: no cover
    """Exact best path with exactly ``n_seg`` segments among near-optimal edges.

    An edge ``a -> b`` can lie on the optimum only if ``G[a] + C + lam + H[b] <= threshold``,
    where ``threshold`` is ``UB + lam * n_seg`` for any feasible cost ``UB``. Counts are
    tracked only within the range that admissible paths can reach at each node, so the
    layered recursion runs over a thin band of states. Returns ``(cost, path, n_states)``;
    ``n_states = -1`` if more than ``max_states`` states would be needed.
    """
    n, band = C.shape
    # forward and backward ranges of segment counts over admissible edges
    fmin = np.full(n, n + 1)
    fmax = np.full(n, -1)
    fmin[0] = 0
    fmax[0] = 0
    for b in range(1, n):
        if G[b] + H[b] > threshold:
            continue
        for L in range(1, min(band, b) + 1):
            a = b - L
            if fmax[a] < 0:
                continue
            if G[a] + C[b, L - 1] + lam + H[b] <= threshold:
                if fmin[a] + 1 < fmin[b]:
                    fmin[b] = fmin[a] + 1
                if fmax[a] + 1 > fmax[b]:
                    fmax[b] = fmax[a] + 1
    bmin = np.full(n, n + 1)
    bmax = np.full(n, -1)
    bmin[n - 1] = 0
    bmax[n - 1] = 0
    for a in range(n - 2, -1, -1):
        if fmax[a] < 0:
            continue
        for L in range(1, min(band, n - 1 - a) + 1):
            b = a + L
            if bmax[b] < 0:
                continue
            if G[a] + C[b, L - 1] + lam + H[b] <= threshold:
                if bmin[b] + 1 < bmin[a]:
                    bmin[a] = bmin[b] + 1
                if bmax[b] + 1 > bmax[a]:
                    bmax[a] = bmax[b] + 1
    lo = np.empty(n, np.int64)
    hi = np.empty(n, np.int64)
    off = np.zeros(n + 1, np.int64)
    for b in range(n):
        lo[b] = max(fmin[b], n_seg - bmax[b])
        hi[b] = min(fmax[b], n_seg - bmin[b])
        w = hi[b] - lo[b] + 1
        if fmax[b] < 0 or bmax[b] < 0 or w < 0:
            w = 0
            hi[b] = lo[b] - 1
        off[b + 1] = off[b] + w
        if off[b + 1] > max_states:
            return INF, np.empty(0, np.int64), -1
    total = off[n]
    if total == 0 or hi[n - 1] < n_seg or lo[n - 1] > n_seg:
        return INF, np.empty(0, np.int64), total
    val = np.full(total, INF)
    pred = np.zeros(total, np.int32)
    val[off[0]] = 0.0
    for b in range(1, n):
        if hi[b] < lo[b]:
            continue
        for L in range(1, min(band, b) + 1):
            a = b - L
            if hi[a] < lo[a]:
                continue
            c = C[b, L - 1]
            if G[a] + c + lam + H[b] > threshold:
                continue
            k0 = max(lo[b], lo[a] + 1)
            k1 = min(hi[b], hi[a] + 1)
            for k in range(k0, k1 + 1):
                v = val[off[a] + k - 1 - lo[a]] + c
                s = off[b] + k - lo[b]
                if v < val[s]:
                    val[s] = v
                    pred[s] = L
    s = off[n - 1] + n_seg - lo[n - 1]
    best = val[s]
    if best == INF:
        return INF, np.empty(0, np.int64), total
    path = np.empty(n_seg + 1, np.int64)
    b = n - 1
    k = n_seg
    path[k] = b
    while k > 0:
        L = pred[off[b] + k - lo[b]]
        b -= L
        k -= 1
        path[k] = b
    return best, path, total


@njit(cache=True, nogil=True)
def layered(C: np.ndarray, n_seg: int) -> tuple:  # pragma: no cover - compiled
    """The paper's recursion over layers: O(n_seg n band) time, O(n_seg n) back-pointers.

    ``F[k, b]`` is the least cost of reaching ``b`` with exactly ``k`` segments. Kept as the
    reference that the fast solver is checked and benchmarked against.
    """
    n, band = C.shape
    prev = np.full(n, INF)
    cur = np.full(n, INF)
    prev[0] = 0.0
    back = np.zeros((n_seg + 1, n), np.int16)  # L <= band < 32767, checked by the caller
    for k in range(1, n_seg + 1):
        cur[:] = INF
        # reachable b: k <= b <= k * band, and n-1-b <= (n_seg-k) * band
        b0 = max(k, n - 1 - (n_seg - k) * band)
        b1 = min(n - 1, k * band)
        for b in range(b0, b1 + 1):
            best = INF
            bl = 0
            for L in range(1, min(band, b) + 1):
                v = prev[b - L] + C[b, L - 1]
                if v < best:
                    best = v
                    bl = L
            cur[b] = best
            back[k, b] = bl
        prev, cur = cur, prev
    best = prev[n - 1]
    path = np.empty(n_seg + 1, np.int64)
    b = n - 1
    for k in range(n_seg, 0, -1):
        path[k] = b
        b -= back[k, b]
    path[0] = b
    return best, path


@njit(cache=True, nogil=True)
def direct_sse(X: np.ndarray, idx: np.ndarray) -> float:  # pragma: no cover - compiled
    """SSE of the chord interpolation through ``X[idx]``, from the residuals: O(n p)."""
    p = X.shape[1]
    s = 0.0
    for j in range(1, idx.shape[0]):
        a = idx[j - 1]
        b = idx[j]
        L = b - a
        for t in range(a + 1, b):
            w = (t - a) / L
            for d in range(p):
                e = X[t, d] - (X[a, d] + w * (X[b, d] - X[a, d]))
                s += e * e
    return s
