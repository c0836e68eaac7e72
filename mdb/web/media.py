"""Figures and playback videos of the service, rendered on first request and cached.

A clip's video plays its wrist (and, as ``mdb play`` does, the other wrist of its capture
when stored and starting at the same time) on the simulated arm; a composition's video plays
the composed path. Frames are sampled from the first control tick, which is the first
sample (the clip's ``start_time``, or 0 for a composition), at ``fps`` frames per second
and encoded at that rate, so video time ``t`` is clip time ``start_time + t`` in real time.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mdb import __version__
from mdb.store import Clip, Store
from mdb.web.params import RenderTooLong
from mdb.web.render_cache import Progress, RenderCache
from mdb.web.views import content_hash

if TYPE_CHECKING:
    from mdb.smm.player import PlayResult

#: pyplot keeps global state: one figure is drawn at a time in this process.
_PLOT_LOCK = threading.Lock()


@dataclasses.dataclass(frozen=True)
class VideoSettings:
    """How videos are rendered (part of every video's cache key)."""

    width: int = 640
    height: int = 480
    fps: float = 30.0
    controller: str = "knn"
    profile: str = "linear"
    max_seconds: float = 60.0

    def key(self) -> dict[str, Any]:
        from mdb.smm import PLAYER_VERSION  # a new controller must not serve old videos

        return {
            "player": PLAYER_VERSION,
            "width": self.width,
            "height": self.height,
            "fps": self.fps,
            "controller": self.controller,
            "profile": self.profile,
            "mdb": __version__,
        }

    def render(self, result: PlayResult, out: Path, progress: Progress) -> None:
        """Encode a played result to the MP4 ``out`` at these settings."""
        from mdb.smm.render import render

        render(
            result,
            out,
            fps=self.fps,
            width=self.width,
            height=self.height,
            progress=progress,
        )


def fingerprint(value: Any) -> str:
    """A hash of what a render shows: every field of a record (dataclasses, tuples and
    lists walked; arrays by their bytes), so that a field added later is covered too."""
    arrays: list[Any] = []
    shape: list[object] = []

    def walk(v: Any) -> None:
        if isinstance(v, np.ndarray):
            arrays.append(v)
            shape.append("array")
        elif dataclasses.is_dataclass(v) and not isinstance(v, type):
            shape.append(type(v).__name__)
            for f in dataclasses.fields(v):
                shape.append(f.name)
                walk(getattr(v, f.name))
        elif isinstance(v, list | tuple):
            shape.append(("seq", len(v)))
            for item in v:
                walk(item)
        else:
            shape.append(repr(v))

    walk(value)
    return content_hash(*arrays, extra=tuple(shape))


def _check_length(what: str, seconds: float, settings: VideoSettings) -> None:
    if seconds > settings.max_seconds:
        raise RenderTooLong(
            f"{what} lasts {seconds:.1f} s; this service renders at most "
            f"{settings.max_seconds:g} s (mdb serve --max-render-seconds)"
        )


def figure(store: Store, cache: RenderCache, clip: Clip, which: str) -> Path:
    """The cached PNG of the paper's Fig. 2 (``which="fig2"``, as ``mdb show --plot``) or
    Fig. 4 (``"fig4"``, as ``mdb analyze --plot``, with Fig. 5 below it)."""
    data = store.clip_data(clip.name)
    key = {
        "store": store.identity(),
        "clip": content_hash(
            data.samples, data.target_frames, extra=(clip.name, clip.rate, clip.start_time)
        ),
        "mdb": __version__,
    }

    def draw(out: Path) -> None:
        if which == "fig2":
            from mdb.dppla.figure import plot_approximation

            with _PLOT_LOCK:
                plot_approximation(out, data.samples, data.target_frames, title=clip.name)
        else:
            from mdb.analysis import analyze_clip
            from mdb.analysis.figures import plot_analysis

            result = analyze_clip(store, clip.name)
            with _PLOT_LOCK:
                plot_analysis(out, result)

    return cache.get(which, key, ".png", draw)


@dataclasses.dataclass(frozen=True)
class VideoJob:
    """What a video request renders: its cache ``kind``, ``key`` and ``draw(out, progress)``."""

    kind: str
    key: dict[str, Any]
    draw: Callable[[Path, Progress], None]

    def target(self, cache: RenderCache) -> Path:
        """The cache file of this video."""
        return cache.target(self.kind, self.key, ".mp4")


def clip_video_job(store: Store, clip: Clip, settings: VideoSettings) -> VideoJob:
    """The render of ``clip`` played on the arm (nothing is rendered yet).

    Raises:
        RenderTooLong: the clip lasts longer than ``settings.max_seconds``.
    """
    from mdb.smm.player import clip_tracks

    _check_length(f"clip {clip.name!r}", clip.duration, settings)
    tracks = clip_tracks(store, clip.name, both=True)
    # the partner wrist only when it starts with this clip: video time 0 is its first sample
    tracks = [tr for tr in tracks if abs(float(tr.times[0]) - clip.start_time) < 1e-9]
    up = clip.vertical
    key = {
        "store": store.identity(),
        "tracks": [fingerprint(tr) for tr in tracks],
        "up": up,
        **settings.key(),
    }

    def draw(out: Path, progress: Progress) -> None:
        from mdb.smm import play_tracks

        progress.stage("preparing")
        result = play_tracks(
            tracks, controller=settings.controller, profile=settings.profile, up=up
        )
        settings.render(result, out, progress)

    return VideoJob("video", key, draw)


def composition_video_job(store: Store, comp: Any, settings: VideoSettings) -> VideoJob:
    """The render of a composition (:class:`mdb.compose.Composition`) on the arm."""
    _check_length("the composition", comp.duration, settings)
    key = {
        "store": store.identity(),
        "composition": fingerprint(comp),
        **settings.key(),
    }

    def draw(out: Path, progress: Progress) -> None:
        from mdb.compose.figure import play_composition

        progress.stage("preparing")
        result = play_composition(comp, controller=settings.controller, profile=settings.profile)
        settings.render(result, out, progress)

    return VideoJob("compose-video", key, draw)
