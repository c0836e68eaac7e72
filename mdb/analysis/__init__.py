"""The paper's analysis: where DPPLA puts its targets, and the power laws of the motion.

Arrays in, typed records out; the only store access is :func:`analyze_clip`. Figures live in
:mod:`mdb.analysis.figures` (matplotlib is imported only when one is drawn). See
``docs/analysis.md``.
"""

from __future__ import annotations

from mdb.analysis.clip import (
    PAPER_RATES,
    ClipAnalysis,
    RateAnalysis,
    Settings,
    analyze_clip,
    analyze_track,
    check_rates,
)
from mdb.analysis.density import curvature_fit, mean_spacing, target_density
from mdb.analysis.kinematics import Kinematics, kinematics
from mdb.analysis.powerlaw import (
    PowerLaw,
    fit_power_law,
    law_samples,
    speed_curvature_law,
    target_law,
    target_velocity,
)
from mdb.analysis.regression import Fit, fit_line

__all__ = [
    "PAPER_RATES",
    "ClipAnalysis",
    "Fit",
    "Kinematics",
    "PowerLaw",
    "RateAnalysis",
    "Settings",
    "analyze_clip",
    "analyze_track",
    "check_rates",
    "curvature_fit",
    "fit_line",
    "fit_power_law",
    "kinematics",
    "law_samples",
    "mean_spacing",
    "speed_curvature_law",
    "target_density",
    "target_law",
    "target_velocity",
]
