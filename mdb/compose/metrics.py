"""How smooth a target path is: its frame-to-frame velocity changes and jerk on a uniform grid.

A target sequence is played as the piecewise-linear path through its targets, so its velocity
changes only at the targets. Sampled at a frame rate, the path's finite-difference velocity
changes from one frame to the next by the corner's size at the frames around a target and by
nothing in between. These numbers are what the composer compares at its joins against the
clips' own (docs/compose.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mdb.targets import path_at

#: The percentile of a clip's own frame-to-frame velocity changes a join is compared with.
PERCENTILE = 99.0


@dataclass(frozen=True, eq=False)
class FrameDerivatives:
    """Finite differences of a path sampled on a uniform grid.

    Attributes:
        times: ``(n,)`` grid times, seconds.
        dv: ``(n - 2,)`` ``|v[k+1] - v[k]|`` in m/s, where ``v[k]`` is the velocity of frame
            interval ``[k, k+1]``; element ``k`` sits at ``times[k+1]``.
        jerk: ``(n - 3,)`` ``|a[k+1] - a[k]| * rate`` in m/s^3 with ``a = dv * rate``
            (signed differences); element ``k`` sits halfway between ``times[k+1]`` and
            ``times[k+2]``.
    """

    times: NDArray[np.float64]
    dv: NDArray[np.float64]
    jerk: NDArray[np.float64]

    def dv_within(self, start: float, end: float) -> float:
        """Largest velocity change at the frames in ``[start, end]`` seconds (0 if none)."""
        t = self.times[1:-1]
        inside = (t >= start) & (t <= end)
        return float(self.dv[inside].max()) if inside.any() else 0.0

    def jerk_within(self, start: float, end: float) -> float:
        """Largest jerk at the frames in ``[start, end]`` seconds (0 if none)."""
        t = 0.5 * (self.times[1:-2] + self.times[2:-1])
        inside = (t >= start) & (t <= end)
        return float(self.jerk[inside].max()) if inside.any() else 0.0


def grid(start: float, end: float, rate: float) -> NDArray[np.float64]:
    """Frame times from ``start`` to ``end`` seconds at ``rate`` Hz, ``end`` included."""
    n = int(np.floor((end - start) * rate + 1e-6)) + 1
    t: NDArray[np.float64] = start + np.arange(n, dtype=np.float64) / rate
    if end - t[-1] > 1e-9:
        t = np.append(t, end)
    return t


def frame_derivatives(
    times: NDArray[np.float64], coords: NDArray[np.float64], rate: float
) -> FrameDerivatives:
    """Velocity changes and jerk of the piecewise-linear path through targets, per frame.

    Args:
        times: ``(K,)`` target times, seconds, increasing.
        coords: ``(K, 3)`` target positions, metres.
        rate: the sampling rate, Hz.
    """
    t = grid(float(times[0]), float(times[-1]), rate)
    p = path_at(times, coords[:, :3], t)
    v = np.diff(p, axis=0) / np.diff(t)[:, None]
    dv_vec = np.diff(v, axis=0)
    dv = np.linalg.norm(dv_vec, axis=1)
    jerk = np.linalg.norm(np.diff(dv_vec, axis=0), axis=1) * rate * rate
    return FrameDerivatives(t, dv, jerk)


def own_percentiles(
    times: NDArray[np.float64], coords: NDArray[np.float64], rate: float
) -> tuple[float, float]:
    """A clip's own 99th-percentile frame-to-frame velocity change (m/s) and jerk (m/s^3)."""
    d = frame_derivatives(times, coords, rate)
    dv = float(np.percentile(d.dv, PERCENTILE)) if d.dv.size else 0.0
    jerk = float(np.percentile(d.jerk, PERCENTILE)) if d.jerk.size else 0.0
    return dv, jerk
