"""The readings of the paper's "target density", each measured on DPPLA's targets and on the
control (evenly timed targets of the same K, :mod:`mdb.analysis.control`).

A reading fixes what density means and where it is compared with the motion:

- ``time``: targets per second, the mirrored Gaussian kernel estimate over the target times
  (bandwidth 2 mean spacings), at every sample;
- ``length``: targets per metre of path, the same estimate over the targets' arc-length
  positions (bandwidth 2 mean spacings of arc length), at every sample: "the spatial
  concentration of the targets along the motion", the paper's literal words;
- ``spacing``: targets per second as ``1 / (t_{k+1} - t_k)`` at the segment midpoints,
  interpolated to every sample (no parameter, as jumpy as DPPLA's choices);
- ``at-targets``: the ``time`` density, at the targets only (one point per target, so the
  statistics are not carried by the many samples between targets).

For each reading, over the samples whose curvature is defined (speed above the still mask):

- ``curvature``: its correlation with curvature (Pearson, Spearman, or log-log);
- ``acceleration``: the same correlation with ``|x''|**(2/5)``, the density of the optimal
  piecewise-linear interpolant (the error of a chord over a segment of duration dt is about
  ``|x''|**2 dt**5 / 120``, so for K targets the optimum has ``dt ~ |x''|**(-2/5)``);
- ``alpha``: the exponent of ``density ~ |x''|**alpha``, the least-squares slope in log-log
  space (theory, per time: 2/5);
- ``gamma``: the target law ``v_T = k (1/D_s)**gamma`` on the segments, ``v_T`` = chord /
  duration; per time ``1/D_s`` is the segment duration, per length the chord length.

Each statistic carries a moving-block bootstrap interval (:mod:`mdb.analysis.bootstrap`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from mdb.analysis.bootstrap import Interval, Uncertainty, bootstrap_interval
from mdb.analysis.correlation import Correlation, correlate_rows, ranks, slope_rows
from mdb.analysis.density import kernel_density, target_density
from mdb.errors import InvalidInputError

Reading = Literal["time", "length", "spacing", "at-targets"]
READINGS: tuple[str, ...] = ("time", "length", "spacing", "at-targets")
DEFAULT_READINGS: tuple[Reading, ...] = ("time", "length")
CurvatureForm = Literal["raw", "log", "smoothed"]
CURVATURE_FORMS: tuple[str, ...] = ("raw", "log", "smoothed")

#: The exponent of the error-optimal density of piecewise-linear interpolation.
OPTIMAL_ALPHA = 0.4

UNITS: dict[str, str] = {
    "time": "targets per second",
    "length": "targets per metre",
    "spacing": "targets per second",
    "at-targets": "targets per second",
}
GAMMA_DEFINITIONS: dict[str, str] = {
    "time": "1/D_s = segment duration (s)",
    "length": "1/D_s = chord length (m)",
    "spacing": "1/D_s = segment duration (s)",
    "at-targets": "1/D_s = segment duration (s)",
}


@dataclass(frozen=True, eq=False)
class Motion:
    """What every reading compares the targets with, at each of the track's n samples.

    Attributes:
        samples: ``(n, p)`` positions, metres.
        times: ``(n,)`` seconds from the first sample.
        arclength: ``(n,)`` metres travelled since the first sample (integrated speed).
        curvature: ``(n,)`` 1/m, NaN where the speed is below the still mask.
        acceleration: ``(n,)`` ``|x''|``, m/s^2.
    """

    samples: NDArray[np.float64]
    times: NDArray[np.float64]
    arclength: NDArray[np.float64]
    curvature: NDArray[np.float64]
    acceleration: NDArray[np.float64]

    @property
    def n(self) -> int:
        return int(self.times.shape[0])


@dataclass(frozen=True)
class Statistic:
    """One number with its bootstrap interval.

    Attributes:
        value: the statistic (NaN where undefined, e.g. a constant density).
        interval: its :class:`~mdb.analysis.bootstrap.Interval`.
        n: the points it was computed on.
    """

    value: float
    interval: Interval
    n: int

    def to_json(self) -> dict[str, Any]:
        return {
            "value": self.value,
            "ci": list(self.interval.ci),
            "n": self.n,
            "block": self.interval.block,
        }


@dataclass(frozen=True, eq=False)
class TargetStats:
    """The statistics of one target set (DPPLA's or the control's) under one reading.

    Attributes:
        frames: ``(K,)`` sample indices of the targets.
        at: ``(m,)`` sample indices where the density was evaluated.
        density: ``(m,)`` the density there, in the reading's unit.
        variation: the coefficient of variation (std / mean) of the density over the points
            the statistics use: of the order of 0.01 for evenly timed targets
            per time: the density is flat but for the rounding of the gaps to whole samples
            (1.5 % with gaps of 2 or 3 samples), and its correlations describe that ripple.
        curvature: correlation of density with curvature, by kind.
        acceleration: correlation of density with ``|x''|**(2/5)``, by kind.
        alpha: exponent of ``density ~ |x''|**alpha``.
        gamma: exponent of the target law.
        inverse_density: ``(K-1,)`` ``1/D_s`` of each segment (s or m).
        velocity: ``(K-1,)`` ``v_T`` of each segment, m/s.
    """

    frames: NDArray[np.int64]
    at: NDArray[np.int64]
    density: NDArray[np.float64]
    variation: float
    curvature: dict[str, Statistic]
    acceleration: dict[str, Statistic]
    alpha: Statistic
    gamma: Statistic
    inverse_density: NDArray[np.float64]
    velocity: NDArray[np.float64]

    def to_json(self) -> dict[str, Any]:
        return {
            "density_cv": self.variation,
            "curvature": {k: s.to_json() for k, s in self.curvature.items()},
            "acceleration": {k: s.to_json() for k, s in self.acceleration.items()},
            "alpha": self.alpha.to_json(),
            "gamma": self.gamma.to_json(),
        }


@dataclass(frozen=True, eq=False)
class ReadingResult:
    """One reading at one rate: DPPLA's targets and the control's.

    Attributes:
        reading: its name (one of :data:`READINGS`).
        dppla: the statistics of DPPLA's targets.
        control: the same statistics of evenly timed targets of the same K.
    """

    reading: str
    dppla: TargetStats
    control: TargetStats

    def to_json(self) -> dict[str, Any]:
        return {
            "unit": UNITS[self.reading],
            "gamma_definition": GAMMA_DEFINITIONS[self.reading],
            **self.dppla.to_json(),
            "control": self.control.to_json(),
        }


def check_choices(values: Sequence[str], allowed: tuple[str, ...], what: str) -> tuple[str, ...]:
    """``values`` as a tuple, each one of ``allowed`` and none repeated."""
    out = tuple(values)
    if not out:
        raise InvalidInputError(f"give at least one {what}; choose from {', '.join(allowed)}")
    for v in out:
        if v not in allowed:
            raise InvalidInputError(f"unknown {what} {v!r}; choose from {', '.join(allowed)}")
    if len(set(out)) != len(out):
        raise InvalidInputError(f"{what}s repeat: {', '.join(out)}")
    return out


def curvature_form(
    curvature: NDArray[np.float64], form: CurvatureForm, *, sigma_samples: float
) -> NDArray[np.float64]:
    """Curvature as a reading compares it: ``raw``, ``log`` (of the positive values), or
    ``smoothed`` by a Gaussian of ``sigma_samples`` samples over the defined values (the
    density's own smoothing, so that both sides are equally smooth). Masked samples stay NaN.
    """
    if form == "raw":
        return curvature
    if form == "log":
        with np.errstate(divide="ignore", invalid="ignore"):
            out = np.log(curvature)
        out[~np.isfinite(out)] = np.nan
        return np.asarray(out)
    if form == "smoothed":
        ok = np.isfinite(curvature)
        sigma = max(float(sigma_samples), 1e-6)
        num = gaussian_filter1d(np.where(ok, curvature, 0.0), sigma, mode="constant")
        den = gaussian_filter1d(ok.astype(np.float64), sigma, mode="constant")
        with np.errstate(invalid="ignore", divide="ignore"):
            out = num / den
        out[~ok] = np.nan
        return np.asarray(out)
    raise InvalidInputError(
        f"unknown curvature form {form!r}; choose from {', '.join(CURVATURE_FORMS)}"
    )


def reading_density(
    reading: str, frames: NDArray[np.int64], motion: Motion, *, bandwidth: float
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """A reading's density of the targets at ``frames``: ``(density (m,), at (m,))``, where
    ``at`` are the sample indices it is evaluated at (see the module docstring)."""
    times = motion.times
    tt = times[frames]
    span = (float(times[0]), float(times[-1]))
    every = np.arange(motion.n, dtype=np.int64)
    if reading == "time":
        return target_density(tt, times, bandwidth=bandwidth, span=span), every
    if reading == "spacing":
        return target_density(tt, times, method="spacing"), every
    if reading == "at-targets":
        return target_density(tt, tt, bandwidth=bandwidth, span=span), frames
    if reading == "length":
        s = motion.arclength
        total = float(s[-1] - s[0])
        if not total > 0:
            raise InvalidInputError("the path does not move: no density per unit length")
        width = bandwidth * total / (frames.shape[0] - 1)
        return kernel_density(s[frames], s, width=width, span=(float(s[0]), float(s[-1]))), every
    raise InvalidInputError(f"unknown reading {reading!r}; choose from {', '.join(READINGS)}")


def _statistic(
    fn: Any, series: tuple[NDArray[np.float64], ...], uncertainty: Uncertainty, stream: int
) -> Statistic:
    m = series[0].shape[0]
    if m < 3:
        return Statistic(math.nan, Interval(math.nan, math.nan, 1), m)
    value = float(fn(*(s[None, :] for s in series))[0])
    if not math.isfinite(value):
        return Statistic(math.nan, Interval(math.nan, math.nan, 1), m)
    return Statistic(
        value, bootstrap_interval(fn, series, uncertainty=uncertainty, stream=stream), m
    )


def _logs(*series: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    return tuple(np.log(s) for s in series)


def _correlation_statistic(
    kind: Correlation,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    uncertainty: Uncertainty,
    stream: int,
) -> Statistic:
    """A correlation with its interval. Spearman's r is Pearson's r of the ranks, and the
    ranks are taken once on the whole series (the resamples are not re-ranked: the same
    functional, a third of the cost); log-log uses the points where both are positive."""
    if kind == "spearman":
        x, y = ranks(x), ranks(y)
        kind = "pearson"
    elif kind == "loglog":
        pos = (x > 0) & (y > 0)
        x, y = x[pos], y[pos]
    return _statistic(lambda a, b: correlate_rows(a, b, kind), (x, y), uncertainty, stream)


def target_stats(
    reading: str,
    frames: NDArray[np.int64],
    motion: Motion,
    curvature: NDArray[np.float64],
    *,
    correlations: Sequence[Correlation],
    bandwidth: float,
    min_speed: float,
    uncertainty: Uncertainty,
    stream: int,
) -> TargetStats:
    """All statistics of one target set under one reading.

    Args:
        reading: one of :data:`READINGS`.
        frames: ``(K,)`` ascending sample indices of the targets.
        motion: the track.
        curvature: ``(n,)`` curvature in the form to compare with (NaN: left out).
        correlations: which correlations to compute.
        bandwidth: kernel bandwidth in mean target spacings.
        min_speed: segments slower than this fraction of the median ``v_T`` are left out of
            gamma.
        uncertainty: the bootstrap settings.
        stream: the first random stream of this target set (it uses up to 16).
    """
    density, at = reading_density(reading, frames, motion, bandwidth=bandwidth)
    c = curvature[at]
    a = motion.acceleration[at]
    keep = np.isfinite(c) & np.isfinite(density)
    d_k, c_k, a_k = density[keep], c[keep], a[keep]
    curv: dict[str, Statistic] = {}
    accel: dict[str, Statistic] = {}
    for i, kind in enumerate(correlations):
        curv[kind] = _correlation_statistic(kind, c_k, d_k, uncertainty, stream + i)
        accel[kind] = _correlation_statistic(kind, a_k**0.4, d_k, uncertainty, stream + 4 + i)
    pos = (d_k > 0) & (a_k > 0)
    alpha = _statistic(slope_rows, _logs(a_k[pos], d_k[pos]), uncertainty, stream + 8)
    inverse, velocity = segment_law_inputs(reading, frames, motion)
    ok = (velocity > min_speed * float(np.median(velocity))) & (velocity > 0) & (inverse > 0)
    gamma = _statistic(slope_rows, _logs(inverse[ok], velocity[ok]), uncertainty, stream + 9)
    mean = float(d_k.mean()) if d_k.size else math.nan
    variation = float(d_k.std()) / mean if d_k.size and mean > 0 else math.nan
    return TargetStats(frames, at, density, variation, curv, accel, alpha, gamma, inverse, velocity)


def segment_law_inputs(
    reading: str, frames: NDArray[np.int64], motion: Motion
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(1/D_s (K-1,), v_T (K-1,))`` of the segments: ``v_T`` = chord / duration; ``1/D_s``
    the chord (``length``) or the duration (the per-time readings)."""
    dt = np.diff(motion.times[frames])
    chord = np.linalg.norm(np.diff(motion.samples[frames], axis=0), axis=1)
    velocity = chord / dt
    inverse = chord if reading == "length" else dt
    return np.asarray(inverse, dtype=np.float64), np.asarray(velocity, dtype=np.float64)
