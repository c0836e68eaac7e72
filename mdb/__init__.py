"""mdb: a motion-capture database indexed by DPPLA target sequences.

The public API is re-exported here; heavy dependencies (numba, faiss, MuJoCo) load lazily.
"""

from __future__ import annotations

from mdb.dppla import Approximation, approximate
from mdb.errors import (
    CaptureError,
    InfeasibleError,
    InvalidInputError,
    MdbError,
    StoreError,
    TrackError,
    UnknownClipError,
)

__version__ = "0.1.0"

__all__ = [
    "Approximation",
    "CaptureError",
    "InfeasibleError",
    "InvalidInputError",
    "MdbError",
    "StoreError",
    "TrackError",
    "UnknownClipError",
    "__version__",
    "approximate",
]
