"""The paper's analysis of one track: Table 1 per compression rate, and the two power laws.

For each rate rho the track is approximated afresh with :func:`mdb.dppla.approximate` (the
paper's band), whatever rate it was stored at; the same samples serve every rate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mdb.analysis.density import DEFAULT_BANDWIDTH, DensityMethod, curvature_fit, target_density
from mdb.analysis.kinematics import DEFAULT_MIN_SPEED as MASK_SPEED
from mdb.analysis.kinematics import DEFAULT_POLYORDER, DEFAULT_WINDOW, Kinematics, kinematics
from mdb.analysis.powerlaw import (
    DEFAULT_MIN_CURVATURE,
    DEFAULT_MIN_SPEED,
    PowerLaw,
    law_samples,
    speed_curvature_law,
    target_law,
    target_velocity,
)
from mdb.analysis.regression import Fit
from mdb.dppla import approximate
from mdb.errors import InvalidInputError
from mdb.store import Store

#: The paper's compression rates (Table 1).
PAPER_RATES: tuple[float, ...] = (0.65, 0.75, 0.85)


@dataclass(frozen=True)
class Settings:
    """The estimator settings an analysis ran with (see each module for its meaning)."""

    window: float = DEFAULT_WINDOW
    polyorder: int = DEFAULT_POLYORDER
    mask_speed: float = MASK_SPEED
    method: DensityMethod = "kde"
    bandwidth: float = DEFAULT_BANDWIDTH
    min_speed: float = DEFAULT_MIN_SPEED
    min_curvature: float = DEFAULT_MIN_CURVATURE

    def to_json(self) -> dict[str, Any]:
        return {
            "window_s": self.window,
            "polyorder": self.polyorder,
            "mask_speed": self.mask_speed,
            "density_method": self.method,
            "bandwidth_spacings": self.bandwidth,
            "law_min_speed": self.min_speed,
            "law_min_curvature": self.min_curvature,
        }


@dataclass(frozen=True, eq=False)
class RateAnalysis:
    """One compression rate: the targets, their density, and its fit on curvature.

    Attributes:
        rate: the compression rate rho.
        target_frames: ``(K,)`` int64 sample indices of the targets.
        density: ``(n,)`` float64 target density at the samples, targets per second.
        correlation: the regression of normalised density on normalised curvature.
        velocity: ``(K-1,)`` target velocity of each segment, m/s.
        inverse_density: ``(K-1,)`` ``1 / D_s`` at each segment's midpoint, seconds.
        gamma: the target law fitted on those segments.
    """

    rate: float
    target_frames: NDArray[np.int64]
    density: NDArray[np.float64]
    correlation: Fit
    velocity: NDArray[np.float64]
    inverse_density: NDArray[np.float64]
    gamma: PowerLaw

    @property
    def n_targets(self) -> int:
        return int(self.target_frames.shape[0])

    def to_json(self) -> dict[str, Any]:
        return {
            "rate": self.rate,
            "targets": self.n_targets,
            "correlation": self.correlation.to_json(),
            "gamma": self.gamma.to_json(),
        }


@dataclass(frozen=True, eq=False)
class ClipAnalysis:
    """The analysis of one track (see :func:`analyze_track`).

    Attributes:
        name: the clip name ("" for an unnamed array).
        rate_hz: sampling rate, Hz.
        times: ``(n,)`` float64 seconds from the first sample.
        kinematics: speed and curvature at the samples.
        law_mask: ``(n,)`` bool, the samples the one-third law was fitted on.
        rates: one :class:`RateAnalysis` per requested rate, in the order asked.
        beta: the one-third law ``v = k r**beta`` on the samples.
        settings: the estimator settings.
    """

    name: str
    rate_hz: float
    times: NDArray[np.float64]
    kinematics: Kinematics
    law_mask: NDArray[np.bool_]
    rates: tuple[RateAnalysis, ...]
    beta: PowerLaw
    settings: Settings

    @property
    def n_frames(self) -> int:
        return int(self.times.shape[0])

    @property
    def gamma_rate(self) -> RateAnalysis:
        """The rate whose target law is reported as gamma: the highest (fewest targets)."""
        return max(self.rates, key=lambda r: r.rate)

    @property
    def gamma(self) -> PowerLaw:
        return self.gamma_rate.gamma

    def to_json(self) -> dict[str, Any]:
        """Everything but the arrays, as JSON-ready values (NaN becomes null); see
        ``schemas/analyze.schema.json``."""
        data = {
            "name": self.name,
            "frames": self.n_frames,
            "rate_hz": self.rate_hz,
            "duration_s": float(self.times[-1] - self.times[0]),
            "settings": self.settings.to_json(),
            "curvature_samples": int(self.kinematics.valid.sum()),
            "rates": [r.to_json() for r in self.rates],
            "beta": self.beta.to_json(),
            "gamma": {"rate": self.gamma_rate.rate, **self.gamma.to_json()},
        }
        return _finite(data)


def _finite(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def check_rates(rates: Sequence[float]) -> tuple[float, ...]:
    """The rates as floats, each in ``[0, 1)`` and none repeated.

    Raises:
        InvalidInputError: an empty list, a repeat, or a rate out of range.
    """
    out = tuple(float(r) for r in rates)
    if not out:
        raise InvalidInputError("give at least one compression rate")
    for r in out:
        if not 0.0 <= r < 1.0:
            raise InvalidInputError(f"a compression rate must be in [0, 1), not {r:g}")
    if len(set(out)) != len(out):
        raise InvalidInputError(f"compression rates repeat: {', '.join(f'{r:g}' for r in out)}")
    return out


def _rate_analysis(
    samples: NDArray[np.float64],
    times: NDArray[np.float64],
    curvature: NDArray[np.float64],
    rate: float,
    settings: Settings,
) -> RateAnalysis:
    approx = approximate(samples, rate=rate)
    frames = approx.indices
    tt = times[frames]
    span = (float(times[0]), float(times[-1]))
    kw: dict[str, Any] = {"method": settings.method, "bandwidth": settings.bandwidth, "span": span}
    density = target_density(tt, times, **kw)
    velocity, mid = target_velocity(tt, approx.points)
    inverse = 1.0 / target_density(tt, mid, **kw)
    return RateAnalysis(
        rate=rate,
        target_frames=frames,
        density=density,
        correlation=curvature_fit(density, curvature),
        velocity=velocity,
        inverse_density=inverse,
        gamma=target_law(velocity, inverse, min_speed=settings.min_speed),
    )


def analyze_track(
    samples: ArrayLike,
    rate_hz: float,
    *,
    name: str = "",
    rates: Sequence[float] = PAPER_RATES,
    settings: Settings | None = None,
) -> ClipAnalysis:
    """Table 1 and both power laws for one uniformly sampled track.

    Args:
        samples: ``(n, p)`` positions, metres, ``p >= 2`` (a wrist track: ``p = 3``).
        rate_hz: sampling rate, Hz.
        name: a label for the result.
        rates: compression rates rho, each in ``[0, 1)``.
        settings: estimator settings (default: each module's documented defaults).

    Returns:
        The :class:`ClipAnalysis`.

    Raises:
        InvalidInputError: bad samples or rates, or a track too short or too still for the
            fits (the message names the clip).
    """
    settings = settings or Settings()
    wanted = check_rates(rates)
    X = np.asarray(samples, dtype=np.float64)
    try:
        kin = kinematics(
            X,
            rate_hz,
            window=settings.window,
            polyorder=settings.polyorder,
            min_speed=settings.mask_speed,
        )
        times = np.arange(X.shape[0], dtype=np.float64) / rate_hz
        per_rate = tuple(_rate_analysis(X, times, kin.curvature, r, settings) for r in wanted)
        law = dict(min_speed=settings.min_speed, min_curvature=settings.min_curvature)
        beta = speed_curvature_law(kin, **law)
    except InvalidInputError as exc:
        raise InvalidInputError(f"{name or 'track'}: {exc}") from None
    return ClipAnalysis(
        name=name,
        rate_hz=float(rate_hz),
        times=times,
        kinematics=kin,
        law_mask=law_samples(kin, **law),
        rates=per_rate,
        beta=beta,
        settings=settings,
    )


def analyze_clip(
    store: Store,
    name: str,
    *,
    rates: Sequence[float] = PAPER_RATES,
    settings: Settings | None = None,
) -> ClipAnalysis:
    """:func:`analyze_track` on a stored clip's samples.

    Raises:
        UnknownClipError: no clip ``name`` (the message suggests close names).
        InvalidInputError: as :func:`analyze_track`.
    """
    data = store.clip_data(name)
    return analyze_track(
        data.samples, data.clip.rate, name=data.clip.name, rates=rates, settings=settings
    )
