"""Correlations and log-log slopes computed row by row, so that one call serves a series and all
of its bootstrap resamples.

- ``pearson``: Pearson's r of x and y.
- ``spearman``: Pearson's r of their ranks (ties broken by order; the series compared here are
  continuous, so ties are rare).
- ``loglog``: Pearson's r of ``log x`` and ``log y`` (only where both are positive).

:func:`log_slope` is the least-squares slope of ``log y`` on ``log x``: the exponent of
``y ~ x**slope``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from mdb.errors import InvalidInputError

Correlation = Literal["pearson", "spearman", "loglog"]
CORRELATIONS: tuple[str, ...] = ("pearson", "spearman", "loglog")


def _rows(a: NDArray[np.float64]) -> NDArray[np.float64]:
    return a[None, :] if a.ndim == 1 else a


def _spread(ss: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Rows whose standard deviation is above 1e-7 of their largest magnitude."""
    rms = np.sqrt(ss / a.shape[1])
    return np.asarray(rms > 1e-7 * np.abs(a).max(axis=1))


def pearson_rows(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pearson's r of each row pair: ``(R, m), (R, m) -> (R,)`` (NaN where a row is constant)."""
    xr, yr = _rows(x), _rows(y)
    xc = xr - xr.mean(axis=1, keepdims=True)
    yc = yr - yr.mean(axis=1, keepdims=True)
    sxx, syy = (xc * xc).sum(axis=1), (yc * yc).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = (xc * yc).sum(axis=1) / np.sqrt(sxx * syy)
    # a row constant to rounding has no correlation, whatever its rounding noise says
    r[~(_spread(sxx, xr) & _spread(syy, yr))] = np.nan
    return np.asarray(np.clip(r, -1.0, 1.0))


def ranks(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Ranks 0 .. m-1 along the last axis (ties broken by order), float64."""
    return np.argsort(np.argsort(a, axis=-1, kind="stable"), axis=-1).astype(np.float64)


def correlate_rows(
    x: NDArray[np.float64], y: NDArray[np.float64], kind: Correlation
) -> NDArray[np.float64]:
    """The ``kind`` correlation of each row pair (``loglog``: rows must be positive)."""
    if kind == "pearson":
        return pearson_rows(x, y)
    if kind == "spearman":
        return pearson_rows(ranks(_rows(x)), ranks(_rows(y)))
    if kind == "loglog":
        return pearson_rows(np.log(x), np.log(y))
    raise InvalidInputError(f"unknown correlation {kind!r}; choose from {', '.join(CORRELATIONS)}")


def slope_rows(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Least-squares slope of y on x per row, ``(R,)``; NaN where x is constant to 1e-6."""
    xr, yr = _rows(x), _rows(y)
    xc = xr - xr.mean(axis=1, keepdims=True)
    yc = yr - yr.mean(axis=1, keepdims=True)
    den = (xc * xc).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = (xc * yc).sum(axis=1) / den
    # x constant to 1e-6 (log x of evenly timed segments, say) has no slope
    slope[~(den > 1e-12 * xr.shape[1])] = np.nan
    return np.asarray(slope)


def log_slope(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Least-squares slope of ``log y`` on ``log x`` per row (x and y positive), ``(R,)``."""
    return slope_rows(np.log(x), np.log(y))
