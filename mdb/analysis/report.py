"""The plain-text report of an analysis, as ``mdb analyze`` prints it: one block per rate, one
line per statistic, DPPLA's targets beside the evenly timed control."""

from __future__ import annotations

import math

from mdb.analysis.bootstrap import Interval
from mdb.analysis.clip import ClipAnalysis
from mdb.analysis.readings import GAMMA_DEFINITIONS, Statistic, TargetStats


def _cell(stat: Statistic) -> str:
    if not math.isfinite(stat.value):
        return "n/a"
    lo, hi = stat.interval.ci
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return f"{stat.value:.3f}"
    return f"{stat.value:.3f} [{lo:.3f}, {hi:.3f}]"


def _rows(stats: TargetStats, reading: str) -> list[tuple[str, Statistic]]:
    cv = Statistic(stats.variation, Interval(math.nan, math.nan, 1), stats.density.shape[0])
    rows = [("density variation (std/mean)", cv)]
    rows += [(f"{k} r(curvature)", s) for k, s in stats.curvature.items()]
    rows += [(f"{k} r(|x''|^(2/5))", s) for k, s in stats.acceleration.items()]
    rows.append(("alpha (density ~ |x''|^alpha)", stats.alpha))
    short = GAMMA_DEFINITIONS[reading].split("=")[1].split("(")[0].strip()
    rows.append((f"gamma (1/D_s = {short})", stats.gamma))
    return rows


def format_analysis(result: ClipAnalysis) -> list[str]:
    """The report's lines (no trailing newlines)."""
    u = result.uncertainty
    lines = [
        f"{result.name or 'track'}: {result.n_frames} frames at {result.rate_hz:g} Hz",
        f"  intervals: {u.confidence:.0%}, moving-block bootstrap "
        f"({u.resamples} resamples, seed {u.seed}, Politis-White blocks)",
    ]
    b, bi = result.beta, result.beta_interval
    beta = Statistic(b.exponent, bi, b.fit.n)
    lines.append(f"  beta {_cell(beta)} on {b.fit.n} samples")
    for r in result.rates:
        lines.append(
            f"rate {r.rate:g}: {r.n_targets} targets, {1 / (1 - r.rate):.2f} samples per segment"
        )
        lines.append(f"  {'reading':<11} {'statistic':<30} {'DPPLA':<24} evenly timed")
        for name, res in r.readings.items():
            first = True
            for (label, stat), (_, ctrl) in zip(
                _rows(res.dppla, name), _rows(res.control, name), strict=True
            ):
                head = name if first else ""
                lines.append(f"  {head:<11} {label:<30} {_cell(stat):<24} {_cell(ctrl)}")
                first = False
        lines += [f"  warning: {w}" for w in r.warnings]
    return lines
