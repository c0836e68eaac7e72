"""The paper's analysis of one track: every reading of target density per compression rate,
each with its control, and the one-third power law.

For each rate rho the track is approximated afresh with :func:`mdb.dppla.approximate` (the
paper's band), whatever rate it was stored at; the same samples serve every rate, and the
control is evenly timed targets of the same K (:mod:`mdb.analysis.control`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mdb.analysis.bootstrap import Interval, Uncertainty, bootstrap_interval
from mdb.analysis.control import even_targets, grid_warning, samples_per_segment
from mdb.analysis.correlation import CORRELATIONS, Correlation, slope_rows
from mdb.analysis.density import DEFAULT_BANDWIDTH
from mdb.analysis.kinematics import DEFAULT_MIN_SPEED as MASK_SPEED
from mdb.analysis.kinematics import DEFAULT_POLYORDER, DEFAULT_WINDOW, Kinematics, kinematics
from mdb.analysis.powerlaw import (
    DEFAULT_MIN_CURVATURE,
    DEFAULT_MIN_SPEED,
    PowerLaw,
    law_samples,
    speed_curvature_law,
)
from mdb.analysis.readings import (
    CURVATURE_FORMS,
    DEFAULT_READINGS,
    READINGS,
    CurvatureForm,
    Motion,
    Reading,
    ReadingResult,
    check_choices,
    curvature_form,
    target_stats,
)
from mdb.dppla import approximate
from mdb.errors import InvalidInputError
from mdb.store import Store

#: The paper's compression rates (Table 1).
PAPER_RATES: tuple[float, ...] = (0.65, 0.75, 0.85)
#: The correlations computed unless asked otherwise.
DEFAULT_CORRELATIONS: tuple[Correlation, ...] = ("pearson", "spearman")


@dataclass(frozen=True)
class Settings:
    """The estimator settings an analysis ran with (see each module for its meaning).

    Attributes:
        window: Savitzky-Golay window, seconds.
        polyorder: degree of its polynomial.
        mask_speed: samples slower than this fraction of the median speed are "still": their
            curvature is undefined and they are left out of every statistic (0 keeps all
            but the samples at exactly zero speed).
        bandwidth: kernel bandwidth of the densities, in mean target spacings.
        min_speed: samples and segments slower than this fraction of the median are left out
            of the power laws.
        min_curvature: samples below this fraction of the median curvature (inflections)
            are left out of beta.
        readings: which readings of target density to report (:data:`READINGS`).
        curvature: the form curvature is compared in (:data:`CURVATURE_FORMS`).
        correlations: which correlations to compute (:data:`CORRELATIONS`).
    """

    window: float = DEFAULT_WINDOW
    polyorder: int = DEFAULT_POLYORDER
    mask_speed: float = MASK_SPEED
    bandwidth: float = DEFAULT_BANDWIDTH
    min_speed: float = DEFAULT_MIN_SPEED
    min_curvature: float = DEFAULT_MIN_CURVATURE
    readings: tuple[Reading, ...] = DEFAULT_READINGS
    curvature: CurvatureForm = "raw"
    correlations: tuple[Correlation, ...] = DEFAULT_CORRELATIONS

    def __post_init__(self) -> None:
        check_choices(self.readings, READINGS, "reading")
        check_choices(self.correlations, CORRELATIONS, "correlation")
        check_choices((self.curvature,), CURVATURE_FORMS, "curvature form")
        if not (math.isfinite(self.bandwidth) and self.bandwidth > 0):
            raise InvalidInputError(f"bandwidth must be > 0 mean spacings, not {self.bandwidth!r}")

    def to_json(self) -> dict[str, Any]:
        return {
            "window_s": self.window,
            "polyorder": self.polyorder,
            "mask_speed": self.mask_speed,
            "bandwidth_spacings": self.bandwidth,
            "law_min_speed": self.min_speed,
            "law_min_curvature": self.min_curvature,
            "readings": list(self.readings),
            "curvature": self.curvature,
            "correlations": list(self.correlations),
        }


@dataclass(frozen=True, eq=False)
class RateAnalysis:
    """One compression rate: DPPLA's targets, the control's, and every reading of both.

    Attributes:
        rate: the compression rate rho.
        target_frames: ``(K,)`` int64 sample indices of DPPLA's targets.
        control_frames: ``(K,)`` int64 sample indices of the evenly timed control.
        readings: one :class:`~mdb.analysis.readings.ReadingResult` per reading, in the
            order of :attr:`Settings.readings`.
        warnings: what makes this rate's numbers special (a whole number of samples per
            segment).
    """

    rate: float
    target_frames: NDArray[np.int64]
    control_frames: NDArray[np.int64]
    readings: dict[str, ReadingResult]
    warnings: tuple[str, ...]

    @property
    def n_targets(self) -> int:
        return int(self.target_frames.shape[0])

    def to_json(self) -> dict[str, Any]:
        return {
            "rate": self.rate,
            "targets": self.n_targets,
            "samples_per_segment": samples_per_segment(self.rate),
            "warnings": list(self.warnings),
            "readings": {k: r.to_json() for k, r in self.readings.items()},
        }


@dataclass(frozen=True, eq=False)
class ClipAnalysis:
    """The analysis of one track (see :func:`analyze_track`).

    Attributes:
        name: the clip name ("" for an unnamed array).
        rate_hz: sampling rate, Hz.
        times: ``(n,)`` float64 seconds from the first sample.
        kinematics: speed and curvature at the samples.
        motion: what the readings compare the targets with (arc length, curvature in the
            chosen form is per rate, acceleration).
        law_mask: ``(n,)`` bool, the samples the one-third law was fitted on.
        rates: one :class:`RateAnalysis` per requested rate, in the order asked.
        beta: the one-third law ``v = k r**beta`` on the samples.
        beta_interval: beta's bootstrap interval.
        settings: the estimator settings.
        uncertainty: the bootstrap settings.
    """

    name: str
    rate_hz: float
    times: NDArray[np.float64]
    kinematics: Kinematics
    motion: Motion
    law_mask: NDArray[np.bool_]
    rates: tuple[RateAnalysis, ...]
    beta: PowerLaw
    beta_interval: Interval
    settings: Settings
    uncertainty: Uncertainty

    @property
    def n_frames(self) -> int:
        return int(self.times.shape[0])

    def to_json(self) -> dict[str, Any]:
        """Everything but the arrays, as JSON-ready values (NaN becomes null); see
        ``schemas/analyze.schema.json``."""
        b = self.beta
        data = {
            "name": self.name,
            "frames": self.n_frames,
            "rate_hz": self.rate_hz,
            "duration_s": float(self.times[-1] - self.times[0]),
            "settings": self.settings.to_json(),
            "uncertainty": self.uncertainty.to_json(),
            "curvature_samples": int(self.kinematics.valid.sum()),
            "rates": [r.to_json() for r in self.rates],
            "beta": {
                "exponent": b.exponent,
                "gain": b.gain,
                "ci": list(self.beta_interval.ci),
                "block": self.beta_interval.block,
                "naive_ci": list(b.ci),
                "r": b.fit.r,
                "n": b.fit.n,
            },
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
    motion: Motion, index: int, rate: float, settings: Settings, uncertainty: Uncertainty
) -> RateAnalysis:
    approx = approximate(motion.samples, rate=rate)
    frames = approx.indices
    control = even_targets(motion.n, frames.shape[0])
    # the smoothed form uses the density's own kernel: bandwidth mean spacings, in samples
    sigma = settings.bandwidth * (motion.n - 1) / (frames.shape[0] - 1)
    curvature = curvature_form(motion.curvature, settings.curvature, sigma_samples=sigma)
    kw: dict[str, Any] = {
        "correlations": settings.correlations,
        "bandwidth": settings.bandwidth,
        "min_speed": settings.min_speed,
        "uncertainty": uncertainty,
    }
    readings: dict[str, ReadingResult] = {}
    for j, name in enumerate(settings.readings):
        stream = 1000 * (index + 1) + 100 * j
        readings[name] = ReadingResult(
            reading=name,
            dppla=target_stats(name, frames, motion, curvature, stream=stream, **kw),
            control=target_stats(name, control, motion, curvature, stream=stream + 50, **kw),
        )
    warning = grid_warning(rate)
    return RateAnalysis(rate, frames, control, readings, (warning,) if warning else ())


def _beta_interval(kin: Kinematics, mask: NDArray[np.bool_], uncertainty: Uncertainty) -> Interval:
    series = (np.log(kin.radius[mask]), np.log(kin.speed[mask]))
    return bootstrap_interval(slope_rows, series, uncertainty=uncertainty, stream=0)


def analyze_track(
    samples: ArrayLike,
    rate_hz: float,
    *,
    name: str = "",
    rates: Sequence[float] = PAPER_RATES,
    settings: Settings | None = None,
    uncertainty: Uncertainty | None = None,
) -> ClipAnalysis:
    """Every reading of target density, with its control, per rate, and the one-third law.

    Args:
        samples: ``(n, p)`` positions, metres, ``p >= 2`` (a wrist track: ``p = 3``).
        rate_hz: sampling rate, Hz.
        name: a label for the result.
        rates: compression rates rho, each in ``[0, 1)``.
        settings: estimator settings (default: each module's documented defaults).
        uncertainty: bootstrap settings (default: 500 resamples, seed 0, 95 %).

    Returns:
        The :class:`ClipAnalysis`.

    Raises:
        InvalidInputError: bad samples or rates, or a track too short or too still for the
            fits (the message names the clip).
    """
    settings = settings or Settings()
    uncertainty = uncertainty or Uncertainty()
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
        step = 0.5 * (kin.speed[1:] + kin.speed[:-1]) / rate_hz
        motion = Motion(
            samples=X,
            times=times,
            arclength=np.concatenate([[0.0], np.cumsum(step)]),
            curvature=kin.curvature,
            acceleration=np.asarray(np.linalg.norm(kin.acceleration, axis=1), dtype=np.float64),
        )
        per_rate = tuple(
            _rate_analysis(motion, i, r, settings, uncertainty) for i, r in enumerate(wanted)
        )
        law = dict(min_speed=settings.min_speed, min_curvature=settings.min_curvature)
        beta = speed_curvature_law(kin, **law)
        mask = law_samples(kin, **law)
    except InvalidInputError as exc:
        raise InvalidInputError(f"{name or 'track'}: {exc}") from None
    return ClipAnalysis(
        name=name,
        rate_hz=float(rate_hz),
        times=times,
        kinematics=kin,
        motion=motion,
        law_mask=mask,
        rates=per_rate,
        beta=beta,
        beta_interval=_beta_interval(kin, mask, uncertainty),
        settings=settings,
        uncertainty=uncertainty,
    )


def analyze_clip(
    store: Store,
    name: str,
    *,
    rates: Sequence[float] = PAPER_RATES,
    settings: Settings | None = None,
    uncertainty: Uncertainty | None = None,
    frame: str = "body",
) -> ClipAnalysis:
    """:func:`analyze_track` on a stored clip's samples.

    Args:
        frame: ``"body"``: the path as stored (the body frame, for clips that have one);
            ``"world"``: the room's path, kept beside a body-frame clip (a room-frame clip is
            the same either way).

    Raises:
        UnknownClipError: no clip ``name`` (the message suggests close names).
        InvalidInputError: as :func:`analyze_track`, or an unknown ``frame``.
    """
    if frame not in ("body", "world"):
        raise InvalidInputError(f"frame must be 'body' or 'world', not {frame!r}")
    clip = store.clip(name)
    if frame == "world" and clip.frame == "body":
        samples = store.track_points(name)["world"]
    else:
        samples = store.clip_data(name).samples
    return analyze_track(
        samples,
        clip.rate,
        name=clip.name,
        rates=rates,
        settings=settings,
        uncertainty=uncertainty,
    )
