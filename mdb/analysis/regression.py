"""Ordinary least-squares lines with their Pearson r, p-value and 95 % confidence interval.

The interval is ``slope +- t(0.975, n - 2) * stderr``, from the regression's standard error. It
assumes independent residuals; consecutive samples of a smooth path are not independent, so
on samples the interval is narrower than the true uncertainty (see docs/analysis.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats

from mdb.errors import InvalidInputError

#: Confidence level of :attr:`Fit.ci`.
CONFIDENCE = 0.95


@dataclass(frozen=True)
class Fit:
    """A fitted line ``y = slope * x + intercept``.

    Attributes:
        slope: the least-squares slope (units of y per unit of x).
        intercept: y at x = 0.
        r: Pearson correlation of x and y.
        p_value: two-sided p-value of the null hypothesis slope = 0 (Wald test, t distribution).
        stderr: standard error of the slope.
        ci: the 95 % confidence interval of the slope, ``(low, high)``.
        n: the number of points fitted.
    """

    slope: float
    intercept: float
    r: float
    p_value: float
    stderr: float
    ci: tuple[float, float]
    n: int

    def to_json(self) -> dict[str, Any]:
        """The fit as JSON-ready numbers (``ci`` as a two-element list)."""
        return {
            "slope": self.slope,
            "intercept": self.intercept,
            "r": self.r,
            "p_value": self.p_value,
            "stderr": self.stderr,
            "ci": list(self.ci),
            "n": self.n,
        }


def fit_line(x: ArrayLike, y: ArrayLike) -> Fit:
    """Least-squares line through ``(x, y)``.

    Args:
        x: ``(m,)`` finite values, not all equal.
        y: ``(m,)`` finite values.

    Returns:
        The :class:`Fit`; for ``m < 3`` no interval can be estimated and ``stderr`` and ``ci``
        are NaN (so is ``r`` when ``y`` is constant).

    Raises:
        InvalidInputError: shapes that differ, fewer than 2 points, NaN or inf, or constant x.
    """
    xa = np.asarray(x, dtype=np.float64)
    ya = np.asarray(y, dtype=np.float64)
    if xa.ndim != 1 or xa.shape != ya.shape:
        raise InvalidInputError(f"x and y must be 1-D of one length; got {xa.shape}, {ya.shape}")
    m = xa.shape[0]
    if m < 2:
        raise InvalidInputError(f"a line needs at least 2 points; got {m}")
    if not (np.isfinite(xa).all() and np.isfinite(ya).all()):
        raise InvalidInputError("x and y must be finite")
    if np.ptp(xa) == 0:
        raise InvalidInputError("x is constant: the slope is undefined")
    if m == 2 or np.ptp(ya) == 0:
        slope, intercept = np.polyfit(xa, ya, 1)
        nan = math.nan
        return Fit(float(slope), float(intercept), nan, nan, nan, (nan, nan), m)
    res = stats.linregress(xa, ya)
    half = float(stats.t.ppf(0.5 + CONFIDENCE / 2, m - 2)) * float(res.stderr)
    slope = float(res.slope)
    return Fit(
        slope=slope,
        intercept=float(res.intercept),
        r=float(res.rvalue),
        p_value=float(res.pvalue),
        stderr=float(res.stderr),
        ci=(slope - half, slope + half),
        n=m,
    )
