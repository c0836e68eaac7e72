"""The paper's Fig. 3: the captured path, the targets and the simulated path (matplotlib)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from mdb.smm.player import PlayResult


def plot_play(path: Path, result: PlayResult, *, title: str = "") -> None:
    """Per arm, a 3-D view and the coordinates against time of the (retargeted) capture, the
    targets and the simulated wrist; written to ``path`` (PNG, SVG or PDF by suffix)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = len(result.arms)
    fig = plt.figure(figsize=(12, 4.2 * rows))
    for r, arm in enumerate(result.arms):
        ax = fig.add_subplot(rows, 2, 2 * r + 1, projection="3d")
        ax.plot(*arm.capture.T, color="0.6", lw=2.5, label="captured")
        ax.plot(*arm.simulated.T, color="tab:blue", lw=1.0, label="simulated")
        ax.scatter(*arm.targets.T, color="tab:red", s=10, label="targets")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.set_title(
            f"{arm.name or arm.side} ({arm.retargeting.kind}, scale {arm.retargeting.scale:.2f})"
        )
        ax.legend(loc="upper left", fontsize=8)
        ax2 = fig.add_subplot(rows, 2, 2 * r + 2)
        for c, name in enumerate("xyz"):
            ax2.plot(arm.times, arm.capture[:, c], color="0.6", lw=2.5)
            ax2.plot(arm.times, arm.simulated[:, c], color="tab:blue", lw=1.0)
            ax2.plot(arm.target_times, arm.targets[:, c], "o", color="tab:red", ms=3)
            ax2.annotate(name, (arm.times[0], arm.capture[0, c]), fontsize=8)
        ax2.set_xlabel("time (s)")
        ax2.set_ylabel("position (m)")
        ax2.set_title(f"RMS {arm.rms * 1000:.2f} mm vs targets, max {arm.max * 1000:.2f} mm")
    fig.suptitle(title or f"playback, {result.controller} controller")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
