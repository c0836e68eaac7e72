"""The C1 blend at a join: a cubic Hermite segment between two pieces, and its window.

The blend on ``[t0, t1]`` starts on the previous piece's path with that path's velocity at
``t0`` and ends on the next piece's path with its velocity at ``t1``; it is sampled every
``spacing`` seconds at most. A cubic's acceleration is linear in time, so its largest value
``A`` sits at a window end, and consecutive chords of the sampled blend differ in velocity by
at most ``A * spacing`` (``A * spacing / 2`` against the pieces' segments at the window ends):
that bound is what the window length controls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mdb.targets import path_at

#: Shortest and longest join window, seconds.
MIN_BLEND = 0.1
MAX_BLEND = 1.0
#: A join window takes at most this share of the duration of either piece.
MAX_SHARE = 0.45
#: The blend's corners are kept under this fraction of the clips' own 99th percentile.
MARGIN = 0.5
#: Targets closer than this to a window end (seconds) are replaced by the blend.
EPS = 1e-9
#: Each try lengthens the window by this factor when the blend's corners are too large.
GROWTH = 1.25


@dataclass(frozen=True, eq=False)
class Blend:
    """A join's blend.

    Attributes:
        t0, t1: the window, seconds.
        p0, v0: ``(3,)`` position (m) and velocity (m/s) of the previous piece at ``t0``.
        p1, v1: the same of the next piece at ``t1``.
        acceleration: the blend's largest acceleration, m/s^2.
        spacing: seconds between the blend's samples.
        capped: the window is as long as allowed and the corners are still above the bar.
    """

    t0: float
    t1: float
    p0: NDArray[np.float64]
    v0: NDArray[np.float64]
    p1: NDArray[np.float64]
    v1: NDArray[np.float64]
    acceleration: float
    spacing: float
    capped: bool

    def samples(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(n + 1,)`` times from ``t0`` to ``t1`` and ``(n + 1, 3)`` positions."""
        n = max(2, round((self.t1 - self.t0) / self.spacing))
        t = np.linspace(self.t0, self.t1, n + 1)
        return t, hermite(t, self.t0, self.t1, self.p0, self.v0, self.p1, self.v1)


def hermite(
    t: NDArray[np.float64],
    t0: float,
    t1: float,
    p0: NDArray[np.float64],
    v0: NDArray[np.float64],
    p1: NDArray[np.float64],
    v1: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The cubic Hermite segment with position and velocity ``p0, v0`` at ``t0`` and
    ``p1, v1`` at ``t1``, at times ``t`` (``(n,)`` s): ``(n, 3)`` metres."""
    h = t1 - t0
    s = ((t - t0) / h)[:, None]
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * p0
        + (s3 - 2 * s2 + s) * h * v0
        + (-2 * s3 + 3 * s2) * p1
        + (s3 - s2) * h * v1
    )


def hermite_acceleration(
    t0: float,
    t1: float,
    p0: NDArray[np.float64],
    v0: NDArray[np.float64],
    p1: NDArray[np.float64],
    v1: NDArray[np.float64],
) -> float:
    """The largest acceleration of :func:`hermite`'s segment, m/s^2 (at one of its ends)."""
    h = t1 - t0
    d = p1 - p0
    a0 = (6 * d - 4 * h * v0 - 2 * h * v1) / (h * h)
    a1 = (-6 * d + 2 * h * v0 + 4 * h * v1) / (h * h)
    return float(max(np.linalg.norm(a0), np.linalg.norm(a1)))


def segment_velocity(t: NDArray[np.float64], p: NDArray[np.float64], k: int) -> Any:
    """Velocity of segment ``[k, k+1]`` of the piecewise-linear path, m/s."""
    return (p[k + 1] - p[k]) / (t[k + 1] - t[k])


def _left_velocity(t: NDArray[np.float64], p: NDArray[np.float64], at: float) -> Any:
    """Velocity of the segment that starts at the last target before ``at - EPS`` (the last
    one the smoothed chain keeps)."""
    k = int(np.clip(np.searchsorted(t, at - EPS, side="left") - 1, 0, len(t) - 2))
    return segment_velocity(t, p, k)


def _right_velocity(t: NDArray[np.float64], p: NDArray[np.float64], at: float) -> Any:
    """Velocity of the segment that ends at the first target after ``at + EPS`` (the first
    one the smoothed chain keeps)."""
    k = int(np.clip(np.searchsorted(t, at + EPS, side="right") - 1, 0, len(t) - 2))
    return segment_velocity(t, p, k)


def blend_between(
    prev: tuple[NDArray[np.float64], NDArray[np.float64]],
    after: tuple[NDArray[np.float64], NDArray[np.float64]],
    t0: float,
    t1: float,
    spacing: float,
    bar: float = math.inf,
    capped: bool = False,
) -> Blend:
    """The blend on ``[t0, t1]`` from the placed path ``prev`` (times, positions) to ``after``.

    Args:
        spacing: the longest time between samples, seconds.
        bar: the largest acceptable corner, m/s (decides ``capped`` only).
    """
    tp, pp = prev
    ta, pa = after
    p0 = path_at(tp, pp, np.array([t0]))[0]
    p1 = path_at(ta, pa, np.array([t1]))[0]
    v0, v1 = _left_velocity(tp, pp, t0), _right_velocity(ta, pa, t1)
    accel = hermite_acceleration(t0, t1, p0, v0, p1, v1)
    n = max(2, math.ceil((t1 - t0) / spacing - 1e-9))
    step = (t1 - t0) / n
    return Blend(t0, t1, p0, v0, p1, v1, accel, step, bool(capped and accel * spacing > bar))


def choose_blend(
    prev: tuple[NDArray[np.float64], NDArray[np.float64]],
    after: tuple[NDArray[np.float64], NDArray[np.float64]],
    join: float,
    spacing: float,
    limit: float,
) -> Blend:
    """The join's blend: a window symmetric about ``join`` seconds, as short as keeps the
    sampled blend's corners under ``MARGIN * limit``.

    The first try is ``corner * spacing / (MARGIN * limit)`` long (the constant-acceleration
    blend between straight ends meets the bar exactly), clamped to ``[MIN_BLEND, MAX_BLEND]``;
    while the corners ``acceleration * spacing`` are above the bar (curved ends, or a gap to
    close) the window grows by :data:`GROWTH`, up to ``MAX_BLEND`` and :data:`MAX_SHARE` of
    either piece.

    Args:
        prev, after: the placed pieces either side, ``(K,)`` seconds and ``(K, 3)`` metres.
        join: the join's time, seconds (``prev`` ends and ``after`` starts there).
        spacing: the target spacing of the two pieces, seconds.
        limit: the two clips' 99th-percentile frame-to-frame velocity change, m/s.
    """
    tp, pp = prev
    ta, pa = after
    corner = float(np.linalg.norm(segment_velocity(ta, pa, 0) - segment_velocity(tp, pp, -2)))
    bar = MARGIN * limit
    longest = min(
        0.5 * MAX_BLEND, MAX_SHARE * float(tp[-1] - tp[0]), MAX_SHARE * float(ta[-1] - ta[0])
    )
    want = corner * spacing / bar if bar > 0 else MAX_BLEND
    half = min(0.5 * float(np.clip(want, MIN_BLEND, MAX_BLEND)), longest)
    while True:
        at_cap = half >= longest * (1 - 1e-12)
        blend = blend_between(prev, after, join - half, join + half, spacing, bar, at_cap)
        if at_cap or blend.acceleration * spacing <= bar:
            return blend
        half = min(half * GROWTH, longest)
