"""Target sequences -> fixed-length vectors for similarity search.

A descriptor is computed from a clip's DPPLA targets (times and positions), never from its
raw samples: the piecewise-linear path through the targets is resampled to a fixed number of
points, positioned at its centroid (optionally scaled to unit size and turned about the
vertical axis to a canonical heading), and joined by its speed profile. Whole clips get one
descriptor; *segments* (windows of consecutive targets of a few fixed durations) get one each,
so that a part of a clip can be found inside a longer one.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from mdb.errors import InvalidInputError
from mdb.targets import AXES, excerpt, path_at

if TYPE_CHECKING:
    from mdb.store import Store

Resample = Literal["time", "arc", "both"]


@dataclass(frozen=True)
class DescriptorOptions:
    """How a target sequence becomes a vector (the defaults are measured: docs/retrieval.md).

    Attributes:
        points: resampled path points (split half/half between time and arc length with
            ``resample="both"``).
        speed_points: samples of the speed profile.
        resample: "time" (uniform in time), "arc" (uniform in path length) or "both".
        scale: divide by the path's RMS radius (size-invariant search).
        rotation: turn about ``vertical`` so the main horizontal direction is +x.
        vertical: the room's vertical axis ("z" in most C3D labs, "y" in BVH).
        speed_weight: weight of the speed profile against the shape.
        duration_weight: metres per unit of log-duration (seconds): the last element, so
            that clips with no shape to speak of (a still wrist) still differ by how long
            they last, while a 20 % change of tempo costs only ~2 mm. 0 leaves it out.
        trim: whole clips are described (and re-ranked) without their still ends
            (:func:`trim_still`); segment windows never are.
        size_weight: with ``scale``: weight of one more element, the log of the RMS radius
            (metres), so that a size-invariant shape still tells a 2 cm from a 20 cm
            movement a little. 0 leaves it out.
    """

    points: int = 16
    speed_points: int = 16
    resample: Resample = "both"
    scale: bool = False
    rotation: bool = False
    vertical: str = "z"
    speed_weight: float = 1.0
    duration_weight: float = 0.01
    trim: bool = False
    size_weight: float = 0.0

    @property
    def dim(self) -> int:
        """Length of the descriptor vector."""
        extra = (1 if self.duration_weight else 0) + (1 if self.scale and self.size_weight else 0)
        return 3 * self.points + self.speed_points + extra


#: Still-end trimming (:func:`trim_still`): a clip's leading (trailing) targets within this
#: fraction of the path's extent (the largest coordinate spread) of its first (last)
#: position are dropped, the path cut where it leaves that ball; at least TRIM_MIN metres,
#: so that sensor noise on a resting wrist (1-2 mm) never counts as motion ...
TRIM_FRACTION = 0.03
TRIM_MIN = 0.002
#: ... and clips whose extent is below TRIM_STILL metres (a wrist at rest) are not trimmed.
TRIM_STILL = 0.01


def stored_options(store: Store) -> DescriptorOptions:
    """The options the descriptors in ``store`` were computed with (the defaults when none
    are recorded yet)."""
    stored = store.descriptor_settings()
    if stored is None:
        return DescriptorOptions()
    stored.setdefault("duration_weight", 0.0)  # recorded before the duration feature
    return DescriptorOptions(**stored)


def keep_options(store: Store, options: DescriptorOptions | None = None) -> DescriptorOptions:
    """Record ``options`` (default: mdb's defaults) in ``store`` unless options are recorded
    already, and return the options in force there."""
    store.keep_descriptor_settings(asdict(options or DescriptorOptions()))
    return stored_options(store)


def settings_of(options: DescriptorOptions) -> dict[str, object]:
    """``options`` as the plain data the store records."""
    return asdict(options)


#: Segment window durations, seconds.
SEGMENT_DURATIONS = (1.0, 2.0, 4.0)
#: Consecutive windows of one duration start this fraction of a window apart (in targets).
SEGMENT_STEP = 0.25


def describe(
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    options: DescriptorOptions | None = None,
    *,
    turn: float = 0.0,
) -> NDArray[np.float32]:
    """The descriptor of one target sequence.

    Args:
        times: ``(K,)`` target times, seconds, increasing.
        coords: ``(K, p)`` target positions, metres; the first point (3 columns) is used.
        options: see :class:`DescriptorOptions`.
        turn: with ``rotation``: radians to turn the path about the vertical axis after the
            canonical heading (the query side of a multi-heading search; stored descriptors
            use 0).

    Returns:
        ``(options.dim,)`` float32.
    """
    opt = options or DescriptorOptions()
    times = np.asarray(times, dtype=np.float64)
    X = np.asarray(coords, dtype=np.float64)[:, :3]
    if X.ndim != 2 or X.shape[1] != 3 or len(times) != len(X) or len(X) < 2:
        raise InvalidInputError("a descriptor needs at least 2 targets with 3-D positions")
    duration = float(times[-1] - times[0])
    if not duration > 0:
        raise InvalidInputError("a descriptor needs targets spanning a positive time")
    n_time, n_arc = {
        "time": (opt.points, 0),
        "arc": (0, opt.points),
        "both": (opt.points - opt.points // 2, opt.points // 2),
    }[opt.resample]
    shape = []
    if n_time:
        shape.append(path_at(times, X, np.linspace(times[0], times[-1], n_time)))
    if n_arc:
        seg = np.linalg.norm(np.diff(X, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        if arc[-1] > 0:
            keep = np.concatenate([[True], seg > 0])  # arc length must increase strictly
            shape.append(path_at(arc[keep], X[keep], np.linspace(0, arc[-1], n_arc)))
        else:
            shape.append(np.repeat(X[:1], n_arc, axis=0))
    P, radius = normalise(np.vstack(shape), opt, turn=turn)
    # speed of the piecewise-linear path, sampled at the middles of equal time slices: in
    # metres per slice, the same unit and size as the shape (scaled with it)
    edges = np.linspace(times[0], times[-1], opt.speed_points + 1)
    speed = np.linalg.norm(np.diff(path_at(times, X, edges), axis=0), axis=1) / radius
    parts = [P.ravel(), opt.speed_weight * speed]
    if opt.duration_weight:
        parts.append([opt.duration_weight * math.log(duration)])
    if opt.scale and opt.size_weight:
        parts.append([opt.size_weight * math.log(max(radius, 1e-6))])
    vec = np.concatenate(parts)
    return vec.astype(np.float32)


def still_span(times: NDArray[np.float64], coords: NDArray[np.float64]) -> tuple[float, float]:
    """The span ``(start, end)`` seconds of a target path without its still ends.

    The path (piecewise linear through the targets ``(K, 3+)`` at ``times (K,)``) starts
    where it first leaves a ball around its first position and ends where it last enters
    one around its last, of radius ``max(TRIM_MIN, TRIM_FRACTION x extent)``; a clip with an
    extent below TRIM_STILL keeps its whole span. Working on the path, not on samples, makes
    the cut independent of the sample rate and of noise inside the ball.
    """
    X = np.asarray(coords, dtype=np.float64)[:, :3]
    t = np.asarray(times, dtype=np.float64)
    extent = float(np.max(np.ptp(X, axis=0))) if len(X) else 0.0
    if len(X) < 3 or extent < TRIM_STILL:
        return float(t[0]), float(t[-1])
    r = max(TRIM_MIN, TRIM_FRACTION * extent)
    start = _leave_time(t, X, r)
    end = -_leave_time(-t[::-1], X[::-1], r)
    if not end > start:
        return float(t[0]), float(t[-1])
    return start, end


def _leave_time(t: NDArray[np.float64], X: NDArray[np.float64], r: float) -> float:
    """The time the path through ``(t, X)`` first leaves the ball of radius ``r`` around
    ``X[0]`` (``t[0]`` if it never does)."""
    d = np.linalg.norm(X - X[0], axis=1)
    out = np.nonzero(d > r)[0]
    if len(out) == 0:
        return float(t[0])
    i = int(out[0])
    a, b = X[i - 1] - X[0], X[i] - X[i - 1]
    # |a + f b| = r, the root in [0, 1] (|a| <= r < |a + b|)
    bb, ab, aa = float(b @ b), float(a @ b), float(a @ a)
    f = (-ab + math.sqrt(max(ab * ab - bb * (aa - r * r), 0.0))) / bb if bb > 0 else 0.0
    f = min(max(f, 0.0), 1.0)
    return float(t[i - 1] + f * (t[i] - t[i - 1]))


def trim_still(
    times: NDArray[np.float64], coords: NDArray[np.float64], options: DescriptorOptions
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The targets of :func:`still_span` (with ``options.trim``; else unchanged)."""
    if not options.trim:
        return times, coords
    start, end = still_span(times, coords)
    if start <= times[0] and end >= times[-1]:
        return times, coords
    return excerpt(times, coords, start, end)


def describe_clip(
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    options: DescriptorOptions | None = None,
) -> tuple[NDArray[np.float32], float, float]:
    """The whole-clip descriptor (still ends trimmed with ``options.trim``) and its span
    ``(start, end)`` in seconds."""
    opt = options or DescriptorOptions()
    t, c = trim_still(times, coords, opt)
    return describe(t, c, opt), float(t[0]), float(t[-1])


def normalise(
    P: NDArray[np.float64], options: DescriptorOptions | None = None, *, turn: float = 0.0
) -> tuple[NDArray[np.float64], float]:
    """Remove what should not count from path points ``P (m, 3)``: the position (always),
    the heading about the vertical axis (``rotation``; then turned by ``turn`` radians) and
    the size (``scale``).

    Returns:
        The normalised points, and the factor they were divided by (1 without ``scale``).
    """
    opt = options or DescriptorOptions()
    P = P - P.mean(axis=0)
    if opt.rotation:
        P = _canonical_heading(P, AXES[opt.vertical], turn)
    radius = 1.0
    if opt.scale:
        rms = math.sqrt(float(np.mean(np.sum(P**2, axis=1))))
        if rms > 0:
            radius = rms
            P = P / radius
    return P, radius


def _canonical_heading(P: NDArray[np.float64], up: int, turn: float = 0.0) -> NDArray[np.float64]:
    """Turn ``P`` about axis ``up`` so that its main horizontal direction is +x (then on by
    ``turn`` radians)."""
    h = [a for a in range(3) if a != up]
    H = P[:, h]
    cov = H.T @ H
    w, v = np.linalg.eigh(cov)
    main = v[:, np.argmax(w)]
    proj = H @ main
    if np.sum(proj**3) < 0:  # fix the sign by the skew along the main direction
        main = -main
    c, s = main
    R = np.array([[c, s], [-s, c]])
    if turn:
        ct, st = math.cos(turn), math.sin(turn)
        R = np.array([[ct, -st], [st, ct]]) @ R
    out = P.copy()
    out[:, h] = H @ R.T
    return out


@dataclass(frozen=True)
class Segment:
    """A window of consecutive targets: target indices ``[first, last]`` and times (s)."""

    first: int
    last: int
    start: float
    end: float
    duration_class: float


def segments(times: NDArray[np.float64]) -> list[Segment]:
    """The segment windows of a target sequence, for every duration in SEGMENT_DURATIONS.

    A window starts at a target and ends at the first target at least the duration later;
    consecutive windows of one duration start ``SEGMENT_STEP`` of a window apart. Clips
    shorter than a duration get no window of it.
    """
    out: list[Segment] = []
    K = len(times)
    for d in SEGMENT_DURATIONS:
        if times[-1] - times[0] < d:
            continue
        ends = np.searchsorted(times, times + d, side="left")
        valid = np.nonzero(ends < K)[0]
        if len(valid) == 0:
            continue
        span = max(1, int(np.median(ends[valid] - valid)))
        step = max(1, int(round(span * SEGMENT_STEP)))
        for i in valid[::step]:
            j = int(ends[i])
            out.append(Segment(int(i), j, float(times[i]), float(times[j]), d))
    return out


#: Points of a clip descriptor's re-rank path (``mdb.retrieval.rerank.POINTS``): 64, as
#: many as the DTW baseline of docs/retrieval.md (32 until 2026-12-22: 64 raised P@4 on the
#: development sets' Bandai-Namco halves, "Labelled motions").
PATH_POINTS = 64


def span_path(
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    start: float,
    end: float,
    points: int = PATH_POINTS,
) -> NDArray[np.float32]:
    """The path the whole-clip re-rank compares: ``(points, 3)`` float32, metres.

    The piecewise-linear path through ``(times (K,), coords (K, p))`` (its first three
    coordinates) at ``points`` times uniformly over ``[start, end]`` (s), centred on its mean;
    the same as ``mdb.retrieval._dtw_kernel.span_paths_kernel`` (the reference in the tests),
    in numpy so that ingest needs no compiled kernel for it.
    """
    t = np.asarray(times, dtype=np.float64)
    X = np.asarray(coords, dtype=np.float64)[:, :3]
    if len(t) < 2:
        P = np.repeat(X[:1], points, axis=0)
    else:
        P = path_at(t, X, start + (end - start) * np.arange(points) / (points - 1))
    return (P - P.mean(axis=0)).astype(np.float32)


@dataclass(frozen=True, eq=False)
class Descriptor:
    """One vector of a track: the whole clip (``duration`` None) or a segment window;
    ``path``: a clip descriptor's re-rank path (:func:`span_path` over its span), None for
    segments."""

    kind: Literal["clip", "segment"]
    duration: float | None
    start: float
    end: float
    vector: NDArray[np.float32]
    path: NDArray[np.float32] | None = None


def track_descriptors(
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    options: DescriptorOptions | None = None,
) -> list[Descriptor]:
    """The clip descriptor and every segment descriptor of a target sequence.

    Args:
        times: ``(K,)`` target times, seconds.
        coords: ``(K, p)`` target positions, metres.
    """
    opt = options or DescriptorOptions()
    t, c = trim_still(times, coords, opt)  # describe_clip's span
    # nothing trimmed: the clip is one more window of the batch (else described apart,
    # first, so that input describe refuses fails as it always did)
    whole = t is times and c is coords and len(times) >= 2
    clip = None if whole else describe(t, c, opt)
    segs = segments(times)
    first = [s.first for s in segs] + ([0] if whole else [])
    last = [s.last for s in segs] + ([len(times) - 1] if whole else [])
    vectors = describe_windows(times, coords, np.array(first), np.array(last), opt)
    vec = vectors[-1] if clip is None else clip
    start, end = float(t[0]), float(t[-1])
    out = [Descriptor("clip", None, start, end, vec, span_path(times, coords, start, end))]
    for s, v in zip(segs, vectors, strict=False):
        out.append(Descriptor("segment", s.duration_class, s.start, s.end, v))
    return out


#: :func:`describe_windows` works on this many (window, target) cells at a time.
WINDOW_CELLS = 1 << 16


def describe_windows(
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    first: NDArray[np.int64],
    last: NDArray[np.int64],
    options: DescriptorOptions | None = None,
) -> NDArray[np.float32]:
    """The descriptors of many windows of one target sequence at once: row ``w`` is
    ``describe(times[first[w]:last[w] + 1], coords[first[w]:last[w] + 1], options)``, bit
    for bit, computed with numpy over the stacked windows (padded to the longest) instead
    of one call per window.

    Every step is the same floating-point operation on the same numbers as in
    :func:`describe`: ``np.linspace``'s arithmetic row by row, ``np.interp``'s (the
    interval starts at the window's last target at or before the query time), each
    window's own cumulative arc length, and the same numpy reductions and BLAS/LAPACK calls
    on the stacked windows; with ``rotation``, a window whose heading sign is within
    rounding of 0 is turned by :func:`_canonical_heading` itself
    (``tests/test_descriptors.py`` checks all of it against :func:`describe`). Input
    :func:`describe` would refuse, times that decrease, and values that are not finite go
    window by window through :func:`describe`.

    Args:
        times: ``(K,)`` target times, seconds, increasing.
        coords: ``(K, p)`` target positions, metres; the first point (3 columns) is used.
        first, last: ``(W,)`` each window's first and last target index (inclusive).

    Returns:
        ``(W, options.dim)`` float32.
    """
    opt = options or DescriptorOptions()
    times = np.asarray(times, dtype=np.float64)
    coords = np.asarray(coords, dtype=np.float64)
    first = np.asarray(first, dtype=np.int64)
    last = np.asarray(last, dtype=np.int64)
    W = len(first)
    if W == 0:
        return np.zeros((0, opt.dim), dtype=np.float32)
    if not (
        times.ndim == 1
        and coords.ndim == 2
        and coords.shape[1] >= 3
        and len(times) == len(coords)
        and first.shape == last.shape == (W,)
        and np.all(first >= 0)
        and np.all(last < len(times))
        and np.all(last > first)
        and np.all(times[last] - times[first] > 0)
        and np.all(np.isfinite(times))
        and np.all(times[1:] >= times[:-1])
        and np.all(np.isfinite(coords[:, :3]))
    ):
        return np.stack(
            [
                describe(times[i : j + 1], coords[i : j + 1], opt)
                for i, j in zip(first, last, strict=True)
            ]
        )
    X = coords[:, :3]
    out = np.empty((W, opt.dim), dtype=np.float32)
    lengths = last - first + 1
    w = 0
    while w < W:  # chunks of consecutive windows, so that the padded arrays stay small
        n = max(1, WINDOW_CELLS // int(lengths[w]))
        end = w + n
        while end > w + 1 and int(lengths[w:end].max()) * (end - w) > WINDOW_CELLS:
            end = w + max(1, (end - w) // 2)
        out[w:end] = _describe_chunk(times, X, first[w:end], last[w:end], opt)
        w = end
    return out


def _describe_chunk(
    times: NDArray[np.float64],
    X: NDArray[np.float64],
    first: NDArray[np.int64],
    last: NDArray[np.int64],
    opt: DescriptorOptions,
) -> NDArray[np.float32]:
    """:func:`describe_windows` on valid input, all windows at once."""
    W = len(first)
    lengths = last - first + 1
    t0, t1 = times[first], times[last]
    n_time, n_arc = {
        "time": (opt.points, 0),
        "arc": (0, opt.points),
        "both": (opt.points - opt.points // 2, opt.points // 2),
    }[opt.resample]
    # the time samples of the shape and the speed profile's edges: one interpolation, on
    # the track's own arrays (the last target at or before each time, within its window)
    edges = _linspace_rows(t0, t1, opt.speed_points + 1)
    q = np.concatenate([_linspace_rows(t0, t1, n_time), edges], axis=1) if n_time else edges
    at = np.minimum(np.searchsorted(times, q, side="right") - 1, last[:, None]) - first[:, None]
    by_time = _interp_rows(times, X, first, lengths, q, at)
    shape = [by_time[:, :n_time]] if n_time else []
    if n_arc:
        # each window's arc length from its own first target (describe's cumsum), padded
        width = int(lengths.max())
        k = np.arange(width)
        inside = k[None, :] < lengths[:, None]
        seg = np.linalg.norm(np.diff(X, axis=0), axis=1)
        ks = np.minimum(first[:, None] + k[None, :-1], len(seg) - 1)
        seg_w = np.where(inside[:, 1:], seg[ks], 0.0)
        arc = np.concatenate([np.zeros((W, 1)), np.cumsum(seg_w, axis=1)], axis=1)
        total = arc[np.arange(W), lengths - 1]
        keep = np.concatenate([np.ones((W, 1), dtype=bool), seg_w > 0], axis=1) & inside
        # the kept targets (arc[keep], X[keep] in describe) moved to the front of each row
        rows, cols = np.nonzero(keep)
        slot = np.cumsum(keep, axis=1)[rows, cols] - 1
        A = np.full((W, width), np.inf)
        A[rows, slot] = arc[rows, cols]
        PA = np.zeros((W, width, 3))
        PA[rows, slot] = X[first[rows] + cols]
        qa = _linspace_rows(np.zeros(W), total, n_arc)
        at = np.sum(A[:, None, :] <= qa[:, :, None], axis=2) - 1
        base = np.arange(W) * width
        by_arc = _interp_rows(A.ravel(), PA.reshape(-1, 3), base, keep.sum(axis=1), qa, at)
        still = ~(total > 0)
        by_arc[still] = X[first[still]][:, None, :]
        shape.append(by_arc)
    P, radius = _normalise_rows(np.concatenate(shape, axis=1), opt)
    speed = np.linalg.norm(np.diff(by_time[:, n_time:], axis=1), axis=2) / radius[:, None]
    parts = [P.reshape(W, -1), opt.speed_weight * speed]
    if opt.duration_weight:
        logs = [math.log(d) for d in (t1 - t0).tolist()]
        parts.append(opt.duration_weight * np.array(logs)[:, None])
    if opt.scale and opt.size_weight:
        logs = [math.log(max(r, 1e-6)) for r in radius.tolist()]
        parts.append(opt.size_weight * np.array(logs)[:, None])
    return np.concatenate(parts, axis=1).astype(np.float32)


def _linspace_rows(
    start: NDArray[np.float64], stop: NDArray[np.float64], num: int
) -> NDArray[np.float64]:
    """``np.linspace(start[w], stop[w], num)`` for every row ``w``: ``(W, num)``, with the
    arithmetic numpy uses for each (its denormal step rule row by row)."""
    y = np.arange(num, dtype=np.float64)[None, :]
    delta = (stop - start)[:, None]
    div = num - 1
    if div > 0:
        step = delta / div
        y = np.where(step == 0, (y / div) * delta, y * step)
    else:
        y = y * delta
    y = y + start[:, None]
    if num > 1:
        y[:, -1] = stop
    return y


def _interp_rows(
    xp: NDArray[np.float64],
    fp: NDArray[np.float64],
    base: NDArray[np.int64],
    n: NDArray[np.int64],
    x: NDArray[np.float64],
    j: NDArray[np.int64],
) -> NDArray[np.float64]:
    """``np.interp(x[w], xp[b:b + n[w]], fp[b:b + n[w], d])`` (``b = base[w]``) for every
    row ``w`` and column ``d``: ``(W, Q, p)``, by numpy's rules: the interval starts at
    ``b + j``, ``j`` being the last of those ``xp`` at or before ``x`` (-1 if none); an end,
    or an exact hit, is that point's value; and numpy's NaN fall-backs.

    ``xp (N,)`` is non-decreasing on each row's span, ``fp (N, p)``; ``x``, ``j (W, Q)``.
    """
    g = base[:, None] + np.clip(j, 0, np.maximum(n - 2, 0)[:, None])
    x0, x1 = xp[g], xp[g + 1]
    f0, f1 = fp[g], fp[g + 1]
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        slope = (f1 - f0) / (x1 - x0)[:, :, None]
        y = slope * (x - x0)[:, :, None] + f0
        bad = np.isnan(y)
        if bad.any():
            y = np.where(bad, slope * (x - x1)[:, :, None] + f1, y)
            y = np.where(np.isnan(y) & (f0 == f1), f0, y)
    y = np.where((x0 == x)[:, :, None], f0, y)
    y = np.where((j < 0)[:, :, None], fp[base][:, None, :], y)
    high = j >= (n - 1)[:, None]
    return np.where(high[:, :, None], fp[base + n - 1][:, None, :], y)


def _normalise_rows(
    P: NDArray[np.float64], opt: DescriptorOptions
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`normalise` of every ``P[w] (m, 3)`` (``turn`` 0): the points and the radii."""
    P = P - P.mean(axis=1, keepdims=True)
    if opt.rotation:
        P = _canonical_heading_rows(P, AXES[opt.vertical])
    radius = np.ones(len(P))
    if opt.scale:
        rms = np.sqrt(np.mean(np.sum(P**2, axis=2), axis=1))
        radius = np.where(rms > 0, rms, 1.0)
        P = P / radius[:, None, None]
    return P, radius


def _canonical_heading_rows(P: NDArray[np.float64], up: int) -> NDArray[np.float64]:
    """:func:`_canonical_heading` of every ``P[w] (m, 3)`` (``turn`` 0)."""
    h = [a for a in range(3) if a != up]
    H = P[:, :, h]
    cov = np.swapaxes(H, 1, 2) @ H
    w, v = np.linalg.eigh(cov)
    main = v[np.arange(len(P)), :, np.argmax(w, axis=1)]  # (W, 2)
    # the skew's dot products may be rounded otherwise than in _canonical_heading (another
    # BLAS kernel): by at most ~30 eps x sum |H_k|^3, so only a skew that close to 0 can
    # have another sign there; those rows are turned by _canonical_heading itself
    skew = np.sum((H @ main[:, :, None])[:, :, 0] ** 3, axis=1)
    unsure = np.abs(skew) <= 1e-10 * np.sum(np.sum(H**2, axis=2) ** 1.5, axis=1)
    main = np.where((skew < 0)[:, None], -main, main)
    c, s = main[:, 0], main[:, 1]
    R = np.stack([np.stack([c, s], axis=1), np.stack([-s, c], axis=1)], axis=1)  # (W, 2, 2)
    out = P.copy()
    out[:, :, h] = H @ np.swapaxes(R, 1, 2)
    for i in np.nonzero(unsure)[0]:
        out[i] = _canonical_heading(P[i], up)
    return out
