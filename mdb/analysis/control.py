"""The control: evenly timed targets of the same K, and when DPPLA's optimum is itself nearly even.

A statistic of DPPLA's targets says something about DPPLA only if evenly timed targets of the
same count score differently. :func:`even_targets` places K targets as evenly in time as whole
samples allow, ``round(j (n - 1) / (K - 1))`` for ``j = 0 .. K - 1`` (both ends kept, like
DPPLA). On a track sampled uniformly in time their per-time density is flat, so any
correlation it has with curvature is zero or undefined; their per-length density is
``(1 / dt) / speed``, which follows curvature wherever speed does (the two-thirds law).

At rate rho a segment spans ``1 / (1 - rho)`` samples on average. Where that is a whole number
(4 at 75 %), DPPLA's optimum is nearly a regular grid (a gap one sample longer or shorter is a
25 % step, which costs more than it saves), and its statistics approach the control's:
:func:`grid_warning` says so.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mdb.errors import InvalidInputError

#: How close ``1 / (1 - rate)`` must be to a whole number for :func:`grid_warning`.
WHOLE_TOLERANCE = 1e-6


def even_targets(n: int, k: int) -> NDArray[np.int64]:
    """``(k,)`` int64 sample indices of k evenly timed targets among n samples (ends kept).

    Raises:
        InvalidInputError: ``k < 2`` or ``k > n``.
    """
    if not 2 <= k <= n:
        raise InvalidInputError(f"need 2 <= K <= n targets; got K={k}, n={n}")
    return np.asarray(np.round(np.linspace(0, n - 1, k)), dtype=np.int64)


def samples_per_segment(rate: float) -> float:
    """``1 / (1 - rate)``: the mean segment length in samples at compression rate ``rate``."""
    return 1.0 / (1.0 - rate)


def grid_warning(rate: float) -> str | None:
    """A warning where ``1 / (1 - rate)`` is a whole number of samples, else None."""
    spacing = samples_per_segment(rate)
    whole = round(spacing)
    if abs(spacing - whole) > WHOLE_TOLERANCE * spacing:
        return None
    return (
        f"1 / (1 - {rate:g}) = {whole} samples per segment is a whole number: DPPLA's optimum "
        "is then nearly a regular grid, close to the evenly timed control"
    )
