"""A composition's figure and its playback on the simulated arms (heavy imports inside)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mdb.compose.output import on_grid
from mdb.compose.records import Composition

if TYPE_CHECKING:
    from mdb.smm.player import ArmTrack, PlayResult

#: Line colours of the right and the left wrist.
COLOURS = {"R": "tab:blue", "L": "tab:green"}


def plot_composition(path: Path, comp: Composition, *, title: str = "") -> None:
    """Each coordinate and the speed against time for every wrist, targets dotted, joins and
    their smoothing windows shaded.

    Args:
        path: the image to write (PNG, SVG or PDF by suffix).
        comp: the composition.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(10, 8), sharex=True)
    for side in comp.sides:
        times, samples, _ = on_grid(comp, side=side.side)
        colour = COLOURS.get(side.side, "tab:blue")
        label = {"R": "right wrist", "L": "left wrist"}.get(side.side, side.side)
        speed = np.linalg.norm(np.gradient(samples, times, axis=0), axis=1)
        for d, ax in enumerate(axes[:3]):
            ax.plot(times, samples[:, d], lw=1.0, color=colour, label=label)
            ax.plot(side.times, side.coords[:, d], ".", ms=2.5, color=colour)
        axes[3].plot(times, speed, lw=1.0, color=colour, label=label)
        for ax in axes:
            for j in side.joins:
                if j.window[1] > j.window[0]:
                    ax.axvspan(*j.window, color=colour, alpha=0.12)
    for d, ax in enumerate(axes[:3]):
        ax.set_ylabel(f"{'xyz'[d]} (m)")
    axes[3].set_ylabel("speed (m/s)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        for start, _ in comp.spans[1:]:
            ax.axvline(start, color="red", lw=0.8)
    if len(comp.sides) > 1:
        axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(title or " + ".join(comp.items))
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def arm_tracks(comp: Composition) -> list[ArmTrack]:
    """What :func:`mdb.smm.play_tracks` plays: each side on its arm (``R`` on the right). A
    composition of body-frame pieces is shoulder-relative already: it plays about the arm's
    shoulder at the arm-length ratio, as its clips do (the room's: centred in the workspace)."""
    import numpy as np

    from mdb.smm import ArmTrack

    body = comp.placement == "body"
    tracks = []
    for side in comp.sides:
        times, samples, frames = on_grid(comp, side=side.side)
        shoulder = np.zeros_like(samples) if body else None
        tracks.append(ArmTrack(side.side.lower(), times, samples, frames, shoulder))
    return tracks


def play_composition(comp: Composition, **options: Any) -> PlayResult:
    """Play the composed paths on the arms (options of :func:`mdb.smm.play_tracks`)."""
    from mdb.smm import play_tracks

    options.setdefault("up", comp.up)
    return play_tracks(arm_tracks(comp), **options)


def render_composition(comp: Composition, video: Path, **options: Any) -> dict[str, Any]:
    """Play the composition on the arms (:func:`play_composition`) and write the video
    (``.mp4`` or ``.gif``); what ``--json`` reports of it."""
    from mdb.smm.render import render

    result = play_composition(comp, **options)
    stats = render(result, video)
    return {
        "path": str(video),
        "frames": stats.frames,
        "rms_mm": result.rms * 1000.0,
        "max_mm": result.max * 1000.0,
        "arms": [
            {"side": a.side, "rms_mm": a.rms * 1000.0, "max_mm": a.max * 1000.0}
            for a in result.arms
        ],
    }
