"""Fixtures for the reliability tests: a folder of many small real and synthetic captures."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from mdb.datasets import gesture, smooth_3d


def write_csv(path: Path, X: np.ndarray, rate: float = 100.0) -> None:
    """A CSV capture of one point W, positions in mm."""
    t = np.arange(len(X)) / rate
    rows = np.column_stack([t, X * 1000.0])
    np.savetxt(path, rows, delimiter=",", header="time,W_x,W_y,W_z", comments="", fmt="%.6f")


@pytest.fixture(scope="session")
def big_folder(tmp_path_factory, examples) -> Path:
    """The sample captures and 40 synthetic CSV captures (about 100 000 frames)."""
    folder = tmp_path_factory.mktemp("big")
    shutil.copytree(examples, folder / "real", ignore=shutil.ignore_patterns("*.txt", "*.md"))
    (folder / "synthetic").mkdir()
    kinds = ["circle", "figure8", "zigzag", "reach", "spiral"]
    for i in range(40):
        if i % 2:
            X = smooth_3d(4000, seed=i, noise=2e-4)
        else:
            X = gesture(kinds[i % 5], n=1000, seed=i, noise=5e-4)
        write_csv(folder / "synthetic" / f"take_{i:02d}.csv", X)
    return folder
