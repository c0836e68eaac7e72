"""A composition's figure and its playback on the simulated arm (heavy imports inside)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mdb.compose.core import Composition
from mdb.compose.output import on_grid

if TYPE_CHECKING:
    from mdb.smm.player import PlayResult


def plot_composition(path: Path, comp: Composition, *, title: str = "") -> None:
    """Each coordinate and the speed against time, targets dotted, joins and their smoothing
    windows shaded.

    Args:
        path: the image to write (PNG, SVG or PDF by suffix).
        comp: the composition.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    times, samples, _ = on_grid(comp)
    speed = np.linalg.norm(np.gradient(samples, times, axis=0), axis=1)
    fig, axes = plt.subplots(4, 1, figsize=(10, 8), sharex=True)
    for d, ax in enumerate(axes[:3]):
        ax.plot(times, samples[:, d], lw=1.0)
        ax.plot(comp.times, comp.coords[:, d], ".", ms=2.5)
        ax.set_ylabel(f"{'xyz'[d]} (m)")
    axes[3].plot(times, speed, lw=1.0)
    axes[3].set_ylabel("speed (m/s)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        for j in comp.joins:
            ax.axvline(j.time, color="red", lw=0.8)
            if j.window[1] > j.window[0]:
                ax.axvspan(*j.window, color="red", alpha=0.15)
    axes[0].set_title(title or " + ".join(comp.items))
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def play_composition(comp: Composition, **options: Any) -> PlayResult:
    """Play the composed path on the right arm (options of :func:`mdb.smm.play_tracks`)."""
    from mdb.smm import play

    times, samples, frames = on_grid(comp)
    options.setdefault("up", comp.up)
    return play(times, samples, target_frames=frames, **options)


def render_composition(comp: Composition, video: Path, **options: Any) -> dict[str, Any]:
    """Play and render the composition; what ``--json`` reports of it."""
    from mdb.smm.render import render

    result = play_composition(comp, **options)
    stats = render(result, video)
    return {
        "path": str(video),
        "frames": stats.frames,
        "rms_mm": result.rms * 1000.0,
        "max_mm": result.max * 1000.0,
    }
