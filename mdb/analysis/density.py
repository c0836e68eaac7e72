"""The target density function along time, and its regression on curvature (the paper's Table 1).

The density ``D(t)`` (targets per second) is a Gaussian kernel estimate over the target times,
with bandwidth ``h = bandwidth * mean target spacing`` (default :data:`DEFAULT_BANDWIDTH` = 2):

    D(t) = sum_k exp(-(t - t_k)**2 / (2 h**2)) / (sqrt(2 pi) h)

summed over the targets and their mirror images about both ends of the track (a target on an
end is its own image and is counted once). Why this estimator: the density is compared with
curvature, a smooth function of time, so it should be smooth too; below the target spacing it
is not defined at all, which is why the bandwidth is tied to that spacing. Two spacings is about
the paper's band (``ceil(2 (n - 1) / (K - 1))`` samples, the longest segment DPPLA may use): at
rho = 65-85 % a segment spans only 3 to 7 samples, so single spacings are quantised to whole
samples and a narrower kernel mostly shows that rounding. The mirror images remove the drop to
one half that a plain kernel estimate has at the ends, so evenly spaced targets give a density
flat to rounding error. Its integral over the track is K - 1, one per segment.

``method="spacing"`` gives the other classic estimate, ``1 / (t_{k+1} - t_k)`` at each segment
midpoint, linearly interpolated (flat beyond the first and last midpoints): no parameter, but
as jumpy as DPPLA's choices; ``scripts/reproduce_paper.py`` reports both.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mdb.analysis.regression import Fit, fit_line
from mdb.errors import InvalidInputError

#: Kernel bandwidth, in mean target spacings.
DEFAULT_BANDWIDTH = 2.0

DensityMethod = Literal["kde", "spacing"]
METHODS: tuple[str, ...] = ("kde", "spacing")

_CHUNK = 256
_REACH = 8.0


def _checked_targets(target_times: ArrayLike) -> NDArray[np.float64]:
    tt = np.asarray(target_times, dtype=np.float64)
    if tt.ndim != 1 or tt.shape[0] < 2:
        raise InvalidInputError(f"need at least 2 target times in a 1-D array; got {tt.shape}")
    if not np.isfinite(tt).all():
        raise InvalidInputError("target times must be finite")
    if not (np.diff(tt) > 0).all():
        raise InvalidInputError("target times must be strictly increasing")
    return tt


def mean_spacing(target_times: ArrayLike) -> float:
    """Mean time between consecutive targets, seconds: ``(t_last - t_first) / (K - 1)``."""
    tt = _checked_targets(target_times)
    return float((tt[-1] - tt[0]) / (tt.shape[0] - 1))


def target_density(
    target_times: ArrayLike,
    times: ArrayLike,
    *,
    method: DensityMethod = "kde",
    bandwidth: float = DEFAULT_BANDWIDTH,
    span: tuple[float, float] | None = None,
) -> NDArray[np.float64]:
    """The target density at the given times (see the module docstring).

    Args:
        target_times: ``(K,)`` strictly increasing seconds, ``K >= 2``.
        times: ``(m,)`` seconds at which to evaluate it (the samples' times, say).
        method: ``"kde"`` (Gaussian kernel, mirrored at the ends) or ``"spacing"``.
        bandwidth: kernel bandwidth in mean target spacings (``"kde"`` only), ``> 0``.
        span: ``(start, end)`` seconds of the track, the mirrors of the kernel estimate; by
            default the first and last target times (DPPLA always keeps both end samples).

    Returns:
        ``(m,)`` float64 targets per second.

    Raises:
        InvalidInputError: fewer than 2 targets, unsorted or non-finite times, an unknown
            method or a bandwidth that is not positive.
    """
    tt = _checked_targets(target_times)
    at = np.asarray(times, dtype=np.float64)
    if method == "spacing":
        gaps = np.diff(tt)
        return np.asarray(np.interp(at, 0.5 * (tt[1:] + tt[:-1]), 1.0 / gaps), dtype=np.float64)
    if method != "kde":
        raise InvalidInputError(f"unknown density method {method!r}; methods: {', '.join(METHODS)}")
    if not (math.isfinite(bandwidth) and bandwidth > 0):
        raise InvalidInputError(f"bandwidth must be > 0 mean spacings, not {bandwidth!r}")
    start, end = (float(tt[0]), float(tt[-1])) if span is None else span
    return kernel_density(tt, at, width=bandwidth * mean_spacing(tt), span=(start, end))


def kernel_density(
    positions: ArrayLike, at: ArrayLike, *, width: float, span: tuple[float, float]
) -> NDArray[np.float64]:
    """The mirrored Gaussian kernel estimate of the module docstring, in any coordinate.

    Args:
        positions: ``(K,)`` non-decreasing target positions (seconds, or metres of arc length;
            equal positions are allowed, as where the path stands still).
        at: ``(m,)`` positions at which to evaluate it, same unit.
        width: the kernel's standard deviation h, same unit, ``> 0``.
        span: ``(start, end)`` of the track in that coordinate, the mirrors.

    Returns:
        ``(m,)`` float64 targets per unit of the coordinate.

    Raises:
        InvalidInputError: a width that is not positive or a span that does not run forwards.
    """
    tt = np.asarray(positions, dtype=np.float64)
    at = np.asarray(at, dtype=np.float64)
    start, end = span
    if not start < end:
        raise InvalidInputError(f"span must run forwards; got {span!r}")
    if not (math.isfinite(width) and width > 0):
        raise InvalidInputError(f"kernel width must be > 0, not {width!r}")
    h = width
    inner = tt[(tt > start) & (tt < end)]
    centres = np.concatenate([2 * start - inner, tt, 2 * end - inner])
    centres.sort()
    out = np.empty(at.shape, dtype=np.float64)
    flat_in, flat_out = at.reshape(-1), out.reshape(-1)
    order = np.argsort(flat_in, kind="stable")
    sorted_in = flat_in[order]
    values = np.empty_like(sorted_in)
    for lo in range(0, sorted_in.shape[0], _CHUNK):
        chunk = sorted_in[lo : lo + _CHUNK]
        # kernels beyond _REACH widths add less than exp(-32) = 1e-14 of a kernel's peak
        first = np.searchsorted(centres, chunk[0] - _REACH * h, side="left")
        last = np.searchsorted(centres, chunk[-1] + _REACH * h, side="right")
        u = (chunk[:, None] - centres[None, first:last]) / h
        values[lo : lo + _CHUNK] = np.exp(-0.5 * u * u).sum(axis=1)
    flat_out[order] = values
    return out / (math.sqrt(2 * math.pi) * h)


def curvature_fit(density: ArrayLike, curvature: ArrayLike) -> Fit:
    """Regress target density on curvature, each divided by its maximum: a row of Table 1.

    Args:
        density: ``(n,)`` targets per second at the samples.
        curvature: ``(n,)`` 1/m at the same samples; NaN (masked) samples are left out.

    Returns:
        The :class:`Fit` of ``density / max(density)`` on ``curvature / max(curvature)``; its
        ``r`` is the paper's density-curvature correlation (unchanged by the scaling).

    Raises:
        InvalidInputError: arrays of different shapes or fewer than 3 usable samples.
    """
    d = np.asarray(density, dtype=np.float64)
    c = np.asarray(curvature, dtype=np.float64)
    if d.shape != c.shape or d.ndim != 1:
        raise InvalidInputError(
            f"density and curvature must be (n,) alike; got {d.shape}, {c.shape}"
        )
    keep = np.isfinite(c) & np.isfinite(d)
    if keep.sum() < 3 or not (c[keep] > 0).any():
        raise InvalidInputError("too few samples with a defined, non-zero curvature to regress on")
    d, c = d[keep], c[keep]
    return fit_line(c / c.max(), d / d.max())
