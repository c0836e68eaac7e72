"""Where in a clip a part of a motion is: windowed DTW around the index's candidate places.

The segment index proposes (clip, place) pairs from fixed-length windows (1, 2, 4 s); this
module places the query precisely inside the few best candidate clips. Every window of a grid
of (start, length) -- starts a tenth of the query's duration apart, lengths 0.8-1.25 times it
(tempo changes) -- around the candidate places (over the whole clip when that is at most
``WHOLE_CLIP_WINDOWS`` windows) is resampled uniformly in time, normalised as the store's
descriptor options say (centred always, so position in the room does not count; turned about
the vertical axis to the angle that best fits the query with ``rotation``; divided by its RMS
radius with ``scale``) and compared with the query by DTW (Sakoe-Chiba band ``BAND``), at
half of :func:`points_for` points. The best few places of each clip are then polished on two
finer grids at :func:`points_for` points. All windows of one clip go through one numba call
(``window_dtw_kernel`` in ``mdb.retrieval._dtw_kernel``), so the cost is set by the number of
candidate clips and places, never by the size of the database.

Distances are RMS metres: ``sqrt(DTW / points)`` between the normalised paths (unitless with
``scale``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mdb.retrieval.descriptors import DescriptorOptions
from mdb.targets import AXES, TargetPath, path_at

#: Points each window (and the query) is resampled to for the polish and the distances
#: reported: POINTS, or POINTS_PER_SECOND of the query's duration for a long part (a 20 s
#: part at 64 points would sample a fast movement every 0.3 s), at most MAX_POINTS; the
#: coarse grid uses half as many (a quarter of the DTW cells).
POINTS = 64
POINTS_PER_SECOND = 16
MAX_POINTS = 256
#: Sakoe-Chiba band, a fraction of POINTS.
BAND = 0.1
#: Window lengths, times the query's duration: the tempo changes a match may have.
TEMPI = (0.8, 0.9, 1.0, 1.1, 1.25)
#: Starts of the coarse grid are this fraction of the query's duration apart.
COARSE_STEP = 0.1
#: Around a candidate segment [s, e], starts from min(s, e - 1.25 L) to max(s, e - 0.8 L)
#: (L: the query's duration) are searched, widened by this fraction of L on both sides.
MARGIN = 0.25
#: The polish, in levels (reach, starts, factors): starts within +-reach x L (L: the query's
#: duration), that many, lengths times the factors, around the best window so far (the first
#: level reaches half-way to the coarse grid's neighbours in start and in tempo).
POLISH_LEVELS = (
    (0.05, 7, (0.93, 0.965, 1.0, 1.035, 1.07)),
    (0.0125, 5, (0.99, 1.0, 1.01)),
)
#: Lengths (times the span's) tried first by :func:`distance_near`.
FINE_LEVEL0 = (0.9, 0.95, 1.0, 1.05, 1.1)
#: A candidate clip whose whole coarse grid has at most this many windows is searched
#: whole (the index's segment places are approximate); longer ones only around those places.
WHOLE_CLIP_WINDOWS = 600
#: Places kept per clip before polishing: the best windows, none sharing more than
#: DISTINCT of the shorter span with a better one (the coarse grid can rank the right place
#: of a quick repeated motion below a neighbour; the polish decides between them).
PLACES_PER_CLIP = 6
DISTINCT = 0.8


def points_for(length: float) -> int:
    """Points a query part of ``length`` seconds and its windows are compared at."""
    return int(min(MAX_POINTS, max(POINTS, round(POINTS_PER_SECOND * length))))


@dataclass(frozen=True)
class Place:
    """A span ``[start, end]`` (s) of clip ``name`` and its DTW distance to the query."""

    name: str
    distance: float
    start: float
    end: float


def query_path(
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    options: DescriptorOptions,
    points: int = POINTS,
) -> NDArray[np.float64]:
    """The query's path as the windows are compared: ``(points, 3)``, uniform in time,
    centred, divided by its RMS radius with ``options.scale`` (rotation is fitted per
    window, so the query keeps its heading)."""
    t = np.asarray(times, dtype=np.float64)
    P = path_at(t, np.asarray(coords, dtype=np.float64)[:, :3], np.linspace(t[0], t[-1], points))
    P = P - P.mean(axis=0)
    if options.scale:
        rms = float(np.sqrt(np.mean(np.sum(P**2, axis=1))))
        if rms > 0:
            P = P / rms
    return np.ascontiguousarray(P)


def window_distances(
    Q: NDArray[np.float64],
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    starts: NDArray[np.float64],
    lengths: NDArray[np.float64],
    options: DescriptorOptions,
) -> NDArray[np.float64]:
    """DTW distance (RMS, metres) of the query path ``Q`` (from :func:`query_path`) to each
    window ``[starts[i], starts[i] + lengths[i]]`` (s) of the path through ``(times (K,),
    coords (K, p))``: ``(len(starts),)``."""
    from mdb.retrieval._dtw_kernel import window_dtw_kernel

    if len(starts) == 0:
        return np.zeros(0)
    n = len(Q)
    w = max(1, int(np.ceil(BAND * n)))
    cost = window_dtw_kernel(
        np.ascontiguousarray(Q, dtype=np.float64),
        np.ascontiguousarray(times, dtype=np.float64),
        np.ascontiguousarray(np.asarray(coords)[:, :3], dtype=np.float64),
        np.ascontiguousarray(starts, dtype=np.float64),
        np.ascontiguousarray(lengths, dtype=np.float64),
        w,
        AXES[options.vertical],
        bool(options.rotation),
        bool(options.scale),
    )
    return np.sqrt(np.maximum(cost, 0.0) / n)


def start_ranges(
    spans: Sequence[tuple[float, float]], length: float, first: float, last: float
) -> list[tuple[float, float]]:
    """The merged start-time intervals to search in one clip of times ``[first, last]``,
    given its candidate segments ``spans`` and the query's duration ``length`` (s)."""
    latest = last - TEMPI[0] * length
    out: list[list[float]] = []
    for s, e in sorted(spans):
        lo = max(first, min(s, e - TEMPI[-1] * length) - MARGIN * length)
        hi = min(latest, max(s, e - TEMPI[0] * length) + MARGIN * length)
        if hi < lo:
            continue
        if out and lo <= out[-1][1]:
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return [(a, b) for a, b in out]


def _grid(
    ranges: Sequence[tuple[float, float]], length: float, last: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Coarse windows: starts COARSE_STEP x length apart in each range, every tempo that fits."""
    step = COARSE_STEP * length
    parts = []
    for lo, hi in ranges:
        n = int(np.floor((hi - lo) / step + 1e-9)) + 1
        s = lo + step * np.arange(n)
        if s[-1] < hi - 1e-9:
            s = np.append(s, hi)
        parts.append(s)
    if not parts:
        return np.zeros(0), np.zeros(0)
    spans = np.asarray(TEMPI) * length
    S = np.repeat(np.concatenate(parts), len(spans))
    F = np.tile(spans, len(S) // len(spans))
    ok = last + 1e-9 >= S + F
    return S[ok], F[ok]


def _overlaps(a: Place, start: float, end: float) -> bool:
    """More than half of the shorter of two spans is shared."""
    shared = min(a.end, end) - max(a.start, start)
    return shared > 0.5 * min(a.end - a.start, end - start)


def _best_places(
    name: str,
    dist: NDArray[np.float64],
    starts: NDArray[np.float64],
    lengths: NDArray[np.float64],
    keep: int,
    distinct: float = DISTINCT,
) -> list[Place]:
    """The ``keep`` best windows, each sharing at most ``distinct`` of the shorter span with
    any better one."""
    out: list[Place] = []
    ends = starts + lengths
    free = np.ones(len(dist), dtype=bool)
    while len(out) < keep and free.any():
        i = int(np.flatnonzero(free)[np.argmin(dist[free])])
        out.append(Place(name, float(dist[i]), float(starts[i]), float(ends[i])))
        shared = np.minimum(ends, ends[i]) - np.maximum(starts, starts[i])
        free &= shared <= distinct * np.minimum(lengths, lengths[i])
    return out


def _polish(
    Q: NDArray[np.float64],
    targets: TargetPath,
    places: Sequence[Place],
    length: float,
    opt: DescriptorOptions,
    reach: float,
    n_starts: int,
    factors: Sequence[float],
) -> list[Place]:
    """Each of ``places`` (all of one clip) moved to the best window of a finer grid around
    it (starts within +-``reach`` x ``length``, lengths times ``factors``), if better."""
    t, c = targets
    shifts = np.linspace(-reach, reach, n_starts) * length
    fine = np.asarray(factors)
    S = np.concatenate([np.repeat(p.start + shifts, len(fine)) for p in places])
    F = np.concatenate([np.tile(fine * (p.end - p.start), len(shifts)) for p in places])
    owner = np.repeat(np.arange(len(places)), len(shifts) * len(fine))
    ok = (t[0] - 1e-9 <= S) & (t[-1] + 1e-9 >= S + F)
    ok &= (TEMPI[0] * length - 1e-9 <= F) & (TEMPI[-1] * length + 1e-9 >= F)
    dist = np.full(len(S), np.inf)
    dist[ok] = window_distances(Q, t, c, S[ok], F[ok], opt)
    out = []
    for j, p in enumerate(places):
        mine = np.flatnonzero(owner == j)
        i = int(mine[np.argmin(dist[mine])])  # the grid holds the place itself
        if np.isfinite(dist[i]):
            p = Place(p.name, float(dist[i]), float(S[i]), float(S[i] + F[i]))
        out.append(p)
    return out


def _spans_by_clip(
    candidates: Sequence[tuple[str, float, float]], clips: int
) -> dict[str, list[tuple[float, float]]]:
    """The candidates' ``(start, end)`` spans of the first ``clips`` distinct clips, by clip
    in the candidates' order."""
    spans: dict[str, list[tuple[float, float]]] = {}
    for name, s, e in candidates:
        if name not in spans:
            if len(spans) == clips:
                continue
            spans[name] = []
        spans[name].append((s, e))
    return spans


def localise(
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    candidates: Sequence[tuple[str, float, float]],
    read: Callable[[Sequence[str]], Mapping[str, TargetPath]],
    options: DescriptorOptions,
    *,
    clips: int = 10,
    polish: int = 10,
) -> list[Place]:
    """Place a query part precisely in the best candidate clips, best first.

    Args:
        times: ``(K,)`` the query's target times, seconds.
        coords: ``(K, p)`` its target positions, metres.
        candidates: ``(clip, start, end)`` segment spans from the index, nearest first.
        read: the targets of several clips in one read (``Store.targets_many``): by name,
            times ``(K,)`` and positions ``(K, p)``; a name it leaves out is skipped.
        options: the store's descriptor options (rotation, scale, vertical).
        clips: how many distinct clips (in the candidates' order) are searched.
        polish: how many of the best places are refined on a finer grid.

    Returns:
        Places (at most ``PLACES_PER_CLIP`` per clip, none overlapping another of its clip by
        more than half), by DTW distance.
    """
    t = np.asarray(times, dtype=np.float64)
    length = float(t[-1] - t[0])
    n = points_for(length)
    Q = query_path(t, coords, options, n)
    Qc = query_path(t, coords, options, n // 2)
    spans = _spans_by_clip(candidates, clips)
    loaded = dict(read(list(spans)))
    places: list[Place] = []
    for name, cand in spans.items():
        if name not in loaded:
            continue
        ct, cc = loaded[name]
        if ct[-1] - ct[0] < TEMPI[0] * length:
            continue  # too short for the query at any tempo in range
        first, last = float(ct[0]), float(ct[-1])
        whole = (last - first) / (COARSE_STEP * length) * len(TEMPI)
        if whole <= WHOLE_CLIP_WINDOWS:
            ranges = [(first, last - TEMPI[0] * length)]
        else:
            ranges = start_ranges(cand, length, first, last)
        starts, lengths = _grid(ranges, length, last)
        if len(starts) == 0:
            continue
        dist = window_distances(Qc, ct, cc, starts, lengths, options)
        places += _best_places(name, dist, starts, lengths, PLACES_PER_CLIP)
    places.sort(key=lambda p: p.distance)
    best: dict[str, list[Place]] = {}
    for p in places[:polish]:
        best.setdefault(p.name, []).append(p)
    rest: dict[str, list[Place]] = {}
    for p in places[polish:]:
        rest.setdefault(p.name, []).append(p)
    places = []
    for name, group in best.items():
        for reach, n_starts, factors in POLISH_LEVELS:
            group = _polish(Q, loaded[name], group, length, options, reach, n_starts, factors)
        places += group
    for name, group in rest.items():  # the others: their coarse windows, at n points
        ct, cc = loaded[name]
        starts = np.array([p.start for p in group])
        lengths = np.array([p.end - p.start for p in group])
        dist = window_distances(Q, ct, cc, starts, lengths, options)
        places += [
            Place(p.name, float(d), p.start, p.end) for p, d in zip(group, dist, strict=True)
        ]
    places.sort(key=lambda p: p.distance)
    kept: list[Place] = []
    for p in places:  # a polished place may now overlap another of its clip
        if not any(k.name == p.name and _overlaps(k, p.start, p.end) for k in kept):
            kept.append(p)
    return kept


def distance_near(
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    targets: TargetPath,
    start: float,
    end: float,
    options: DescriptorOptions,
) -> Place:
    """The best window near a given span ``[start, end]`` (s) of a clip's ``targets``, by the
    localisation's own polish: what the query's distance *at that place* is (used to tell a
    wrong place from a genuinely ambiguous repetition). ``name`` is left empty."""
    t = np.asarray(times, dtype=np.float64)
    length = float(t[-1] - t[0])
    Q = query_path(t, coords, options, points_for(length))
    ct, cc = targets
    s = min(max(start, float(ct[0])), float(ct[-1]))
    e = min(max(end, s + 1e-6), float(ct[-1]))
    d = window_distances(Q, ct, cc, np.array([s]), np.array([e - s]), options)
    group = [Place("", float(d[0]), s, e)]
    for reach, n_starts, factors in ((0.1, 9, FINE_LEVEL0), *POLISH_LEVELS):
        group = _polish(Q, targets, group, length, options, reach, n_starts, factors)
    return group[0]
