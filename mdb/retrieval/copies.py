"""Copies of one capture among query results: grouped, so each capture comes back once.

The same take exported twice (a C3D and its CSV, or a copy with gaps) becomes two clips
with the same samples, up to the rounding of the export and the frames one of them lacks.
Among a query's results such clips are one result: the best-ranked stands for the group
and lists the others as its copies. Two results are copies when their spans match
(``SPAN_TOLERANCE``), their clips have the same number of frames at the same rate, and
their samples agree within ``SAMPLE_TOLERANCE`` wherever neither was filled in; results
are compared only when their distances to the query are within ``DISTANCE_TOLERANCE`` (the
same samples give the same targets, descriptors and distance), so few samples are read.
Part hits that overlap in one clip are merged the same way: the better stands.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from mdb.store import ClipData

#: Metres: samples of copies differ by the rounding of an export (a CSV in mm with a few
#: decimals, float32 storage), far below any motion.
SAMPLE_TOLERANCE = 1e-4
#: Results whose distances to the query differ by more than this fraction of the larger
#: (at least this much absolutely) are not compared: copies are (nearly) equally far from
#: the query, and most results are then never read.
DISTANCE_TOLERANCE = 1e-4
#: Seconds: spans of copies agree to within this.
SPAN_TOLERANCE = 0.05


@dataclass(frozen=True)
class Hit:
    """What grouping needs of a result: its clip, span (s) and distance."""

    name: str
    start: float
    end: float
    distance: float


def same_samples(a: ClipData, b: ClipData) -> bool:
    """Whether two clips hold the same frames (within SAMPLE_TOLERANCE, filled frames
    ignored)."""
    if a.samples.shape != b.samples.shape or a.clip.rate != b.clip.rate:
        return False
    real = ~(a.filled | b.filled)
    if not real.any():
        return False
    return bool(np.max(np.abs(a.samples[real] - b.samples[real])) <= SAMPLE_TOLERANCE)


def group(
    hits: Sequence[Hit],
    frames: Callable[[str], tuple[int, float]],
    load: Callable[[str], ClipData],
    *,
    merge_overlaps: bool = False,
) -> list[tuple[int, list[int]]]:
    """Group ``hits`` (best first): ``[(index of the hit kept, [indices of its copies])]``.

    Args:
        hits: the ranked results.
        frames: a clip's number of frames and rate (Hz), asked only for likely copies:
            clips that differ in either are never copies.
        load: a clip's samples (``Store.clip_data``), called only for likely copies.
        merge_overlaps: part results: a later hit whose span overlaps a kept one in the
            same clip is dropped (folded into the better).
    """
    cache: dict[str, ClipData] = {}
    sizes: dict[str, tuple[int, float]] = {}

    def size(name: str) -> tuple[int, float]:
        if name not in sizes:
            sizes[name] = frames(name)
        return sizes[name]

    def data(name: str) -> ClipData:
        if name not in cache:
            cache[name] = load(name)
        return cache[name]

    kept: list[tuple[int, list[int]]] = []
    for i, h in enumerate(hits):
        home = None
        for g, (j, _) in enumerate(kept):
            k = hits[j]
            if merge_overlaps and k.name == h.name and h.start < k.end and k.start < h.end:
                home = -1
                break
            if (
                k.name != h.name
                and abs(k.distance - h.distance)
                <= DISTANCE_TOLERANCE * max(1.0, k.distance, h.distance)
                and abs(k.start - h.start) <= SPAN_TOLERANCE
                and abs(k.end - h.end) <= SPAN_TOLERANCE
                and size(k.name) == size(h.name)
                and same_samples(data(k.name), data(h.name))
            ):
                home = g
                break
        if home is None:
            kept.append((i, []))
        elif home >= 0:
            kept[home][1].append(i)
    return kept
