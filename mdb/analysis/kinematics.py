"""Tangential velocity and curvature of a sampled path, from Savitzky-Golay derivatives.

The derivatives are those of a local polynomial (degree ``polyorder``, default 3) fitted by
least squares over a sliding window of ``window`` seconds (default :data:`DEFAULT_WINDOW`,
0.1 s: 10 samples at 100 Hz, 13 at 125 Hz), which smooths marker and tablet noise before it is
differentiated twice. Curvature is ``|x' x x''| / |x'|**3`` in 3-D, ``|x'y'' - y'x''| / |x'|**3``
in 2-D, and ``sqrt(|x'|**2 |x''|**2 - (x'.x'')**2) / |x'|**3`` (the same quantity by Lagrange's
identity) for more columns. The smoothing has a small bias on fast curves: on a circle whose
window spans 0.28 rad, curvature comes out 0.1 % low (the same everywhere on the circle, so
exponents of power laws are unaffected).

Where the speed vanishes (a pause, a cusp) curvature is undefined, and where it is small the
noise left after smoothing dominates it: samples slower than ``min_speed`` times the track's
median speed (default :data:`DEFAULT_MIN_SPEED`, 5 %) get NaN curvature and radius.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import savgol_filter

from mdb.errors import InvalidInputError

#: Savitzky-Golay window, seconds.
DEFAULT_WINDOW = 0.1
#: Degree of the Savitzky-Golay polynomial (3: the second derivative is still smoothed).
DEFAULT_POLYORDER = 3
#: Curvature is masked below this fraction of the median speed.
DEFAULT_MIN_SPEED = 0.05


@dataclass(frozen=True, eq=False)
class Kinematics:
    """Smoothed derivatives of a path at each of its n samples.

    Attributes:
        velocity: ``(n, p)`` float64, units per second (m/s for a track).
        acceleration: ``(n, p)`` float64, units per second squared.
        speed: ``(n,)`` float64, tangential velocity ``|x'|``, units per second.
        curvature: ``(n,)`` float64, 1 / units (1/m); NaN where the speed is below the mask.
        window: the Savitzky-Golay window actually used, in samples (odd).
    """

    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    speed: NDArray[np.float64]
    curvature: NDArray[np.float64]
    window: int

    @property
    def valid(self) -> NDArray[np.bool_]:
        """``(n,)`` bool: True where curvature is defined (finite)."""
        return np.asarray(np.isfinite(self.curvature), dtype=bool)

    @property
    def radius(self) -> NDArray[np.float64]:
        """``(n,)`` float64 radius of curvature ``1 / curvature``, units (m); inf on a straight
        stretch, NaN where curvature is masked."""
        with np.errstate(divide="ignore"):
            return np.asarray(1.0 / self.curvature, dtype=np.float64)


def window_samples(window: float, rate: float, n: int, polyorder: int) -> int:
    """The odd number of samples closest to ``window * rate``, at least ``polyorder + 2`` and at
    most ``n`` (shrunk to fit a short track)."""
    length = max(int(round(window * rate)), polyorder + 2)
    if length % 2 == 0:
        length += 1
    if length > n:
        length = n if n % 2 else n - 1
    if length <= polyorder:
        raise InvalidInputError(
            f"a track of {n} samples is too short for a degree-{polyorder} Savitzky-Golay fit"
        )
    return length


def _curvature_numerator(v: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.float64]:
    """``|v x a|`` row by row (in any dimension, by Lagrange's identity above 3)."""
    p = v.shape[1]
    if p == 2:
        return np.abs(v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0])
    if p == 3:
        return np.asarray(np.linalg.norm(np.cross(v, a), axis=1), dtype=np.float64)
    vv = np.einsum("ij,ij->i", v, v)
    aa = np.einsum("ij,ij->i", a, a)
    va = np.einsum("ij,ij->i", v, a)
    return np.sqrt(np.clip(vv * aa - va * va, 0.0, None))


def kinematics(
    samples: ArrayLike,
    rate: float,
    *,
    window: float = DEFAULT_WINDOW,
    polyorder: int = DEFAULT_POLYORDER,
    min_speed: float = DEFAULT_MIN_SPEED,
) -> Kinematics:
    """Speed and curvature of a uniformly sampled path.

    Args:
        samples: ``(n, p)`` positions, ``p >= 2`` (a track: metres).
        rate: sampling rate, Hz.
        window: Savitzky-Golay window, seconds.
        polyorder: degree of the local polynomial, ``>= 2``.
        min_speed: curvature is NaN where the speed is below this fraction of the median.

    Returns:
        The :class:`Kinematics` of the path.

    Raises:
        InvalidInputError: a non-2-D array, fewer than 2 columns, NaN or inf, a track too short
            for the fit, or an option out of range.
    """
    X = _checked_samples(samples)
    if not (np.isfinite(rate) and rate > 0):
        raise InvalidInputError(f"rate must be a positive number of Hz, not {rate!r}")
    if not window > 0:
        raise InvalidInputError(f"window must be > 0 seconds, not {window!r}")
    if polyorder < 2:
        raise InvalidInputError(f"polyorder must be >= 2 for a second derivative, not {polyorder}")
    if not 0 <= min_speed < 1:
        raise InvalidInputError(f"min_speed must be a fraction in [0, 1), not {min_speed!r}")
    length = window_samples(window, rate, X.shape[0], polyorder)
    dt = 1.0 / rate
    v = savgol_filter(X, length, polyorder, deriv=1, delta=dt, axis=0)
    a = savgol_filter(X, length, polyorder, deriv=2, delta=dt, axis=0)
    speed = np.asarray(np.linalg.norm(v, axis=1), dtype=np.float64)
    slow = speed <= min_speed * float(np.median(speed))
    slow |= speed == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        curvature = _curvature_numerator(v, a) / speed**3
    curvature[slow] = np.nan
    return Kinematics(v, a, speed, curvature, length)


def _checked_samples(samples: ArrayLike) -> NDArray[np.float64]:
    try:
        X = np.asarray(samples, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"samples must be a numeric (n, p) array: {exc}") from None
    if X.ndim != 2 or X.shape[1] < 2:
        raise InvalidInputError(
            f"samples must have shape (n_samples, p) with p >= 2 columns; got {X.shape}"
        )
    if not np.isfinite(X).all():
        raise InvalidInputError("samples hold NaN or inf: fill or drop the gaps first")
    return X
