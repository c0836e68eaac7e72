"""The arm of a skeleton found by its hierarchy, for joints whose names no convention knows.

A skeleton capture (BVH, ASF/AMC) has ``Capture.parents``. An arm is a chain of joints of one
side (read with :func:`mdb.capture.labels.side_of`) hanging from a joint of no side or the other
side (the spine). Legs hang from the pelvis, arms from higher up the spine, so of the chains of a
side with at least three distinct joints, the arm is the one attached deepest in the tree (eyes
and other one-joint leaves are too short to count; a chain hanging from the root itself is a
leg). Along the arm, each joint is followed by the child with the largest subtree (the fingers
branch off the hand), a joint with no side of its own takes its parent's (CMU's ``rhand``
under ``RightWrist``), and joints that coincide (closer than :data:`SAME_POINT_M`, like a zero
OFFSET) count once. Lengths are medians over frames of the per-frame distances. The upper arm
and the forearm are the two longest consecutive segments of that chain (the collar and the
hand are shorter), so their three joints are the shoulder, the elbow and the wrist; the next
joint is the hand.

The torso: the joints from the arm's attachment up to the root are the spine (the root is the
pelvis); the neck and head are the main chain of the attachment's child that has no side.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mdb.capture.base import Capture
from mdb.capture.labels import side_of

#: Joints closer than this (metres, median over frames) are one point of the chain.
SAME_POINT_M = 0.01


@dataclass(frozen=True)
class SkeletonArm:
    """The joints of one arm and of the torso, as point indices (-1 where there is none).

    Attributes:
        chain: the arm's distinct joints from its attachment outwards.
        shoulder, elbow, wrist, hand: joints of the chain.
        spine: from the arm's attachment (exclusive) towards the root (inclusive).
        neck, head: the first and last joint of the no-side branch next to the arm.
        root: the root joint (the pelvis).
    """

    chain: tuple[int, ...]
    shoulder: int
    elbow: int
    wrist: int
    hand: int
    spine: tuple[int, ...]
    neck: int
    head: int
    root: int


def _children(parents: tuple[int, ...]) -> list[list[int]]:
    kids: list[list[int]] = [[] for _ in parents]
    for i, p in enumerate(parents):
        if p >= 0:
            kids[p].append(i)
    return kids


def _subtree_sizes(parents: tuple[int, ...]) -> list[int]:
    sizes = [1] * len(parents)
    # parents come before children in the readers' order; sum from the leaves up
    for i in sorted(range(len(parents)), key=lambda k: -_depth(parents, k)):
        if parents[i] >= 0:
            sizes[parents[i]] += sizes[i]
    return sizes


def _depth(parents: tuple[int, ...], i: int) -> int:
    d = 0
    while parents[i] >= 0 and d <= len(parents):
        i = parents[i]
        d += 1
    return d


def frame_sample(capture: Capture, most: int = 200) -> NDArray[np.float64]:
    """``(k, n_points, 3)``: at most ``most`` evenly spaced frames (enough for medians)."""
    step = max(1, capture.n_frames // most)
    return np.asarray(capture.positions[::step], dtype=np.float64)


def distance(sample: NDArray[np.float64], a: int, b: int) -> float:
    """Median over the sampled frames of the distance between points ``a`` and ``b``, metres
    (0 where they are never seen together). A median of per-frame distances, not the distance
    of median positions, which shrinks for a body that walks and turns."""
    v = sample[:, b] - sample[:, a]
    d = np.sqrt(np.add.reduce(v * v, axis=1))  # np.linalg.norm(v, axis=1), without its checks
    d = d[np.isfinite(d)]
    if not d.size:
        return 0.0
    # np.median(d) (its partition and mean of the middle), without its ~20 us of overhead
    k = d.size // 2
    if d.size % 2:
        return float(np.partition(d, k)[k])
    middle = np.partition(d, (k - 1, k))
    return float((middle[k - 1] + middle[k]) / 2.0)


def _main_chain(start: int, kids: list[list[int]], sizes: list[int], keep: set[int]) -> list[int]:
    chain = [start]
    node = start
    while True:
        options = [k for k in kids[node] if k in keep]
        if not options:
            return chain
        node = max(options, key=lambda k: sizes[k])
        chain.append(node)


def _distinct(chain: list[int], dist: Callable[[int, int], float]) -> list[int]:
    out = [chain[0]]
    for j in chain[1:]:
        if dist(out[-1], j) >= SAME_POINT_M:
            out.append(j)
    return out


def _distances(sample: NDArray[np.float64]) -> Callable[[int, int], float]:
    """:func:`distance` on ``sample``, each pair computed once (a chain's segments are
    measured to find its distinct joints, its length and its two longest segments)."""
    known: dict[tuple[int, int], float] = {}

    def dist(a: int, b: int) -> float:
        if (a, b) not in known:
            known[(a, b)] = distance(sample, a, b)
        return known[(a, b)]

    return dist


def find_arm(capture: Capture, side: str) -> SkeletonArm | None:
    """The arm of ``side`` ("R" or "L") by the hierarchy (module docstring), or None when the
    capture has no hierarchy or no chain of that side is long enough."""
    parents = capture.parents
    if parents is None or len(parents) != capture.n_points:
        return None
    kids = _children(parents)
    sizes = _subtree_sizes(parents)
    sides = [side_of(label) for label in capture.labels]
    for i, p in enumerate(parents):  # a joint with no side of its own takes its parent's
        if sides[i] is None and 0 <= p < i and sides[p] is not None and p != i:
            sides[i] = sides[p]
    mine = {i for i, s in enumerate(sides) if s == side}
    dist = _distances(frame_sample(capture))
    best: tuple[int, float, list[int], int] | None = None
    for j in sorted(mine):
        if parents[j] >= 0 and parents[j] in mine:
            continue
        chain = _distinct(_main_chain(j, kids, sizes, mine), dist)
        if len(chain) < 3 or _depth(parents, j) < 2:  # legs hang from the root itself
            continue
        length = sum(dist(a, b) for a, b in zip(chain, chain[1:], strict=False))
        key = (_depth(parents, j), length)
        if best is None or key > (best[0], best[1]):
            best = (key[0], key[1], chain, j)
    if best is None:
        return None
    chain, attach = best[2], best[3]
    seg = [dist(a, b) for a, b in zip(chain, chain[1:], strict=False)]
    k = max(range(len(seg) - 1), key=lambda i: seg[i] + seg[i + 1]) if len(seg) >= 2 else 0
    shoulder, elbow = chain[k], chain[k + 1]
    wrist = chain[k + 2] if k + 2 < len(chain) else chain[-1]
    hand = chain[k + 3] if k + 3 < len(chain) else -1
    spine: list[int] = []
    node = parents[attach]
    while node >= 0:
        spine.append(node)
        node = parents[node]
    neck = head = -1
    if spine:
        branch = [c for c in kids[spine[0]] if sides[c] is None and c != attach]
        if branch:
            no_side = {i for i, s in enumerate(sides) if s is None}
            top = _main_chain(max(branch, key=lambda c: sizes[c]), kids, sizes, no_side)
            neck = top[0]
            ends = [j for j in top if not capture.labels[j].endswith("_End")]
            head = (ends or top)[-1]
    root = spine[-1] if spine else attach
    return SkeletonArm(
        chain=tuple(chain),
        shoulder=shoulder,
        elbow=elbow,
        wrist=wrist,
        hand=hand,
        spine=tuple(spine),
        neck=neck,
        head=head,
        root=root,
    )
