"""Where to cut at a join: the closest pair of arm postures near the pieces' ends.

Body-frame pieces are arm postures about the shoulder, so two clips joined end to start can
be far apart: CMU 131_01 ends with the arm raised to the side and 131_03 starts with it
hanging (714 mm). Like the transitions of a motion graph (Kovar, Gleicher and Pighin, *Motion
Graphs*, SIGGRAPH 2002), each join may instead leave the previous piece a little before its
end and enter the next a little after its start, where the two motions are alike. The cost
of a pair of cut times ``(ta, tb)`` is the RMS distance between the two paths over a short
window about the cuts (``pa(ta + s)`` against ``pb(tb + s)`` for ``s`` in ``[-WINDOW,
WINDOW]``, so position, velocity and curvature all count), plus ``TRIM_COST`` per second
trimmed, so a piece is shortened only where that buys a much closer posture.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mdb.targets import TargetPath, path_at

#: The most seconds a join trims from each piece's end by default (``compose(cut=...)``).
CUT_SPAN = 2.0
#: A join trims at most this share of a piece's duration at each of its ends, so a piece
#: between two joins keeps at least half of itself.
CUT_SHARE = 0.25
#: Metres of cost per second trimmed: a second trimmed must buy 20 mm of closer posture.
TRIM_COST = 0.02
#: Half-width of the window of the two paths compared about the cut times, s (about half
#: a blend's length; 0.1 s let cuts land in fast curved stretches whose blends overshot).
WINDOW = 0.2
#: Times compared in the window, evenly spaced (0.05 s apart).
WINDOW_POINTS = 9
#: Spacing of the candidate cut times, s.
STEP = 0.02

#: How many cuts :func:`ranked_cuts` offers by default, and how far apart (s) at one end.
RANKED = 8
APART = 0.1

_OFFSETS = np.linspace(-WINDOW, WINDOW, WINDOW_POINTS)


@dataclass(frozen=True)
class Cut:
    """Where one join leaves the previous piece and enters the next.

    Attributes:
        trim_before: seconds cut from the end of the previous piece.
        trim_after: seconds cut from the start of the next piece.
        gaps_whole: per side, the distance between the previous piece's last target and
            the next piece's first, uncut, metres.
    """

    trim_before: float
    trim_after: float
    gaps_whole: tuple[float, ...]


def _candidates(path: TargetPath, at_end: bool, limit: float) -> NDArray[np.float64]:
    """Cut times within ``limit`` seconds of the path's end (``at_end``) or start, the end
    or start itself first."""
    n = int(np.floor(limit / STEP + 1e-9))
    steps = STEP * np.arange(n + 1)
    return path.end - steps if at_end else path.start + steps


def _window(path: TargetPath, cuts: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(m, w, 3)``: the path at each cut time plus the window's offsets."""
    t = (cuts[:, None] + _OFFSETS[None, :]).ravel()
    return path_at(path.times, path.coords[:, :3], t).reshape(len(cuts), len(_OFFSETS), -1)


def ranked_cuts(
    previous: list[TargetPath], following: list[TargetPath], limit: float, count: int = RANKED
) -> list[Cut]:
    """The ``count`` cuts of least cost of one join between two pieces, best first, each at
    least ``APART`` seconds from the better ones at one end or the other.

    ``previous`` and ``following`` are each piece's sides (the same wrists in the same order,
    on each piece's own clock). Cut times lie within ``limit`` seconds of each piece's end and
    within ``CUT_SHARE`` of its duration; ``limit`` 0 gives the whole join only."""
    gaps = tuple(
        float(np.linalg.norm(a.coords[-1, :3] - b.coords[0, :3]))
        for a, b in zip(previous, following, strict=True)
    )
    span_a = min(limit, CUT_SHARE * (previous[0].end - previous[0].start))
    span_b = min(limit, CUT_SHARE * (following[0].end - following[0].start))
    if not (span_a > 0 or span_b > 0):
        return [Cut(0.0, 0.0, gaps)]
    ta = _candidates(previous[0], True, max(span_a, 0.0))
    tb = _candidates(following[0], False, max(span_b, 0.0))
    cost = np.zeros((len(ta), len(tb)))
    for a, b in zip(previous, following, strict=True):
        wa, wb = _window(a, ta), _window(b, tb)
        diff = wa[:, None] - wb[None, :]  # (ma, mb, w, 3)
        cost += np.mean(np.sum(diff * diff, axis=-1), axis=-1)
    trim_a, trim_b = previous[0].end - ta, tb - following[0].start
    total = np.sqrt(cost / len(previous)) + TRIM_COST * (trim_a[:, None] + trim_b[None, :])
    out: list[Cut] = []
    for flat in np.argsort(total, axis=None, kind="stable"):
        i, j = divmod(int(flat), len(tb))
        if any(
            abs(trim_a[i] - c.trim_before) < APART and abs(trim_b[j] - c.trim_after) < APART
            for c in out
        ):
            continue
        out.append(Cut(float(trim_a[i]), float(trim_b[j]), gaps))
        if len(out) == count:
            break
    return out


def cut_start(paths: list[TargetPath], seconds: float) -> list[TargetPath]:
    """A piece's sides less their first ``seconds``."""
    return [p.excerpt(p.start + seconds, p.end) for p in paths] if seconds else paths


def cut_end(paths: list[TargetPath], seconds: float) -> list[TargetPath]:
    """A piece's sides less their last ``seconds``."""
    return [p.excerpt(p.start, p.end - seconds) for p in paths] if seconds else paths


def trimmed(sides: list[list[TargetPath]], cuts: list[Cut]) -> list[list[TargetPath]]:
    """Each piece's sides cut to the span its joins leave it (one cut per join)."""
    out = []
    for k, paths in enumerate(sides):
        kept = cut_start(paths, cuts[k - 1].trim_after) if k else paths
        out.append(cut_end(kept, cuts[k].trim_before) if k < len(cuts) else kept)
    return out
