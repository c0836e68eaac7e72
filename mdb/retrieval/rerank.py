"""Re-ranking whole-clip candidates by warping-penalised DTW, pruned by LB_Keogh.

The index's nearest whole-clip descriptors are re-scored by comparing paths: the query's
target path and each candidate's, over their spans without still ends (the spans the clip
descriptors record), resampled to ``POINTS`` points uniformly in time, centred, with
``rotation`` turned to the heading that best fits the query (per candidate, closed form),
with ``scale`` divided by their RMS radius. The comparison is DTW within a Sakoe-Chiba band
of ``BAND`` whose every horizontal or vertical step costs ``PENALTY`` times the query's mean
squared radius: warping is allowed where it pays, but no longer erases the timing
differences that tell two similar shapes apart. The candidates' paths come with their
descriptor rows (computed at ingest: ``mdb.retrieval.descriptors.span_path``, stored since
schema version 6); those of older rows are read from their targets, all in one query, and
resampled. Paths are kept in memory (``PathCache``: a long-lived process such as ``mdb
serve`` gets each clip once per database generation); all are compared in one numba call
(``mdb.retrieval._dtw_kernel.rerank_kernel``), a candidate whose LB_Keogh bound, or partial cost,
already exceeds the ``keep``-th best cost being abandoned.

Distances are RMS metres (unitless with ``scale``): ``sqrt(cost / POINTS)``.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from mdb.retrieval.descriptors import PATH_POINTS, DescriptorOptions
from mdb.retrieval.localise import query_path
from mdb.targets import AXES, TargetPath

#: Points each path is resampled to (the stored clip descriptors' paths have as many).
POINTS = PATH_POINTS
#: Sakoe-Chiba band, a fraction of POINTS.
BAND = 0.1
#: The score of a candidate is ``sqrt(dtw**2 + (DESCRIPTOR_WEIGHT * descriptor)**2)``, both
#: RMS-like distances: the index's descriptor distance (which also sees the speed profile
#: and duration) keeps a say.
DESCRIPTOR_WEIGHT = 0.0
#: A query whose targets have an RMS radius about their mean below this, metres, is still:
#: marker noise on a held pose (the corpus' still probing takes: 0.3-0.8 mm; its static
#: calibration trials: 2-9 mm). DTW between noise paths ranks a perfectly constant clip first
#: whatever its duration, so a still query keeps the index's order, which sees the duration
#: (docs/retrieval.md, "Failures, honestly").
STILL = 0.001
#: Cost of one non-diagonal warping step, times the query's mean squared radius
#: (chosen on the development sets, docs/retrieval.md "Labelled motions").
PENALTY = 0.05


def envelope(Q: NDArray[np.float64], w: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Upper and lower LB_Keogh envelopes ``(n, 3)`` of ``Q`` over a band of ``w``."""
    from numpy.lib.stride_tricks import sliding_window_view

    pad = ((w, w), (0, 0))
    hi = sliding_window_view(np.pad(Q, pad, constant_values=-np.inf), 2 * w + 1, axis=0)
    lo = sliding_window_view(np.pad(Q, pad, constant_values=np.inf), 2 * w + 1, axis=0)
    return np.ascontiguousarray(hi.max(axis=2)), np.ascontiguousarray(lo.min(axis=2))


#: Paths held per database generation, at most this many (then the cache starts afresh):
#: 100 000 clips x 64 points x 3 float32 = 77 MB.
CACHE_CLIPS = 100_000


class PathCache:
    """Resampled, centred candidate paths ``(POINTS, 3)`` by (clip, span), for one
    database state (``key``: its identity and generation); thread-safe."""

    def __init__(self) -> None:
        self.key: tuple[object, ...] = ()
        self.paths: dict[tuple[str, float, float], NDArray[np.float32]] = {}
        self.lock = threading.Lock()

    def get(
        self,
        key: tuple[object, ...],
        spans: Sequence[tuple[str, float, float]],
        read: Callable[[Sequence[str]], dict[str, TargetPath]],
        known: Mapping[tuple[str, float, float], NDArray[np.float32]] | None = None,
    ) -> NDArray[np.float64]:
        """``(len(spans), POINTS, 3)``: the paths of ``spans``; those neither held nor in
        ``known`` (paths stored with the descriptors) read in one call of ``read`` (a clip
        it does not return gets a still path)."""
        from mdb.retrieval._dtw_kernel import span_paths_kernel

        with self.lock:
            if key != self.key or len(self.paths) > CACHE_CLIPS:
                self.key, self.paths = key, {}
            missing = [s for s in dict.fromkeys(spans) if s not in self.paths]
        given = {}
        if known:
            given = {
                s: p for s in missing if (p := known.get(s)) is not None and p.shape == (POINTS, 3)
            }
            missing = [s for s in missing if s not in given]
        if given:
            with self.lock:
                if key == self.key:
                    self.paths.update(given)
        if missing:
            got = read(sorted({s[0] for s in missing}))
            still = (np.zeros(2), np.zeros((2, 3)))
            parts = [got.get(s[0], still) for s in missing]
            offsets = np.zeros(len(parts) + 1, dtype=np.int64)
            offsets[1:] = np.cumsum([len(p[0]) for p in parts])
            P = span_paths_kernel(
                np.ascontiguousarray(np.concatenate([p[0] for p in parts])),
                np.ascontiguousarray(np.concatenate([p[1][:, :3] for p in parts])),
                offsets,
                np.array([s[1] for s in missing], dtype=np.float64),
                np.array([s[2] - s[1] for s in missing], dtype=np.float64),
                POINTS,
            ).astype(np.float32)
            with self.lock:
                if key == self.key:
                    self.paths.update(zip(missing, P, strict=True))
            fresh = dict(zip(missing, P, strict=True))
        else:
            fresh = {}
        fresh.update(given)
        with self.lock:
            held = self.paths if key == self.key else {}
            return np.stack([fresh[s] if s in fresh else held[s] for s in spans]).astype(np.float64)


CACHE = PathCache()


def is_still(coords: NDArray[np.float64]) -> bool:
    """Whether a query's targets ``(K, p)`` (m; the first three coordinates count) are still:
    their RMS radius about their mean is under :data:`STILL`."""
    X = np.asarray(coords, dtype=np.float64)[:, :3]
    return float(np.sqrt(np.mean(np.sum((X - X.mean(axis=0)) ** 2, axis=1)))) < STILL


def rerank_distances(
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    candidates: Sequence[tuple[str, float, float]],
    read: Callable[[Sequence[str]], dict[str, TargetPath]],
    options: DescriptorOptions,
    *,
    keep: int,
    key: tuple[object, ...] = (),
    descriptor: Sequence[float] = (),
    known: Mapping[tuple[str, float, float], NDArray[np.float32]] | None = None,
) -> NDArray[np.float64]:
    """Distances of the query path to each candidate ``(name, start, end)``.

    Args:
        times: ``(K,)`` the query's target times, seconds (still ends already trimmed).
        coords: ``(K, p)`` its target positions, metres.
        candidates: clip names and spans (seconds), best first by the index.
        read: the targets of several clips in one read (``Store.targets_many``).
        options: the store's descriptor options (``rotation``, ``vertical``, ``scale``).
        keep: how many results are wanted: a candidate that cannot be among the ``keep``
            best is abandoned early.
        key: the database state the candidates come from (identity, generation): paths
            are kept in memory under it; empty: nothing is kept.
        descriptor: the candidates' descriptor distances (weighted by DESCRIPTOR_WEIGHT).
        known: candidates' paths already at hand (``DescriptorRow.path``, stored with the
            clip descriptors since schema version 6), by ``(name, start, end)``: only the
            others are read.

    Returns:
        ``(len(candidates),)`` RMS distances, ``inf`` for the abandoned.
    """
    from mdb.retrieval._dtw_kernel import rerank_kernel

    if not candidates:
        return np.zeros(0)
    Q = query_path(times, coords, options, POINTS)
    w = max(1, int(math.ceil(BAND * POINTS)))
    upper, lower = envelope(Q, w)
    penalty = PENALTY * float(np.mean(np.sum(Q**2, axis=1)))
    spans = [(c[0], float(c[1]), float(c[2])) for c in candidates]
    # the key names the resampling too: paths of another POINTS are never mixed in
    cache = CACHE if key else PathCache()
    paths = cache.get((*key, POINTS) if key else ("once",), spans, read, known)
    extra = np.zeros(len(spans))
    if descriptor and DESCRIPTOR_WEIGHT:
        extra = POINTS * (DESCRIPTOR_WEIGHT * np.asarray(descriptor, dtype=np.float64)) ** 2
    cost = rerank_kernel(
        Q,
        upper,
        lower,
        np.ascontiguousarray(paths),
        extra,
        w,
        penalty,
        AXES[options.vertical],
        options.rotation,
        options.scale,
        keep,
    )
    return np.sqrt(np.maximum(cost, 0.0) / POINTS)
