"""The paper's Fig. 4 (target density and curvature against time) and Fig. 5 (the log-log power
laws), for any reading, each with its evenly timed control (matplotlib with the Agg backend,
imported only here)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mdb.analysis.clip import ClipAnalysis, RateAnalysis
from mdb.analysis.readings import GAMMA_DEFINITIONS, UNITS

if TYPE_CHECKING:
    from matplotlib.axes import Axes


def _pyplot():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _top_rate(analysis: ClipAnalysis) -> RateAnalysis:
    return max(analysis.rates, key=lambda r: r.rate)


def _norm(values: NDArray[np.float64]) -> NDArray[np.float64]:
    top = np.nanmax(values)
    return values / top if np.isfinite(top) and top > 0 else values


def _first_corr(stats: Mapping[str, object]) -> str:
    return next(iter(stats))


def fig4(ax: Axes, analysis: ClipAnalysis, reading: str, rates: Sequence[RateAnalysis]) -> None:
    """Fig. 4 on ``ax``: curvature and each rate's density under ``reading`` (and the
    control's, dashed, at the highest rate), each divided by its maximum, against time."""
    t = analysis.times
    ax.plot(t, _norm(analysis.motion.curvature), color="0.3", lw=1.0, label="curvature")
    for r in rates:
        res = r.readings[reading]
        kind = _first_corr(res.dppla.curvature)
        stat = res.dppla.curvature[kind].value
        at = res.dppla.at
        ax.plot(t[at], _norm(res.dppla.density), lw=1.2, label=f"rho={r.rate:g}, {kind} {stat:.2f}")
    top = rates[-1].readings[reading] if rates else None
    if top is not None:
        kind = _first_corr(top.control.curvature)
        stat = top.control.curvature[kind].value
        ax.plot(
            t[top.control.at],
            _norm(top.control.density),
            "k--",
            lw=1.0,
            label=f"evenly timed, rho={rates[-1].rate:g}, {kind} {stat:.2f}",
        )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("normalised")
    short = analysis.name.rsplit("/", 1)[-1]
    ax.set_title(
        f"{short}: {reading} density ({UNITS[reading]}), curvature".lstrip(": "), fontsize=9
    )
    ax.legend(fontsize=7, loc="upper right")


def fig5_targets(ax: Axes, rate: RateAnalysis, reading: str) -> None:
    """Fig. 5b on ``ax``: ``v_T`` against ``1/D_s`` (the reading's definition), DPPLA's
    segments and the control's, with the fitted exponents."""
    res = rate.readings[reading]
    for stats, style, who in ((res.dppla, "o", "DPPLA"), (res.control, "x", "evenly timed")):
        ok = (stats.velocity > 0) & (stats.inverse_density > 0)
        x, v = stats.inverse_density[ok], stats.velocity[ok]
        ax.loglog(x, v, style, ms=3, alpha=0.5, label=f"{who}: gamma {stats.gamma.value:.2f}")
    ax.set_xlabel(GAMMA_DEFINITIONS[reading])
    ax.set_ylabel("target velocity v_T (m/s)")
    ax.set_title(f"v_T = k (1/D_s)^gamma, rho={rate.rate:g}", fontsize=9)
    ax.legend(fontsize=7)


def fig5_samples(ax: Axes, analysis: ClipAnalysis) -> None:
    """Fig. 5a on ``ax``: speed against radius of curvature on the samples of the one-third
    law, with the fitted line."""
    kin = analysis.kinematics
    keep = analysis.law_mask
    radius, speed = kin.radius[keep], kin.speed[keep]
    ax.loglog(radius, speed, ".", ms=2, alpha=0.4, color="C0")
    if radius.size:
        xs = np.geomspace(float(radius.min()), float(radius.max()), 50)
        b = analysis.beta
        ax.plot(xs, b.gain * xs**b.exponent, "k-", lw=1.2, label=f"beta = {b.exponent:.3f}")
        ax.legend(fontsize=8)
    ax.set_xlabel("radius of curvature r (m)")
    ax.set_ylabel("speed v (m/s)")
    ax.set_title("v = k r^beta (Fig. 5a)")


def plot_analysis(path: Path, analysis: ClipAnalysis) -> None:
    """Write the figure of an analysis: Fig. 4 of its first reading over every rate (top),
    Fig. 5a (bottom left) and Fig. 5b of that reading at the highest rate (bottom right).

    Args:
        path: image file to write (PNG, SVG or PDF by suffix).
        analysis: the result of :func:`mdb.analysis.analyze_track` or ``analyze_clip``.
    """
    plt = _pyplot()
    reading = analysis.settings.readings[0]
    fig = plt.figure(figsize=(10, 7.5))
    grid = fig.add_gridspec(2, 2, height_ratios=(1, 1.1))
    rates = sorted(analysis.rates, key=lambda r: r.rate)
    fig4(fig.add_subplot(grid[0, :]), analysis, reading, rates)
    fig5_samples(fig.add_subplot(grid[1, 0]), analysis)
    fig5_targets(fig.add_subplot(grid[1, 1]), _top_rate(analysis), reading)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_reading(path: Path, analyses: Sequence[ClipAnalysis], reading: str, rate: float) -> None:
    """Figs. 4 and 5b of one reading at one rate for several tracks, one row per track.

    Args:
        path: image file to write.
        analyses: the tracks, each analysed with ``reading`` and ``rate`` among its own.
        reading: one of :data:`mdb.analysis.readings.READINGS`.
        rate: the compression rate to draw.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(
        len(analyses), 2, figsize=(11, 3.2 * len(analyses)), width_ratios=(2, 1), squeeze=False
    )
    for row, analysis in zip(axes, analyses, strict=True):
        at = next(r for r in analysis.rates if r.rate == rate)
        fig4(row[0], analysis, reading, [at])
        fig5_targets(row[1], at, reading)
    fig.tight_layout()
    fig.savefig(path, dpi=70)
    plt.close(fig)
