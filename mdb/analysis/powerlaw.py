"""Power laws fitted in log-log space: the one-third law ``v = k r**beta`` on the samples, and
the paper's target law ``v_T = k (1 / D_s)**gamma`` on the segments between targets.

Both are ordinary least-squares lines of ``log y`` on ``log x`` (natural logarithms), so the
exponent is the slope and ``k = exp(intercept)``; the 95 % interval comes from the slope's
standard error (see :mod:`mdb.analysis.regression`).

Which samples enter the one-third law: those with a defined curvature (speed above the mask of
:func:`mdb.analysis.kinematics.kinematics`), minus very low speeds (below ``min_speed`` times
the median speed, default :data:`DEFAULT_MIN_SPEED` = 10 %: pauses and cusps, where the
smoothed curvature is mostly noise) and inflections (curvature below ``min_curvature`` times
the median curvature, default :data:`DEFAULT_MIN_CURVATURE` = 10 %, i.e. radius above ten
times the median radius: near an inflection ``log r`` runs off to infinity while the speed stays
finite, and a handful of such samples would flatten the fit).

Which segments enter the target law: those whose target velocity is above ``min_speed`` times
the median target velocity (a segment over a pause has ``v_T`` near 0 and ``log v_T`` near
minus infinity).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mdb.analysis.kinematics import Kinematics
from mdb.analysis.regression import Fit, fit_line
from mdb.errors import InvalidInputError

#: Samples (and segments) slower than this fraction of the median are left out of the fits.
DEFAULT_MIN_SPEED = 0.1
#: Samples with curvature below this fraction of the median (inflections) are left out.
DEFAULT_MIN_CURVATURE = 0.1


@dataclass(frozen=True)
class PowerLaw:
    """``y = gain * x**exponent``, fitted as a line in log-log space.

    Attributes:
        exponent: the slope of ``log y`` on ``log x`` (beta, or gamma).
        gain: ``k = exp(intercept)``, in the units of y over those of x to the exponent.
        fit: the underlying log-log :class:`Fit` (its ``ci`` is the exponent's interval, its
            ``r`` the log-log correlation, its ``n`` the points used).
    """

    exponent: float
    gain: float
    fit: Fit

    @property
    def ci(self) -> tuple[float, float]:
        """The exponent's 95 % confidence interval."""
        return self.fit.ci

    def to_json(self) -> dict[str, Any]:
        f = self.fit
        return {
            "exponent": self.exponent,
            "gain": self.gain,
            "ci": list(f.ci),
            "r": f.r,
            "p_value": f.p_value,
            "n": f.n,
        }


def fit_power_law(x: ArrayLike, y: ArrayLike) -> PowerLaw:
    """Fit ``y = k x**exponent`` by least squares on ``(log x, log y)``.

    Args:
        x: ``(m,)`` positive finite values.
        y: ``(m,)`` positive finite values.

    Raises:
        InvalidInputError: a value that is not positive and finite, or fewer than 2 points.
    """
    xa = np.asarray(x, dtype=np.float64)
    ya = np.asarray(y, dtype=np.float64)
    if not ((xa > 0).all() and (ya > 0).all() and np.isfinite(xa).all() and np.isfinite(ya).all()):
        raise InvalidInputError("a power law needs positive, finite x and y")
    fit = fit_line(np.log(xa), np.log(ya))
    return PowerLaw(exponent=fit.slope, gain=math.exp(fit.intercept), fit=fit)


def law_samples(
    kin: Kinematics,
    *,
    min_speed: float = DEFAULT_MIN_SPEED,
    min_curvature: float = DEFAULT_MIN_CURVATURE,
) -> NDArray[np.bool_]:
    """``(n,)`` bool: the samples the one-third law is fitted on (see the module docstring)."""
    for name, value in (("min_speed", min_speed), ("min_curvature", min_curvature)):
        if not 0 <= value < 1:
            raise InvalidInputError(f"{name} must be a fraction in [0, 1), not {value!r}")
    ok = kin.valid.copy()
    if not ok.any():
        return ok
    speed_floor = min_speed * float(np.median(kin.speed))
    curvature_floor = min_curvature * float(np.median(kin.curvature[ok]))
    ok &= kin.speed > speed_floor
    ok[ok] &= kin.curvature[ok] > max(curvature_floor, 0.0)
    return np.asarray(ok & (kin.curvature > 0), dtype=bool)


def speed_curvature_law(
    kin: Kinematics,
    *,
    min_speed: float = DEFAULT_MIN_SPEED,
    min_curvature: float = DEFAULT_MIN_CURVATURE,
) -> PowerLaw:
    """The one-third power law ``speed = k radius**beta`` on the samples.

    Args:
        kin: the path's :class:`Kinematics`.
        min_speed: leave out samples slower than this fraction of the median speed.
        min_curvature: leave out samples whose curvature is below this fraction of the median
            (inflections).

    Returns:
        The :class:`PowerLaw`; its exponent is beta (1/3 for the two-thirds law).

    Raises:
        InvalidInputError: fewer than 3 samples pass the thresholds.
    """
    keep = law_samples(kin, min_speed=min_speed, min_curvature=min_curvature)
    if keep.sum() < 3:
        raise InvalidInputError(
            f"only {int(keep.sum())} samples have a usable speed and curvature for the power law"
        )
    return fit_power_law(kin.radius[keep], kin.speed[keep])


def target_velocity(
    target_times: ArrayLike, target_points: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The target-based velocity of each segment between consecutive targets.

    Args:
        target_times: ``(K,)`` strictly increasing seconds.
        target_points: ``(K, p)`` positions (metres).

    Returns:
        ``(v_T (K-1,), midpoints (K-1,))``: chord length over duration, m/s, and the segment
        midpoint times, seconds.
    """
    tt = np.asarray(target_times, dtype=np.float64)
    pts = np.asarray(target_points, dtype=np.float64)
    if pts.ndim != 2 or tt.ndim != 1 or pts.shape[0] != tt.shape[0] or tt.shape[0] < 2:
        raise InvalidInputError(
            f"need (K,) times and (K, p) points with K >= 2; got {tt.shape}, {pts.shape}"
        )
    dt = np.diff(tt)
    if not (dt > 0).all():
        raise InvalidInputError("target times must be strictly increasing")
    v = np.linalg.norm(np.diff(pts, axis=0), axis=1) / dt
    return np.asarray(v, dtype=np.float64), 0.5 * (tt[1:] + tt[:-1])


def target_law(
    velocity: ArrayLike,
    inverse_density: ArrayLike,
    *,
    min_speed: float = DEFAULT_MIN_SPEED,
) -> PowerLaw:
    """The paper's target law ``v_T = k (1 / D_s)**gamma``.

    Args:
        velocity: ``(K-1,)`` target velocities, m/s (from :func:`target_velocity`).
        inverse_density: ``(K-1,)`` ``1 / D`` at each segment's midpoint, seconds per target.
        min_speed: leave out segments slower than this fraction of the median ``v_T``.

    Returns:
        The :class:`PowerLaw`; its exponent is gamma.

    Raises:
        InvalidInputError: shapes that differ, or fewer than 3 segments pass the threshold.
    """
    v = np.asarray(velocity, dtype=np.float64)
    s = np.asarray(inverse_density, dtype=np.float64)
    if v.shape != s.shape or v.ndim != 1:
        raise InvalidInputError(
            f"velocity and inverse density differ in shape: {v.shape}, {s.shape}"
        )
    keep = (v > min_speed * float(np.median(v))) & (v > 0) & np.isfinite(s) & (s > 0)
    if keep.sum() < 3:
        raise InvalidInputError(f"only {int(keep.sum())} segments move enough for the target law")
    return fit_power_law(s[keep], v[keep])
