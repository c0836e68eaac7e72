"""DPPLA: Dynamic Programming Piecewise Linear Approximation of trajectories.

Arrays in, arrays out: this package knows nothing of files, SQLite or MuJoCo.
"""

from __future__ import annotations

from mdb.dppla.approximation import Approximation, interpolate, squared_error
from mdb.dppla.reference import layered_reference
from mdb.dppla.solve import approximate, paper_band, resolve_band, resolve_n_targets

__all__ = [
    "Approximation",
    "approximate",
    "interpolate",
    "layered_reference",
    "paper_band",
    "resolve_band",
    "resolve_n_targets",
    "squared_error",
]
