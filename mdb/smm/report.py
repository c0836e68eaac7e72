"""What ``mdb play`` reports: a playback of a stored clip as JSON-ready data
(``schemas/play.schema.json``) and as text lines."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from mdb.smm.player import PlayResult
    from mdb.store import Store


def play_report(
    store: Store,
    clip: str,
    *,
    video: Path | None = None,
    figure: Path | None = None,
    both: bool = True,
    hand: bool = False,
    **options: Any,
) -> dict[str, Any]:
    """Play ``clip`` (:func:`mdb.smm.play_clip`), optionally render and plot it; the report.

    Args:
        video: an ``.mp4`` or ``.gif`` to write (640x480, 30 frames per second).
        figure: the paper's Fig. 3 to write.
        both: play the other wrist of the capture too, when stored.
        hand: point the hand as the capture's stored hand point does (:func:`clip_tracks`).
        options: of :func:`mdb.smm.play_tracks`.
    """
    from mdb.smm.player import play_clip

    result = play_clip(store, clip, both=both, hand=hand, **options)
    report = result_dict(result, clip)
    if video is not None:
        from mdb.smm.render import render

        stats = render(result, video)
        report["video"] = {"path": str(video), "frames": stats.frames, "render_fps": stats.fps}
    if figure is not None:
        from mdb.smm.figure import plot_play

        plot_play(figure, result, title=clip)
        report["figure"] = str(figure)
    return report


def _degrees(angles: Any, how: str) -> float | None:
    """The mean or max of ``angles`` (radians, or None) in degrees, or None."""
    if angles is None or len(angles) == 0:
        return None
    return float(math.degrees(np.mean(angles) if how == "mean" else np.max(angles)))


def result_dict(result: PlayResult, clip: str) -> dict[str, Any]:
    """A :class:`~mdb.smm.player.PlayResult` as the JSON of ``mdb play``.

    ``hand_mean_deg`` and ``hand_max_deg`` (overall and per arm) are the angle between the
    simulated and the desired hand direction (wrist to hand marker), None for an arm whose
    track has no hand marker. Per arm, ``unreachable_fraction`` is the fraction of the samples
    whose desired point the arm cannot reach (:mod:`mdb.smm.reach`), ``unreachable_max_mm``
    how far beyond reach the desired path goes, and ``reach_rms_mm`` the RMS distance from the
    reachable path the arm was steered along (``rms_mm`` minus what is out of reach).
    """
    return {
        "clip": clip,
        "controller": result.controller,
        "retargeting": result.retargeting,
        "duration": result.duration,
        "rms_mm": result.rms * 1000,
        "max_mm": result.max * 1000,
        "rms_capture_mm": result.rms_capture * 1000,
        "realtime_factor": result.realtime_factor,
        "hand_mean_deg": _degrees(result.hand_error, "mean"),
        "hand_max_deg": _degrees(result.hand_error, "max"),
        "babbling": dict(result.babbling),
        "arms": [
            {
                "side": a.side,
                "clip": a.name,
                "targets": int(a.targets.shape[0]),
                "retargeting": a.retargeting.kind,
                "scale": a.retargeting.scale,
                "rms_mm": a.rms * 1000,
                "max_mm": a.max * 1000,
                "rms_capture_mm": a.rms_capture * 1000,
                "hand_mean_deg": _degrees(a.hand_error, "mean"),
                "hand_max_deg": _degrees(a.hand_error, "max"),
                "unreachable_fraction": a.unreachable_fraction,
                "unreachable_max_mm": a.unreachable_max * 1000,
                "reach_rms_mm": float(np.sqrt(np.mean(a.reach_error**2))) * 1000,
            }
            for a in result.arms
        ],
    }


def text_lines(report: dict[str, Any]) -> list[str]:
    """The report as the lines ``mdb play`` prints."""
    lines = [
        f"{report['clip']}: {report['duration']:.2f} s with the {report['controller']} "
        f"controller, {report['realtime_factor']:.1f}x real time",
    ]
    for a in report["arms"]:
        lines.append(
            f"  {a['clip']} ({'right' if a['side'] == 'r' else 'left'} arm, {a['targets']} "
            f"targets, {a['retargeting']} x{a['scale']:.2f}): rms {a['rms_mm']:.3f} mm, "
            f"max {a['max_mm']:.3f} mm, rms vs capture {a['rms_capture_mm']:.3f} mm"
            + (
                ""
                if a.get("hand_mean_deg") is None
                else f", hand direction mean {a['hand_mean_deg']:.1f} deg, "
                f"max {a['hand_max_deg']:.1f} deg"
            )
            + (
                ""
                if not a.get("unreachable_fraction")
                else f"; {a['unreachable_fraction'] * 100:.0f} % of the path out of reach, "
                f"by up to {a['unreachable_max_mm']:.1f} mm (rms {a['reach_rms_mm']:.3f} mm "
                "from the reachable path)"
            )
        )
    if "video" in report:
        v = report["video"]
        lines.append(f"  video    {v['path']} ({v['frames']} frames, {v['render_fps']:.1f} fps)")
    if "figure" in report:
        lines.append(f"  figure   {report['figure']}")
    return lines
