"""Retrieval: clips and parts of clips that move like a given one.

``query`` takes a stored clip (``name``), a part of one (``name:START-END``, seconds) or a
capture file not in the database, finds candidates in the faiss index, and optionally
re-ranks them by dynamic time warping between target paths.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from mdb import index as mindex
from mdb.descriptors import DescriptorOptions, describe, excerpt, normalise, path_at
from mdb.errors import InvalidInputError
from mdb.store import Store

Rerank = Literal["dtw"] | None
#: Candidates fetched from the index per result wanted, before filtering and re-ranking.
OVERFETCH = 5
#: Points of the resampled target path that DTW compares.
DTW_POINTS = 64

_PART = re.compile(r"^(?P<name>.+):(?P<start>[0-9.]+)-(?P<end>[0-9.]+)$")


@dataclass(frozen=True)
class Match:
    rank: int
    name: str
    distance: float
    start: float
    end: float


@dataclass
class QueryResult:
    """What ``mdb query`` prints; ``rebuilt`` says why an index file was rebuilt, if it was."""

    query: str
    results: list[Match]
    rebuilt: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` form, described by ``schemas/query.schema.json``."""
        return {
            "query": self.query,
            "results": [
                {
                    "rank": m.rank,
                    "name": m.name,
                    "distance": m.distance,
                    "start": m.start,
                    "end": m.end,
                }
                for m in self.results
            ],
            "rebuilt": self.rebuilt,
        }


def parse_item(text: str) -> tuple[str, float | None, float | None]:
    """``"clip"`` -> (clip, None, None); ``"clip:1.5-3"`` -> (clip, 1.5, 3.0)."""
    m = _PART.match(text)
    if m is None:
        return text, None, None
    start, end = float(m["start"]), float(m["end"])
    if not end > start:
        raise InvalidInputError(f"{text}: the part must end after it starts")
    return m["name"], start, end


def _shape(
    times: NDArray[np.float64], coords: NDArray[np.float64], options: DescriptorOptions
) -> NDArray[np.float64]:
    """What DTW compares: the target path resampled uniformly in time and normalised as the
    descriptors are (position; heading and size when the store's options ask for it)."""
    P = path_at(times, coords[:, :3], np.linspace(times[0], times[-1], DTW_POINTS))
    return normalise(P, options)[0]


def query(
    store: Store,
    like: str | None = None,
    *,
    file: Path | None = None,
    markers: tuple[str, ...] = (),
    k: int = 10,
    rerank: Rerank = None,
) -> QueryResult:
    """The ``k`` nearest clips (or segments, for a part) to ``like`` or to a capture ``file``.

    Args:
        store: the database.
        like: a clip name, or ``name:START-END`` (seconds) for segments matching that part.
        file: instead of ``like``: a capture read and compressed on the fly (nothing stored).
        markers: with ``file``: the points to track (default: the right wrist).
        k: how many results.
        rerank: ``"dtw"``: re-order the index's candidates by DTW between target paths.
    """
    if (like is None) == (file is None):
        raise InvalidInputError("give a clip (like) or a capture file, not both")
    exclude: str | None = None
    part = False
    if file is not None:
        times, coords = _file_targets(file, markers)
        label = str(file)
    elif like is not None:
        name, start, end = parse_item(like)
        times, coords = store.targets_of(name)  # unknown names suggest close ones
        exclude, label = name, like
        if start is not None and end is not None:
            times, coords = excerpt(times, coords, start, end)
            part = True
    matches, rebuilt = search_targets(
        store, times, coords, part=part, k=k, rerank=rerank, exclude=exclude
    )
    return QueryResult(label, matches, rebuilt)


def search_targets(
    store: Store,
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    *,
    part: bool = False,
    k: int = 10,
    rerank: Rerank = None,
    exclude: str | None = None,
) -> tuple[list[Match], list[str]]:
    """The nearest clips (``part=False``) or segments (``part=True``) to a target sequence.

    Args:
        times: ``(K,)`` target times, seconds.
        coords: ``(K, p)`` target positions, metres.
        part: look for matching spans inside clips, not whole clips.
        exclude: a clip name left out of the results (the query's own clip).

    Returns:
        The matches, nearest first, and why any index file was rebuilt.
    """
    if k < 1:
        raise InvalidInputError(f"k must be at least 1; got {k}")
    if rerank not in (None, "dtw"):
        raise InvalidInputError(f"unknown re-ranking {rerank!r}; choose: dtw")
    options = store.descriptor_options()
    loaded = mindex.load(store, "segment" if part else "clip")
    fetch = k + 1  # the query clip itself may come first
    if part:
        fetch = max(k * OVERFETCH, REFINE_CANDIDATES)
    if rerank:
        fetch = max(fetch, k * OVERFETCH, 50)
    dists, ids = mindex.search(loaded, describe(times, coords, options), fetch)
    rows = store.descriptor_rows([int(i) for i in ids[0] if i >= 0])
    found = [
        Match(0, row.name, float(np.sqrt(max(d, 0.0))), row.start, row.end)
        for d, i in zip(dists[0], ids[0], strict=True)
        if (row := rows.get(int(i))) is not None and row.name != exclude
    ]
    if part:
        found = _refine(store, times, coords, found[:REFINE_CANDIDATES])
    if rerank == "dtw":
        found = _rerank_dtw(store, times, coords, found)
    results = [Match(r + 1, m.name, m.distance, m.start, m.end) for r, m in enumerate(found[:k])]
    rebuilt = [f"{loaded.kind} index: {loaded.rebuilt}"] if loaded.rebuilt else []
    return results, rebuilt


#: Part queries: index candidates refined by a local search over start and length.
REFINE_CANDIDATES = 40
REFINE_SHIFTS = np.linspace(-0.5, 0.5, 9)  # of the candidate window's length
REFINE_SCALES = (0.8, 0.9, 1.0, 1.1, 1.25)  # of the query's duration (tempo changes)
REFINE_POLISH = 10  # candidates polished by a local search


def _simplex(start: float, span: float, length: float) -> NDArray[np.float64]:
    step = 0.05 * length
    return np.array([[start, span], [start + step, span], [start, span + step]])


def _refine(
    store: Store,
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    candidates: list[Match],
) -> list[Match]:
    """Re-score segment candidates on windows of the query's own duration.

    The index holds windows of a few fixed durations; a part of another length is matched to
    the nearest of them, then each candidate is re-described over windows of the query's
    length (times a few tempo factors), shifted around the candidate's start, and keeps its
    best. Overlapping results of one clip are folded into the best of them.
    """
    options = store.descriptor_options()
    q = describe(times, coords, options)
    length = float(times[-1] - times[0])
    cache: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
    refined: list[Match] = []

    def window(
        t: NDArray[np.float64], c: NDArray[np.float64], s0: float, span: float
    ) -> tuple[float, float] | None:
        if span > t[-1] - t[0]:
            return None
        s0 = min(max(s0, t[0]), t[-1] - span)
        et, ec = excerpt(t, c, s0, s0 + span)
        return float(np.linalg.norm(describe(et, ec, options) - q)), s0

    for m in candidates:
        if m.name not in cache:
            cache[m.name] = store.targets_of(m.name)
        t, c = cache[m.name]
        best = (np.inf, m.start, length)
        for scale in REFINE_SCALES:  # a coarse grid around the candidate ...
            for shift in REFINE_SHIFTS:
                got = window(t, c, m.start + shift * (m.end - m.start), length * scale)
                if got is not None and got[0] < best[0]:
                    best = (got[0], got[1], length * scale)
        if np.isfinite(best[0]):
            refined.append(Match(0, m.name, best[0], best[1], best[1] + best[2]))
    refined.sort(key=lambda m: m.distance)
    # ... then a local search over (start, length) for the best few
    for i, m in enumerate(refined[:REFINE_POLISH]):
        t, c = cache[m.name]

        def cost(
            x: NDArray[np.float64], t: NDArray[np.float64] = t, c: NDArray[np.float64] = c
        ) -> float:
            if not REFINE_SCALES[0] <= x[1] / length <= REFINE_SCALES[-1]:
                return np.inf  # tempo changes beyond the grid's are not matches
            got = window(t, c, float(x[0]), float(x[1]))
            return np.inf if got is None else got[0]

        res = minimize(
            cost,
            [m.start, m.end - m.start],
            method="Nelder-Mead",
            options={
                "xatol": 1e-3 * length,
                "fatol": 1e-9,
                "initial_simplex": _simplex(m.start, m.end - m.start, length),
            },
        )
        if res.fun < m.distance:
            got = window(t, c, float(res.x[0]), float(res.x[1]))
            if got is not None:
                refined[i] = Match(0, m.name, got[0], got[1], got[1] + float(res.x[1]))
    refined.sort(key=lambda m: m.distance)
    kept: list[Match] = []
    for m in refined:
        if not any(c.name == m.name and _overlap(c, m.start, m.end) for c in kept):
            kept.append(m)
    return kept


def _overlap(m: Match, start: float, end: float) -> bool:
    """More than half of the shorter of two spans is shared."""
    shared = min(m.end, end) - max(m.start, start)
    return shared > 0.5 * min(m.end - m.start, end - start)


def _rerank_dtw(
    store: Store,
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    candidates: list[Match],
) -> list[Match]:
    from mdb.dtw import dtw

    options = store.descriptor_options()
    q = _shape(times, coords, options)
    cache: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
    scored = []
    for m in candidates:
        if m.name not in cache:
            cache[m.name] = store.targets_of(m.name)
        t, c = cache[m.name]
        if m.start > t[0] + 1e-9 or m.end < t[-1] - 1e-9:
            t, c = excerpt(t, c, m.start, m.end)
        scored.append(
            Match(
                0,
                m.name,
                float(dtw(q, _shape(t, c, options)) / np.sqrt(DTW_POINTS)),
                m.start,
                m.end,
            )
        )
    return sorted(scored, key=lambda m: m.distance)


def _file_targets(
    path: Path, markers: tuple[str, ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Read, track and compress a capture file (rate 0.85): target times and positions."""
    from mdb.capture import extract_tracks, read_capture_isolated
    from mdb.dppla import approximate

    capture = read_capture_isolated(path)
    track = extract_tracks(capture, markers=list(markers) or None)[0]
    a = approximate(track.samples, rate=0.85)
    return float(track.times[0]) + a.indices / track.rate, a.points
