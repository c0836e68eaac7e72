"""Confidence intervals for statistics of serially correlated series: the moving-block bootstrap.

Neighbouring samples of a smoothed track are strongly correlated, so an interval that treats
them as independent is several times too narrow. The moving-block bootstrap (Kuensch 1989)
resamples whole blocks of ``b`` consecutive points (all series of a statistic together, so
pairs stay pairs), which keeps the dependence within a block. The block length comes from the
data: the automatic rule of Politis and White (2004), with the correction of Patton, Politis
and White (2009), for the circular / moving-block bootstrap:

    b = (2 G**2 / D)**(1/3) * m**(1/3),   G = sum_k lambda(k/M) |k| R(k),
    D = (4/3) g0**2,                      g0 = sum_k lambda(k/M) R(k),

where ``R`` is the autocovariance, ``lambda`` the flat-top lag window (1 up to 1/2, then
falling linearly to 0 at 1) and ``M = 2 m_hat``, with ``m_hat`` the first lag after which
``K_N = max(5, sqrt(log10 m))`` autocorrelations in a row stay inside
``+- 2 sqrt(log10(m) / m)``. ``b`` is clipped to ``[1, m / 3]``.

Why not the lag where the autocorrelation first drops below 1/e: on an AR(1) series with
coefficient 0.8 that lag is 4.5, and blocks of 5 recover only 40 % of the variance of the mean
(``1 + 2 sum_{k<5} (1 - k/5) 0.8**k = 3.6`` against ``(1 + 0.8) / (1 - 0.8) = 9``); the
Politis-White block for m = 1000 is about 31, which recovers 86 %.

The interval is the percentile interval of the statistic over the resamples; resamples where
the statistic is undefined (NaN) are dropped. Everything is seeded.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mdb.errors import InvalidInputError

#: Default number of bootstrap resamples.
DEFAULT_RESAMPLES = 500
#: Default confidence level.
DEFAULT_CONFIDENCE = 0.95

METHOD = "moving-block bootstrap, percentile interval"
BLOCK_RULE = "Politis-White (2004; corrected 2009) automatic block length, max over the series"

#: A statistic of ``(R, m)`` resampled series, one value per row: ``(R,)``.
RowStatistic = Callable[..., NDArray[np.float64]]


@dataclass(frozen=True)
class Uncertainty:
    """How intervals are estimated.

    Attributes:
        resamples: bootstrap resamples per statistic (0: no intervals, all NaN).
        seed: seed of the random generator (each statistic draws from its own stream).
        confidence: level of the intervals, in (0, 1).
    """

    resamples: int = DEFAULT_RESAMPLES
    seed: int = 0
    confidence: float = DEFAULT_CONFIDENCE

    def __post_init__(self) -> None:
        if self.resamples < 0:
            raise InvalidInputError(f"resamples must be >= 0, not {self.resamples}")
        if not 0 < self.confidence < 1:
            raise InvalidInputError(f"confidence must be in (0, 1), not {self.confidence!r}")

    def to_json(self) -> dict[str, Any]:
        return {
            "method": METHOD,
            "block_rule": BLOCK_RULE,
            "resamples": self.resamples,
            "seed": self.seed,
            "confidence": self.confidence,
        }


@dataclass(frozen=True)
class Interval:
    """A bootstrap interval.

    Attributes:
        low: lower end (NaN when it could not be estimated).
        high: upper end.
        block: the block length used, in points.
    """

    low: float
    high: float
    block: int

    @property
    def ci(self) -> tuple[float, float]:
        return (self.low, self.high)


def _flat_top(t: NDArray[np.float64]) -> NDArray[np.float64]:
    a = np.abs(t)
    return np.asarray(np.where(a <= 0.5, 1.0, np.where(a <= 1.0, 2.0 * (1.0 - a), 0.0)))


def politis_white_block(series: ArrayLike) -> int:
    """The Politis-White block length of one series, in points (see the module docstring).

    Args:
        series: ``(m,)`` finite values in their time order.

    Returns:
        The block length, ``1 <= b <= max(1, m // 3)``; 1 for a constant series.
    """
    x = np.asarray(series, dtype=np.float64)
    m = x.shape[0]
    if x.ndim != 1 or m < 4 or not np.isfinite(x).all():
        raise InvalidInputError(f"a block length needs a finite (m >= 4,) series; got {x.shape}")
    x = x - x.mean()
    var = float(x @ x) / m
    if var <= 0:
        return 1
    max_lag = min(m - 1, max(20, int(math.ceil(3 * math.sqrt(m))) + 10))
    spectrum = np.fft.rfft(x, 2 * m)
    acov = np.fft.irfft(spectrum * np.conj(spectrum))[: max_lag + 1] / m
    rho = acov / acov[0]
    kn = max(5, int(math.ceil(math.sqrt(math.log10(m)))))
    threshold = 2.0 * math.sqrt(math.log10(m) / m)
    small = np.abs(rho[1:]) < threshold
    m_hat = -1
    for lag in range(1, max_lag - kn + 1):
        if small[lag - 1 : lag - 1 + kn].all():
            m_hat = lag - 1
            break
    cap = max(1, m // 3)
    if m_hat < 0:
        # the autocorrelation never settles within the lags looked at (a periodic or very
        # smooth series): blocks as long as the rule allows
        return cap
    big_m = min(2 * max(m_hat, 1), max_lag)
    lags = np.arange(-big_m, big_m + 1)
    weights = _flat_top(lags / big_m)
    r = acov[np.abs(lags)]
    g0 = float((weights * r).sum())
    g = float((weights * np.abs(lags) * r).sum())
    if g == 0:
        return 1
    if g0 <= 0:
        # no power at frequency 0 left after the lag window: an oscillating series
        return cap
    b = (2.0 * g * g / ((4.0 / 3.0) * g0 * g0)) ** (1 / 3) * m ** (1 / 3)
    return int(min(max(1, math.ceil(b)), cap))


def block_length(*series: ArrayLike) -> int:
    """The largest Politis-White block over several series of one length."""
    return max(politis_white_block(s) for s in series)


def block_indices(m: int, block: int, resamples: int, rng: np.random.Generator) -> NDArray[np.intp]:
    """``(resamples, m)`` indices of moving-block resamples of a series of length ``m``.

    Each row is ``ceil(m / block)`` blocks of consecutive indices, each starting uniformly in
    ``[0, m - block]``, joined and cut to ``m``.
    """
    block = min(max(1, block), m)
    n_blocks = -(-m // block)
    starts = rng.integers(0, m - block + 1, size=(resamples, n_blocks))
    rows = (starts[:, :, None] + np.arange(block)[None, None, :]).reshape(resamples, -1)
    return np.asarray(rows[:, :m], dtype=np.intp)


def bootstrap_interval(
    statistic: RowStatistic,
    series: tuple[NDArray[np.float64], ...],
    *,
    uncertainty: Uncertainty,
    stream: int = 0,
    block: int | None = None,
) -> Interval:
    """The moving-block bootstrap interval of a statistic of paired series.

    Args:
        statistic: maps ``(R, m)`` arrays (one per series, resampled alike) to ``(R,)``.
        series: the ``(m,)`` series in their time order.
        uncertainty: resamples, seed and level.
        stream: which random stream of ``uncertainty.seed`` to draw from (one per statistic,
            so adding a statistic does not change the others' intervals).
        block: the block length; by default :func:`block_length` of the series.

    Returns:
        The :class:`Interval` (NaN ends with no resamples, or fewer than 4 points).
    """
    m = series[0].shape[0]
    if m < 4 or uncertainty.resamples == 0:
        return Interval(math.nan, math.nan, 1)
    b = block if block is not None else block_length(*series)
    rng = np.random.default_rng([uncertainty.seed, stream])
    idx = block_indices(m, b, uncertainty.resamples, rng)
    values = statistic(*(s[idx] for s in series))
    values = values[np.isfinite(values)]
    if values.size < max(10, uncertainty.resamples // 2):
        return Interval(math.nan, math.nan, b)
    tail = 50.0 * (1.0 - uncertainty.confidence)
    low, high = np.percentile(values, [tail, 100.0 - tail])
    return Interval(float(low), float(high), b)
