"""The paper's analysis: where DPPLA puts its targets, and the power laws of the motion.

Arrays in, typed records out; the only store access is :func:`analyze_clip`. Figures live in
:mod:`mdb.analysis.figures` (matplotlib is imported only when one is drawn). See
``docs/analysis.md``.
"""

from __future__ import annotations

from mdb.analysis.bootstrap import (
    Interval,
    Uncertainty,
    block_length,
    bootstrap_interval,
    politis_white_block,
)
from mdb.analysis.clip import (
    DEFAULT_CORRELATIONS,
    PAPER_RATES,
    ClipAnalysis,
    RateAnalysis,
    Settings,
    analyze_clip,
    analyze_track,
    check_rates,
)
from mdb.analysis.control import even_targets, grid_warning, samples_per_segment
from mdb.analysis.correlation import CORRELATIONS, correlate_rows, log_slope
from mdb.analysis.density import curvature_fit, kernel_density, mean_spacing, target_density
from mdb.analysis.kinematics import Kinematics, kinematics
from mdb.analysis.powerlaw import (
    PowerLaw,
    fit_power_law,
    law_samples,
    speed_curvature_law,
    target_law,
    target_velocity,
)
from mdb.analysis.readings import (
    CURVATURE_FORMS,
    DEFAULT_READINGS,
    OPTIMAL_ALPHA,
    READINGS,
    Motion,
    ReadingResult,
    Statistic,
    TargetStats,
)
from mdb.analysis.regression import Fit, fit_line

__all__ = [
    "CORRELATIONS",
    "CURVATURE_FORMS",
    "DEFAULT_CORRELATIONS",
    "DEFAULT_READINGS",
    "OPTIMAL_ALPHA",
    "PAPER_RATES",
    "READINGS",
    "ClipAnalysis",
    "Fit",
    "Interval",
    "Kinematics",
    "Motion",
    "PowerLaw",
    "RateAnalysis",
    "ReadingResult",
    "Settings",
    "Statistic",
    "TargetStats",
    "Uncertainty",
    "analyze_clip",
    "analyze_track",
    "block_length",
    "bootstrap_interval",
    "check_rates",
    "correlate_rows",
    "curvature_fit",
    "even_targets",
    "fit_line",
    "fit_power_law",
    "grid_warning",
    "kernel_density",
    "kinematics",
    "law_samples",
    "log_slope",
    "mean_spacing",
    "politis_white_block",
    "samples_per_segment",
    "speed_curvature_law",
    "target_density",
    "target_law",
    "target_velocity",
]
