"""Figures of stored clips (matplotlib, imported only when a figure is drawn)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mdb.dppla import interpolate


def plot_approximation(
    path: Path,
    samples: NDArray[np.float64],
    target_frames: NDArray[np.int64],
    *,
    title: str = "",
    labels: tuple[str, ...] = ("x", "y", "z"),
) -> None:
    """The paper's Fig. 2: each coordinate against frames, original and reconstruction,
    with a bar at every target, and the error curve below.

    Args:
        path: image file to write (PNG, SVG or PDF by suffix).
        samples: ``(n, p)`` metres; the first three columns are drawn.
        target_frames: ``(K,)`` indices of the targets.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = samples.shape[0]
    rec = interpolate(target_frames, samples[target_frames], n)
    err = np.linalg.norm(samples - rec, axis=1) * 1000.0
    dims = min(3, samples.shape[1])
    fig, axes = plt.subplots(dims + 1, 1, figsize=(9, 2.0 * (dims + 1)), sharex=True)
    frames = np.arange(n)
    for d in range(dims):
        ax = axes[d]
        for f in target_frames:
            ax.axvline(f, color="0.85", lw=0.6, zorder=0)
        ax.plot(frames, samples[:, d] * 1000.0, color="k", lw=1.0, label="capture")
        ax.plot(
            frames,
            rec[:, d] * 1000.0,
            color="tab:red",
            lw=0.9,
            ls="--",
            label="DPPLA reconstruction",
        )
        ax.plot(target_frames, samples[target_frames, d] * 1000.0, "o", color="tab:red", ms=2.5)
        ax.set_ylabel(f"{labels[d % len(labels)]} (mm)")
    axes[0].legend(loc="upper right", fontsize=8)
    if title:
        axes[0].set_title(title)
    axes[-1].plot(frames, err, color="tab:blue", lw=0.9)
    axes[-1].set_ylabel("error (mm)")
    axes[-1].set_xlabel("frame")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
