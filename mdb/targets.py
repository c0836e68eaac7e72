"""Target-path geometry: the one type for a target sequence, shared by retrieval and the composer.

A DPPLA target sequence is a piecewise-linear path in time: target times ``(K,)`` seconds and
target positions ``(K, p)`` metres (``p = 3`` per stacked point). This module owns the rules
that several stages need: where the path is at a time, the part of it inside a span, the time
of a target, and the names of the axes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from mdb.errors import InvalidInputError

#: Column of each named axis in a 3-D point.
AXES: dict[str, int] = {"x": 0, "y": 1, "z": 2}


def target_times(start_time: float, indices: NDArray[np.int64], rate: float) -> NDArray[np.float64]:
    """The times (s) of targets at sample ``indices`` of a track starting at ``start_time`` (s)
    sampled at ``rate`` (Hz): how the store keeps them and how every stage reads them."""
    return float(start_time) + np.asarray(indices, dtype=np.float64) / float(rate)


def path_at(
    times: NDArray[np.float64], coords: NDArray[np.float64], t: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The piecewise-linear path through ``(times (K,), coords (K, p))`` at times ``t (m,)``:
    ``(m, p)``, held constant outside the path's span."""
    return np.column_stack([np.interp(t, times, coords[:, d]) for d in range(coords.shape[1])])


class TargetPath(NamedTuple):
    """A target sequence: ``times (K,)`` seconds, increasing, and ``coords (K, p)`` metres.

    A named pair, so ``times, coords = path`` works where only the arrays are wanted.
    """

    times: NDArray[np.float64]
    coords: NDArray[np.float64]

    @property
    def start(self) -> float:
        """Time of the first target, s."""
        return float(self.times[0])

    @property
    def end(self) -> float:
        """Time of the last target, s."""
        return float(self.times[-1])

    @property
    def duration(self) -> float:
        """Seconds from the first target to the last."""
        return float(self.times[-1] - self.times[0])

    def excerpt(self, start: float, end: float) -> TargetPath:
        """The path over ``[start, end]`` seconds: see :func:`excerpt`."""
        return excerpt(self.times, self.coords, start, end)


def excerpt(
    times: NDArray[np.float64], coords: NDArray[np.float64], start: float, end: float
) -> TargetPath:
    """The targets inside ``[start, end]`` seconds, with the path's points at both ends added.

    Raises:
        InvalidInputError: an empty span, or one outside the path's times.
    """
    if not end > start:
        raise InvalidInputError(f"the part {start:g}-{end:g} s is empty")
    if start < times[0] - 1e-9 or end > times[-1] + 1e-9:
        raise InvalidInputError(
            f"the part {start:g}-{end:g} s is outside the clip ({times[0]:g}-{times[-1]:g} s)"
        )
    inside = (times > start) & (times < end)
    t = np.concatenate([[start], times[inside], [end]])
    return TargetPath(t, path_at(times, coords, t))
