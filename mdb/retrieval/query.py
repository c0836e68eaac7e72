"""Retrieval: clips and parts of clips that move like a given one.

``query`` takes a stored clip (its name), a part of one (:class:`mdb.items.Part`) or a target
path not in the database, finds candidates in the faiss index, and optionally
re-ranks them by dynamic time warping between target paths. A part is searched in the
segment index (the whole part, and its sub-windows as long as the stored segments) and then
placed precisely in the best candidate clips by windowed DTW (``mdb.retrieval.localise``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from mdb.errors import InvalidInputError
from mdb.items import ClipRef, Part, clip_of, item_text
from mdb.retrieval import index as mindex
from mdb.retrieval.descriptors import DescriptorOptions, describe, stored_options, trim_still
from mdb.store import Store
from mdb.targets import TargetPath, excerpt

Rerank = Literal["dtw"] | None
#: Candidates fetched from the index per result wanted, before filtering and re-ranking.
OVERFETCH = 5
#: Whole-clip candidates the re-rank re-scores at least: the index's order is a coarse
#: filter (in the body frame its first 50 missed relevant clips the DTW re-rank would have
#: ranked first; docs/retrieval.md "Labelled motions").
RERANK_CANDIDATES = 100


@dataclass(frozen=True)
class Match:
    """One result: a clip (or a span of it, seconds) and its distance to the query;
    ``copies``: other clips holding the same capture, found at the same place."""

    rank: int
    name: str
    distance: float
    start: float
    end: float
    copies: tuple[str, ...] = ()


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
                    "copies": list(m.copies),
                }
                for m in self.results
            ],
            "rebuilt": self.rebuilt,
        }


def query(
    store: Store,
    like: ClipRef | TargetPath,
    *,
    k: int = 10,
    rerank: Rerank = "dtw",
    label: str | None = None,
) -> QueryResult:
    """The ``k`` nearest clips (or segments, for a part) to ``like``.

    Args:
        store: the database.
        like: a stored clip's name (the nearest other clips), a :class:`~mdb.items.Part` of
            one (the spans of other clips nearest to it), or a target path not in the
            database (the nearest clips; ``mdb.ingest.read_targets`` makes one from a capture
            file, as ingest would have).
        k: how many results.
        rerank: ``"dtw"`` (the default): re-order the index's whole-clip candidates by
            warping-penalised DTW between target paths (``mdb.retrieval.rerank``); None: index
            order.
        label: what the result calls the query (default: the clip or part's text form).
    """
    exclude: str | None = None
    part = False
    if isinstance(like, TargetPath):
        path = like
        label = label or "(target path)"
    else:
        exclude = clip_of(like)
        path = store.targets_of(exclude)  # unknown names suggest close ones
        label = label or item_text(like)
        if isinstance(like, Part):
            path = path.excerpt(like.start, like.end)
            part = True
    matches, rebuilt = search_targets(
        store, path.times, path.coords, part=part, k=k, rerank=rerank, exclude=exclude
    )
    return QueryResult(label, matches, rebuilt)


def search_targets(
    store: Store,
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    *,
    part: bool = False,
    k: int = 10,
    rerank: Rerank = "dtw",
    exclude: str | None = None,
) -> tuple[list[Match], list[str]]:
    """The nearest clips (``part=False``) or segments (``part=True``) to a target sequence.

    Args:
        times: ``(K,)`` target times, seconds.
        coords: ``(K, p)`` target positions, metres.
        part: look for matching spans inside clips, not whole clips.
        exclude: a clip name left out of the results (the query's own clip).

    Returns:
        The matches, nearest first, and why any index file was rebuilt. Whole clips: L2
        distances between descriptors (DTW RMS metres with ``rerank="dtw"``). Parts: spans
        placed by ``mdb.retrieval.localise``, DTW RMS metres (``rerank="dtw"`` changes nothing
        there).
    """
    if k < 1:
        raise InvalidInputError(f"k must be at least 1; got {k}")
    if rerank not in (None, "dtw"):
        raise InvalidInputError(f"unknown re-ranking {rerank!r}; choose: dtw")
    options = stored_options(store)
    loaded = mindex.load(store, "segment" if part else "clip")
    fetch = 2 * k + 1  # the query clip itself may come first; copies fold into one result
    if part:
        fetch = max(k * OVERFETCH, REFINE_CANDIDATES, PART_FETCH if rerank else 0)
    elif rerank:
        fetch = max(fetch, k * OVERFETCH, RERANK_CANDIDATES)
    turns = PROBE_TURNS if part and options.rotation else (0.0,)
    if part:
        vectors = np.stack([describe(times, coords, options, turn=a) for a in turns])
    else:  # as the stored clip descriptors: without still ends (options.trim)
        times, coords = trim_still(times, coords, options)
        vectors = describe(times, coords, options)[None]
    dists, ids = mindex.search(loaded, vectors, fetch)
    nearest: dict[int, float] = {}  # the nearest of the query's headings per descriptor
    for d, i in zip(dists.ravel(), ids.ravel(), strict=True):
        if i >= 0 and float(d) < nearest.get(int(i), np.inf):
            nearest[int(i)] = float(d)
    ranked = sorted(nearest, key=lambda i: nearest[i])[:fetch]
    rows = store.descriptor_rows(ranked)
    found = [
        Match(0, row.name, float(np.sqrt(max(nearest[i], 0.0))), row.start, row.end)
        for i in ranked
        if (row := rows.get(i)) is not None and row.name != exclude
    ]
    if part:
        clips: list[str] = []
        for m in found[:REFINE_CANDIDATES]:
            if m.name not in clips and len(clips) < max(LOCALISE_CLIPS, k):
                clips.append(m.name)
        found = [m for m in found[:REFINE_CANDIDATES] if m.name in clips]
        if SUB_CLIPS:
            found += sub_probes(store, loaded, options, times, coords, found, exclude)
        found = _localise(store, options, times, coords, found, k)
    if rerank == "dtw" and not part:  # parts are already ranked by DTW
        stored = {(r.name, r.start, r.end): r.path for r in rows.values() if r.path is not None}
        found = _rerank_clips(store, options, times, coords, found, k, stored)
    found = _group_copies(store, found[: 2 * k + 1], part=part)
    results = [
        Match(r + 1, m.name, m.distance, m.start, m.end, m.copies) for r, m in enumerate(found[:k])
    ]
    rebuilt = [f"{loaded.kind} index: {loaded.rebuilt}"] if loaded.rebuilt else []
    return results, rebuilt


#: Part queries with rotation-invariant descriptors: the query is also described turned by
#: these angles (radians) after its canonical heading, since a stored segment window (other
#: start, other length) may have settled on another heading than the query part.
PROBE_TURNS = tuple(2 * np.pi * i / 8 for i in range(8))
#: Part queries: sub-windows of the query as long as the stored segments (1, 2, 4 s) that
#: fit in it, SUB_STEP of their length apart, are searched too (SUB_FETCH nearest each); the
#: clips found by the most of them (at most SUB_CLIPS, beyond the whole query's) are
#: localised as well, around the places those sub-windows imply.
SUB_STEP = 0.25
SUB_MAX = 16  # sub-windows per duration at most
SUB_FETCH = 10
SUB_CLIPS = 5
#: Part queries with ``rerank="dtw"`` (the default) fetch at least this many segments, of
#: which the query clip's own are dropped before the first REFINE_CANDIDATES are kept.
PART_FETCH = 50
#: Part queries: index candidates (segments) handed to the localisation ...
REFINE_CANDIDATES = 40
#: ... which searches the first this many distinct clips among them (at least k).
LOCALISE_CLIPS = 10


def sub_probes(
    store: Store,
    loaded: mindex.LoadedIndex,
    options: DescriptorOptions,
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    found: list[Match],
    exclude: str | None,
) -> list[Match]:
    """Candidates from the query's sub-windows (see SUB_CLIPS): implied spans of the whole
    query in the clips that the most sub-windows find, nearest sub-window first."""
    from mdb.retrieval.descriptors import SEGMENT_DURATIONS

    t0, length = float(times[0]), float(times[-1] - times[0])
    offsets: list[float] = []
    vectors = []
    for d in SEGMENT_DURATIONS:
        if d > 0.8 * length:
            continue
        grid = np.unique(np.append(np.arange(0.0, length - d, SUB_STEP * d), length - d))
        if len(grid) > SUB_MAX:  # a long part: SUB_MAX of them, evenly spread
            grid = np.linspace(0.0, length - d, SUB_MAX)
        for o in grid:
            st, sc = excerpt(times, coords, t0 + float(o), t0 + float(o) + d)
            vectors.append(describe(st, sc, options))
            offsets.append(float(o))
    if not vectors:
        return []
    dists, ids = mindex.search(loaded, np.stack(vectors), SUB_FETCH)
    rows = store.descriptor_rows(sorted({int(i) for i in ids.ravel() if i >= 0}))
    seen = {m.name for m in found}
    votes: dict[str, set[int]] = {}
    spans: dict[str, list[tuple[float, float, float]]] = {}
    for p, (drow, irow) in enumerate(zip(dists, ids, strict=True)):
        for d_, i in zip(drow, irow, strict=True):
            row = rows.get(int(i))
            if row is None or row.name == exclude or row.name in seen:
                continue
            votes.setdefault(row.name, set()).add(p)
            s = row.start - offsets[p]
            spans.setdefault(row.name, []).append((float(d_), s, s + length))
    best = sorted(votes, key=lambda n: (-len(votes[n]), min(spans[n])[0]))[:SUB_CLIPS]
    out = []
    for n in best:
        for d_, s, e in sorted(spans[n]):
            out.append(Match(0, n, float(np.sqrt(max(d_, 0.0))), s, e))
    return out


def _localise(
    store: Store,
    options: DescriptorOptions,
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    candidates: list[Match],
    k: int,
) -> list[Match]:
    """Place the query part precisely in the best candidate clips (``mdb.retrieval.localise``):
    windowed DTW around the index's candidate segments; distances are RMS metres."""
    from mdb.retrieval.localise import localise

    places = localise(
        times,
        coords,
        [(m.name, m.start, m.end) for m in candidates],
        store.targets_many,
        options,
        clips=max(LOCALISE_CLIPS, k) + SUB_CLIPS,
        polish=max(10, k),
    )
    return [Match(0, p.name, p.distance, p.start, p.end) for p in places]


def _group_copies(store: Store, found: list[Match], *, part: bool) -> list[Match]:
    """Each capture once (``mdb.retrieval.copies``): copies listed with the best-ranked of them;
    part hits overlapping a better one in the same clip dropped."""
    from mdb.retrieval.copies import Hit, group

    def frames(name: str) -> tuple[int, float]:
        clip = store.clip(name)
        return clip.frames, clip.rate

    hits = [Hit(m.name, m.start, m.end, m.distance) for m in found]
    out = []
    for i, copies in group(hits, frames, store.clip_data, merge_overlaps=part):
        m = found[i]
        out.append(
            Match(0, m.name, m.distance, m.start, m.end, tuple(found[j].name for j in copies))
        )
    return out


def _rerank_clips(
    store: Store,
    options: DescriptorOptions,
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    candidates: list[Match],
    k: int,
    stored: dict[tuple[str, float, float], NDArray[np.float32]],
) -> list[Match]:
    """Re-order whole-clip candidates by warping-penalised DTW (``mdb.retrieval.rerank``);
    those that cannot be among the ``2k + 1`` best (the results before copies are folded) keep
    their index order after the rest. ``stored``: the candidates' paths kept with their
    descriptors (the others' targets are read). A still query (``rerank.is_still``: nothing
    but noise to compare) keeps the index's order and distances."""
    from mdb.retrieval.rerank import is_still, rerank_distances

    if is_still(coords):
        return candidates

    d = rerank_distances(
        times,
        coords,
        [(m.name, m.start, m.end) for m in candidates],
        store.targets_many,
        options,
        keep=2 * k + 1,
        key=(store.identity(), store.generation(), options),
        descriptor=[m.distance for m in candidates],
        known=stored,
    )
    order = sorted(range(len(candidates)), key=lambda j: (not np.isfinite(d[j]), d[j], j))
    return [
        Match(0, candidates[j].name, float(d[j]), candidates[j].start, candidates[j].end)
        for j in order
        if np.isfinite(d[j])
    ] + [candidates[j] for j in order if not np.isfinite(d[j])]
