"""C3D files written by ezc3d for the tests, in a fresh interpreter.

After ``import faiss`` (the index, which an earlier test of the session may have loaded in
this process) ezc3d's SWIG bindings refuse to write (``TypeError: Wrong number or type of
arguments for overloaded function 'Parameter_set'``), so the writing happens in a child.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

_WRITER = """
import sys
import ezc3d
import numpy as np

spec = np.load(sys.argv[1], allow_pickle=False)
c = ezc3d.c3d()
c["parameters"]["POINT"]["RATE"]["value"] = [float(spec["rate"])]
c["parameters"]["POINT"]["LABELS"]["value"] = [str(x) for x in spec["labels"]]
c["parameters"]["POINT"]["UNITS"]["value"] = [str(spec["units"])]
c["data"]["points"] = spec["points"]
if spec["residuals"].size:
    n_points, n_frames = spec["points"].shape[1:]
    c["data"]["meta_points"] = {
        "residuals": spec["residuals"],
        "camera_masks": np.zeros((7, n_points, n_frames), dtype=bool),
    }
c.write(sys.argv[2])
"""


def write_c3d(
    path: Path,
    *,
    rate: float,
    labels: list[str],
    units: str,
    points: np.ndarray,
    residuals: np.ndarray | None = None,
) -> None:
    """Write ``points`` ``(4, n_points, n_frames)`` (x, y, z, 1; NaN for gaps) with ezc3d,
    and ``residuals`` ``(1, n_points, n_frames)`` when given (-1 marks a gap)."""
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "spec.npz"
        np.savez(
            spec,
            rate=np.float64(rate),
            labels=np.array(labels),
            units=np.array(units),
            points=np.asarray(points, dtype=np.float64),
            residuals=np.zeros(0) if residuals is None else np.asarray(residuals, dtype=float),
        )
        subprocess.run(
            [sys.executable, "-c", _WRITER, str(spec), str(path)], check=True, capture_output=True
        )
