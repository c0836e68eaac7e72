"""Shape-preserving piecewise cubic Hermite interpolation (PCHIP) in numpy.

Gap filling (:func:`mdb.capture.effectors.split_and_fill`, :func:`mdb.capture.body.rigid_fill`)
interpolates across missing frames with PCHIP: it never overshoots the neighbouring samples,
so a filled gap adds no corner that DPPLA would take for a target. This is the method of
``scipy.interpolate.PchipInterpolator`` (Fritsch and Butland's weighted harmonic mean of the
neighbouring slopes inside, the three-point shape-preserving formula at the ends), written
out because importing ``scipy.interpolate`` costs about 0.65 s a process: more than the
whole ingest of a small capture with a gap (measured: a one-file ingest of
``PiG_Motion-FlatFoot-Hole.c3d`` 0.68-0.81 s with scipy's, docs/benchmarks.md). scipy's
stays the reference in the tests (equal to 1e-12).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def pchip(x: NDArray[np.float64], y: NDArray[np.float64], at: NDArray[np.float64]) -> NDArray:
    """The PCHIP interpolant through ``(x (n,), y (n,) or (n, p))`` at ``at (m,)``.

    Args:
        x: strictly increasing, ``n >= 2``.
        y: the values, one row per ``x``.
        at: where to evaluate; outside ``[x[0], x[-1]]`` the end pieces are extended, as
            scipy's ``extrapolate=True``.

    Returns:
        ``(m,)`` or ``(m, p)``, like ``y``'s rows.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    at = np.asarray(at, dtype=np.float64)
    flat = y.ndim == 1
    Y = y[:, None] if flat else y
    d = _slopes(x, Y)
    i = np.clip(np.searchsorted(x, at, side="right") - 1, 0, len(x) - 2)
    # each piece in powers of t = at - x[i], as scipy's CubicHermiteSpline holds it: a straight
    # piece (both slopes equal to the chord's) then has no cubic terms to cancel far outside
    h = (x[i + 1] - x[i])[:, None]
    t = (at - x[i])[:, None]
    m = (Y[i + 1] - Y[i]) / h
    d0, d1 = d[i], d[i + 1]
    c2 = (3 * m - 2 * d0 - d1) / h
    c3 = (d0 + d1 - 2 * m) / h**2
    out = Y[i] + t * (d0 + t * (c2 + t * c3))
    return out[:, 0] if flat else out


def _slopes(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """The derivative at each ``x`` ``(n, p)``."""
    h = np.diff(x)[:, None]
    m = np.diff(y, axis=0) / h
    if len(x) == 2:
        return np.repeat(m, 2, axis=0)
    d = np.zeros_like(y)
    w1 = 2 * h[1:] + h[:-1]
    w2 = h[1:] + 2 * h[:-1]
    sign = np.sign(m)
    flat = (sign[1:] != sign[:-1]) | (m[1:] == 0) | (m[:-1] == 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 / m[:-1] + w2 / m[1:]) / (w1 + w2)
        d[1:-1] = np.where(flat, 0.0, 1.0 / harmonic)
    d[0] = _end(h[0], h[1], m[0], m[1])
    d[-1] = _end(h[-1], h[-2], m[-1], m[-2])
    return d


def _end(
    h0: NDArray[np.float64],
    h1: NDArray[np.float64],
    m0: NDArray[np.float64],
    m1: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The three-point end slope, made shape-preserving."""
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    d = np.where(np.sign(d) != np.sign(m0), 0.0, d)
    too_steep = (np.sign(m0) != np.sign(m1)) & (np.abs(d) > 3.0 * np.abs(m0))
    return np.where(too_steep, 3.0 * m0, d)
