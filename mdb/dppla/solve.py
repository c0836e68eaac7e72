"""``approximate``: the exact DPPLA optimum, fast.

The problem: choose K of the n samples of ``X`` (first and last included, consecutive targets
at most ``band`` samples apart) so that the time-linear interpolation through them has the
least squared error to ``X``. See ``docs/dppla.md`` for the method and why it is exact.
"""

from __future__ import annotations

import math
import sys
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mdb.dppla.approximation import Approximation, squared_error
from mdb.errors import InfeasibleError, InvalidInputError

BandArg = int | Literal["auto"] | None

#: In tolerance mode with the paper's band, the band search starts from this many samples.
TOLERANCE_BAND_CAP = 64
#: ``band="auto"`` widens the paper's band by this factor (see docs/dppla.md for the data).
AUTO_BAND_FACTOR = 2
#: The restricted exact recursion gives up above this many (node, count) states per sample.
MAX_STATES_PER_SAMPLE = 256
#: While the compiled kernels are not loaded, problems of at most this much work are solved
#: in numpy by :mod:`mdb.dppla.small` instead of paying numba's start-up (~1.1 s). The work is
#: counted in elements of a layer step (a few ns each): ``n band`` per layer of the layered
#: recursion plus ``_LAYER_OVERHEAD`` for its numpy calls, and ``4 n band p`` for the cost
#: table. Measured: at most about 3.5 ms (docs/dppla.md).
SMALL_MAX_WORK = 1_200_000
_LAYER_OVERHEAD = 5_000
#: The module whose presence in ``sys.modules`` means numba's start-up is already paid.
_KERNELS = "mdb.dppla._kernels"


def _small(layers: int, shape: tuple[int, ...], band: int) -> bool:
    """Whether a problem of ``layers`` layers over ``(n, p)`` samples goes to numpy: it is
    small, and numba is not loaded (once it is, the compiled solver is the faster)."""
    n, p = shape
    work = layers * (n * band + _LAYER_OVERHEAD) + 4 * n * band * p
    return work <= SMALL_MAX_WORK and _KERNELS not in sys.modules


def approximate(
    X: ArrayLike,
    *,
    n_targets: int | None = None,
    rate: float | None = None,
    tolerance: float | None = None,
    band: BandArg = None,
    window: int | None = None,
) -> Approximation:
    """The exact DPPLA approximation of a trajectory.

    Args:
        X: ``(n, p)`` samples, any units (a track is in metres), any ``p >= 1``.
        n_targets: K, the number of targets, ``2 <= K <= n``.
        rate: compression rate in ``[0, 1)``; K = ``round((1 - rate) * n)``, at least 2.
        tolerance: the fewest targets whose RMS error is ``<= tolerance`` (X's units).
        band: the longest segment, in samples. ``None``: the paper's
            ``ceil(2 (n - 1) / (K - 1))``. ``"auto"``: that band widened by
            ``AUTO_BAND_FACTOR`` (lower error at some speed cost). An int: exactly that.
        window: if given, the paper's windowed variant: independent windows of ``window``
            samples that share their boundary samples as targets, each solved exactly.

    Exactly one of ``n_targets``, ``rate`` and ``tolerance`` is given.

    Returns:
        The optimal :class:`Approximation` for the given K (or tolerance) and band.

    Raises:
        InvalidInputError: NaN or inf, fewer than 2 samples, a non-2-D array, or an option
            out of range; :class:`InfeasibleError` when the band is too short for K.
    """
    Xa = validate(X)
    n = Xa.shape[0]
    given = [v is not None for v in (n_targets, rate, tolerance)]
    if sum(given) != 1:
        raise InvalidInputError("give exactly one of n_targets, rate and tolerance")
    _check_band_arg(band)
    if window is not None:
        return _windowed(Xa, n_targets, rate, tolerance, band, window)
    Xc = Xa - Xa.mean(axis=0)
    if tolerance is not None:
        return _solve_tolerance(Xa, Xc, _check_tolerance(tolerance), band)
    K = resolve_n_targets(n, n_targets=n_targets, rate=rate)
    B = resolve_band(n, K, band)
    return _solve_k(Xa, Xc, K, B)


def resolve_n_targets(n: int, *, n_targets: int | None = None, rate: float | None = None) -> int:
    """K from either ``n_targets`` (checked) or ``rate`` (``round((1 - rate) n)``, >= 2)."""
    if n_targets is not None:
        if isinstance(n_targets, bool) or not isinstance(n_targets, int | np.integer):
            raise InvalidInputError(f"n_targets must be an integer; got {n_targets!r}")
        if not 2 <= n_targets <= n:
            raise InvalidInputError(f"n_targets must be between 2 and n={n}; got {n_targets}")
        return int(n_targets)
    if rate is None:
        raise InvalidInputError("give n_targets or rate")
    r = float(rate)
    if not (0.0 <= r < 1.0):
        raise InvalidInputError(f"rate must be in [0, 1); got {rate!r}")
    return min(n, max(2, round((1.0 - r) * n)))


def paper_band(n: int, K: int) -> int:
    """The paper's band, ``ceil(2 (n - 1) / (K - 1))`` samples, at most ``n - 1``."""
    return max(1, min(n - 1, math.ceil(2 * (n - 1) / (K - 1))))


def resolve_band(n: int, K: int, band: BandArg) -> int:
    """The band in samples for K targets over n samples; checks feasibility."""
    if band is None:
        B = paper_band(n, K)
    elif band == "auto":
        B = min(n - 1, AUTO_BAND_FACTOR * paper_band(n, K))
    else:
        B = min(int(band), n - 1)
    smallest = math.ceil((n - 1) / (K - 1))
    if smallest > B:
        raise InfeasibleError(
            f"band {band} is too short for {K} targets over {n} samples; "
            f"the smallest feasible band is {smallest}"
        )
    return B


def validate(X: ArrayLike) -> NDArray[np.float64]:
    """``X`` as an ``(n, p)`` float64 array of finite values, or an InvalidInputError."""
    try:
        Xa = np.asarray(X, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"X must be a numeric (n, p) array: {exc}") from None
    if Xa.ndim != 2:
        raise InvalidInputError(
            f"X must be a 2-D array of shape (n_samples, n_dims); got shape {Xa.shape}"
        )
    n, p = Xa.shape
    if n < 2:
        raise InvalidInputError(f"X needs at least 2 samples; got {n}")
    if p < 1:
        raise InvalidInputError("X needs at least 1 column; got 0")
    finite = np.isfinite(Xa)
    if not finite.all():
        i = int(np.argmin(finite.all(axis=1)))
        raise InvalidInputError(
            f"X contains NaN or inf (first at sample {i}); fill or split gaps first"
        )
    return Xa


def _check_band_arg(band: BandArg) -> None:
    if band is None or band == "auto":
        return
    if isinstance(band, bool) or not isinstance(band, int | np.integer) or band < 1:
        raise InvalidInputError(f"band must be a positive integer, None or 'auto'; got {band!r}")


def _check_tolerance(tolerance: float) -> float:
    tol = float(tolerance)
    if not tol >= 0.0 or math.isinf(tol):
        raise InvalidInputError(f"tolerance must be a finite number >= 0; got {tolerance!r}")
    return tol


def _solve_k(X: NDArray[np.float64], Xc: NDArray[np.float64], K: int, band: int) -> Approximation:
    if _small(K - 1, X.shape, band):
        from mdb.dppla import small

        idx = small.exact(small.cost_table(Xc, band), K - 1)
        return Approximation(idx, X[idx], X.shape[0], small.direct_sse(X, idx), band, "small")
    from mdb.dppla import _kernels as kr

    C = kr.cost_table(Xc, band)
    idx, solver = _Search(C).exact(K - 1)
    return Approximation(idx, X[idx], X.shape[0], float(kr.direct_sse(X, idx)), band, solver)


Vertex = tuple[int, float, NDArray[np.int64]]  # (segments, least cost, targets)


class _Search:
    """Exact searches over one cost table: for a segment count, or for a tolerance.

    The penalised recursion ``min cost + lam * segments`` is exact for the segment count it
    returns: each answer is a vertex of the lower convex hull of (segments, least cost). The
    search brackets the wanted count between two vertices and takes Newton steps on ``lam``
    (the slope between them); a count that no ``lam`` yields is solved by the restricted
    recursion.
    """

    def __init__(self, C: NDArray[np.float64]) -> None:
        from mdb.dppla import _kernels as kr

        self.kr = kr
        self.C = C
        self.n = C.shape[0]
        self.left: Vertex | None = None  # fewer segments than wanted
        all_ = np.arange(self.n, dtype=np.int64)
        self.right: Vertex = (self.n - 1, 0.0, all_)  # more segments than wanted
        self.lam = 0.0
        self.G: NDArray[np.float64] | None = None

    def _fewest(self) -> Vertex:
        cost, back = self.kr.fewest(self.C)
        path = self.kr.path_from_back(back)
        return len(path) - 1, float(cost), path

    def _vertex(self, lam: float) -> Vertex:
        self.lam = lam
        G, cnt, back = self.kr.penalized(self.C, lam)
        self.G = G
        path = self.kr.path_from_back(back)
        return int(cnt[-1]), float(self.kr.path_cost(self.C, path)), path

    def _newton(self) -> Vertex | None:
        """One Newton step between the brackets; None when the hull has no vertex inside."""
        if self.left is None:
            self.left = self._fewest()
        (mL, cL, _), (mR, cR, _) = self.left, self.right
        vertex = self._vertex((cL - cR) / (mR - mL))
        return vertex if mL < vertex[0] < mR else None

    def _place(self, vertex: Vertex, on_left: bool) -> None:
        m = vertex[0]
        if on_left and (self.left is None or m > self.left[0]):
            self.left = vertex
        elif not on_left and m < self.right[0]:
            self.right = vertex

    def _guesses(self, m: int) -> Vertex | None:
        """Two cheap steps that bring the bracket close to ``m`` before Newton's.

        For a smooth path the least cost falls about as ``m**-4``, so ``lam ~ 4 F(m) / m``
        with ``F`` estimated from the chords of the mean length; the count then scales
        roughly as ``lam**(-1/3)`` between the two extremes of smooth and noisy input.
        """
        L = max(1, min(self.C.shape[1], round((self.n - 1) / m)))
        lam = 4.0 * float(np.mean(self.C[L:, L - 1])) if self.n > L else 0.0
        for _ in range(2):
            if not lam > 0.0:
                return None
            vertex = self._vertex(lam)
            if vertex[0] == m:
                return vertex
            self._place(vertex, vertex[0] < m)
            lam *= (max(vertex[0], 1) / m) ** 3
        return None

    def exact(self, m: int) -> tuple[NDArray[np.int64], str]:
        """Optimal targets for exactly ``m`` segments."""
        if m == self.right[0]:
            return self.right[2], "all"
        fewest = math.ceil((self.n - 1) / self.C.shape[1])
        if m == fewest:
            return self._fewest()[2], "fewest"
        hit = self._guesses(m)
        if hit is not None:
            return hit[2], "lagrangian"
        while (vertex := self._newton()) is not None:
            if vertex[0] == m:
                return vertex[2], "lagrangian"
            self._place(vertex, vertex[0] < m)
        return self.restricted(m), "restricted"

    def restricted(self, m: int) -> NDArray[np.int64]:
        """Exact optimum for ``m`` segments, between the two brackets, at the current lam."""
        kr, C, lam = self.kr, self.C, self.lam
        if self.left is None:
            self.left = self._fewest()
        if self.G is None:
            self.G = kr.penalized(C, lam)[0]
        H = kr.penalized_backward(C, lam)
        candidates = [kr.greedy_remove(C, self.right[2], m + 1)]
        candidates.append(kr.greedy_insert(C, self.left[2], m + 1))
        feasible = [c for c in candidates if len(c) == m + 1]
        upper = min(feasible, key=lambda c: kr.path_cost(C, c))
        ub = float(kr.path_cost(C, upper))
        threshold = ub + lam * m
        slack = 1e-9 * max(abs(ub), abs(lam * m), abs(float(self.G[-1]))) + 1e-300
        cost, path, states = kr.restricted(
            C, lam, self.G, H, m, threshold + slack, MAX_STATES_PER_SAMPLE * self.n
        )
        if states < 0:
            # Too many near-optimal states to hold: the layered recursion is exact too.
            cost, path = kr.layered(C, m)
        if not cost <= ub:
            return upper
        return path

    def fewest_within(self, threshold: float) -> tuple[NDArray[np.int64], str]:
        """Optimal targets for the fewest segments whose least cost is ``<= threshold``."""
        left = self.left = self._fewest()
        if left[1] <= threshold:
            return left[2], "fewest"
        while (vertex := self._newton()) is not None:
            self._place(vertex, vertex[1] > threshold)
        (mL, cL, _), (mR, cR, pathR) = self.left or left, self.right
        # Below the hull no count can do better: start at its first count under threshold.
        m0 = mL + math.ceil((cL - threshold) * (mR - mL) / (cL - cR) - 1e-9)
        for m in range(max(m0, mL + 1), mR):
            path = self.restricted(m)
            if self.kr.path_cost(self.C, path) <= threshold:
                return path, "restricted"
        return pathR, "lagrangian" if mR < self.n - 1 else "all"


def _solve_tolerance(
    X: NDArray[np.float64], Xc: NDArray[np.float64], tol: float, band: BandArg
) -> Approximation:
    n = X.shape[0]
    scale = float(np.abs(Xc).max())
    # Chord errors from the table carry rounding of about eps * band * scale**2 each: a
    # tolerance of 0 means "exact to that rounding" (a few 1e-7 of the data's extent).
    rounding = 64 * np.finfo(float).eps * n * scale**2
    # With the paper's band, which depends on K, iterate K = fewest(band), band = paper(K)
    # from a cap: each K is a lower bound on the answer, so the fixed point is the fewest.
    B = min(band, n - 1) if isinstance(band, int) else min(n - 1, TOLERANCE_BAND_CAP)
    # Up to n - 1 layers at the first band, and the band only shrinks.
    use_small = _small(n - 1, X.shape, B)
    while True:
        threshold = n * tol * tol + rounding * B
        if use_small:
            from mdb.dppla import small

            idx, solver = small.fewest_within(small.cost_table(Xc, B), threshold), "small"
        else:
            from mdb.dppla import _kernels as kr

            idx, solver = _Search(kr.cost_table(Xc, B)).fewest_within(threshold)
        K = len(idx)
        want = paper_band(n, K)
        if band == "auto":
            want = min(n - 1, AUTO_BAND_FACTOR * want)
        if isinstance(band, int) or want >= B:
            break
        B = want
    sse = small.direct_sse(X, idx) if use_small else float(kr.direct_sse(X, idx))
    return Approximation(idx, X[idx], n, sse, B, solver)


def _windowed(
    X: NDArray[np.float64],
    n_targets: int | None,
    rate: float | None,
    tolerance: float | None,
    band: BandArg,
    window: int,
) -> Approximation:
    n = X.shape[0]
    if isinstance(window, bool) or not isinstance(window, int | np.integer) or window < 2:
        raise InvalidInputError(f"window must be an integer >= 2; got {window!r}")
    starts = list(range(0, n - 1, window - 1))
    bounds = [(s, min(s + window - 1, n - 1)) for s in starts]
    if len(bounds) > 1 and bounds[-1][1] - bounds[-1][0] < 2:  # fold a sliver into its neighbour
        last = bounds.pop()
        bounds[-1] = (bounds[-1][0], last[1])
    segs = [0] * len(bounds)
    if n_targets is not None:
        K = resolve_n_targets(n, n_targets=n_targets)
        segs = _allocate(K - 1, [b - a for a, b in bounds])
    elif rate is not None:
        resolve_n_targets(n, rate=rate)  # validates the rate before any window runs

    def solve(a: int, b: int, m: int) -> Approximation:
        part = X[a : b + 1]
        if n_targets is not None:
            return approximate(part, n_targets=m + 1, band=band)
        if rate is not None:
            return approximate(part, rate=rate, band=band)
        return approximate(part, tolerance=tolerance, band=band)

    parts = [solve(a, b, m) for (a, b), m in zip(bounds, segs, strict=True)]
    idx = np.unique(
        np.concatenate([p.indices + a for (a, _), p in zip(bounds, parts, strict=True)])
    )
    B = max(p.band for p in parts)
    return Approximation(idx, X[idx], n, squared_error(X, idx), B, "windowed")


def _allocate(total: int, lengths: list[int]) -> list[int]:
    """Split ``total`` segments over windows in proportion to length, each in [1, length]."""
    if not len(lengths) <= total <= sum(lengths):
        raise InvalidInputError(f"{total + 1} targets cannot be spread over {len(lengths)} windows")
    share = np.array(lengths, float) * total / sum(lengths)
    segs = np.clip(np.floor(share).astype(int), 1, lengths)
    order = np.argsort(-(share - np.floor(share)))
    i = 0
    while segs.sum() != total:
        j = order[i % len(order)]
        if segs.sum() < total and segs[j] < lengths[j]:
            segs[j] += 1
        elif segs.sum() > total and segs[j] > 1:
            segs[j] -= 1
        i += 1
    return [int(s) for s in segs]
