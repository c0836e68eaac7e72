"""The paper's Fig. 4 (target density and curvature against time) and Fig. 5 (the two log-log
power laws), drawn together (matplotlib with the Agg backend, imported only here)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mdb.analysis.clip import ClipAnalysis

if TYPE_CHECKING:
    from matplotlib.axes import Axes


def plot_analysis(path: Path, analysis: ClipAnalysis) -> None:
    """Write the figure of an analysis.

    Top: the target density of every rate and the curvature, each divided by its maximum,
    against time (Fig. 4). Bottom left: speed against radius of curvature on the samples the
    one-third law was fitted on, with the fitted line (Fig. 5a). Bottom right: target velocity
    against inverse target density on the segments of the highest rate, with its line (Fig. 5b).

    Args:
        path: image file to write (PNG, SVG or PDF by suffix).
        analysis: the result of :func:`mdb.analysis.analyze_track` or ``analyze_clip``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kin = analysis.kinematics
    t = analysis.times
    fig = plt.figure(figsize=(10, 7.5))
    grid = fig.add_gridspec(2, 2, height_ratios=(1, 1.1))
    top = fig.add_subplot(grid[0, :])
    curv = kin.curvature
    top.plot(t, curv / np.nanmax(curv), color="0.3", lw=1.0, label="curvature")
    for r in analysis.rates:
        label = f"density, rho={r.rate:g} (r={r.correlation.r:.2f})"
        top.plot(t, r.density / r.density.max(), lw=1.2, label=label)
    top.set_xlabel("time (s)")
    top.set_ylabel("normalised")
    top.set_title(f"{analysis.name}: target density and curvature (Fig. 4)".lstrip(": "))
    top.legend(fontsize=8, loc="upper right")

    left = fig.add_subplot(grid[1, 0])
    keep = analysis.law_mask
    radius, speed = kin.radius[keep], kin.speed[keep]
    left.loglog(radius, speed, ".", ms=2, alpha=0.4, color="C0")
    _law_line(left, radius, analysis.beta.gain, analysis.beta.exponent, "beta")
    left.set_xlabel("radius of curvature r (m)")
    left.set_ylabel("speed v (m/s)")
    left.set_title("v = k r^beta (Fig. 5a)")
    left.legend(fontsize=8)

    right = fig.add_subplot(grid[1, 1])
    g = analysis.gamma_rate
    ok = g.velocity > 0
    right.loglog(g.inverse_density[ok], g.velocity[ok], "o", ms=3, alpha=0.5, color="C1")
    _law_line(right, g.inverse_density[ok], g.gamma.gain, g.gamma.exponent, "gamma")
    right.set_xlabel("1 / D_s (s per target)")
    right.set_ylabel("target velocity v_T (m/s)")
    right.set_title(f"v_T = k (1/D_s)^gamma, rho={g.rate:g} (Fig. 5b)")
    right.legend(fontsize=8)

    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _law_line(ax: Axes, x: NDArray[np.float64], gain: float, exponent: float, symbol: str) -> None:
    if x.size == 0:
        return
    xs = np.geomspace(float(x.min()), float(x.max()), 50)
    ax.plot(xs, gain * xs**exponent, "k-", lw=1.2, label=f"{symbol} = {exponent:.3f}")
