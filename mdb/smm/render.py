"""Offscreen video of a playback: the humanoid, the target path and the targets.

Frames are sampled at a fixed video rate from the postures logged at every control tick
(hinge joints, so linear interpolation is exact enough) and rendered with MuJoCo's offscreen
renderer (``MUJOCO_GL=egl`` by default); the desired path is drawn as line segments and the
targets as small spheres added to the scene (``mjv_initGeom``). Beside the arm, at the same
size and moving with it, the captured arm of that moment (shifted :data:`BESIDE` metres
outward, so it does not hide inside the model's arm): its wrist as an orange sphere and, when
the clip keeps its elbow, the captured shoulder-elbow-wrist as orange lines, so that a viewer
sees whether the arm does what the person did. MP4 is encoded by imageio-ffmpeg; a ``.gif``
suffix writes a GIF.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mdb.smm.errors import SmmError
from mdb.smm.model import gl_backend, load_model

if TYPE_CHECKING:
    from mdb.smm.player import PlayResult

#: most path segments drawn per arm (the scene has a fixed geom budget)
MAX_SEGMENTS = 600
#: the x264 preset of MP4 encoding: "veryfast" encodes about 3 times faster than the default
#: ("medium") for these flat-shaded frames, which otherwise cost more than rendering them
PRESET = "veryfast"


@dataclass(frozen=True)
class RenderStats:
    """Attributes: frames written, seconds spent rendering and encoding, and their ratio."""

    frames: int
    seconds: float

    @property
    def fps(self) -> float:
        """Rendered (and encoded) frames per wall-clock second."""
        return self.frames / self.seconds if self.seconds > 0 else float("inf")


def render(
    result: PlayResult,
    out: Path,
    *,
    fps: float = 30.0,
    width: int = 640,
    height: int = 480,
    progress: Callable[[int, int], None] | None = None,
) -> RenderStats:
    """Write a video of ``result`` to ``out`` (``.mp4`` or ``.gif``).

    Args:
        progress: called as ``progress(done, total)`` (frames) before the first frame and
            after each one. An exception it raises stops the render between two frames and
            is raised from here (the file is then incomplete: the caller removes it).

    Raises:
        SmmError: no OpenGL context could be made, or the encoder failed.
    """
    gl_backend()
    import imageio.v2 as imageio  # type: ignore[import-untyped,unused-ignore]
    import mujoco

    model = load_model(result.xml)
    data = mujoco.MjData(model)
    times = result.tick_times
    frame_times = np.arange(times[0], times[-1] + 1e-9, 1.0 / fps)
    qpos = np.column_stack(
        [np.interp(frame_times, times, result.qpos[:, j]) for j in range(model.nq)]
    )
    try:
        renderer = mujoco.Renderer(model, height, width, max_geom=4000)
    except Exception as exc:  # the GL backends raise several kinds
        raise SmmError(
            f"no offscreen OpenGL context ({exc}); try MUJOCO_GL=egl or osmesa"
        ) from None
    camera = video_camera({arm.side for arm in result.arms})
    kwargs: dict[str, Any] = (
        {"duration": 1000.0 / fps, "loop": 0}
        if out.suffix.lower() == ".gif"
        else {"fps": fps, "macro_block_size": 8, "ffmpeg_params": ["-preset", PRESET]}
    )
    began = time.perf_counter()
    try:
        writer: Any
        with imageio.get_writer(str(out), **kwargs) as writer:
            total = len(qpos)
            if progress is not None:
                progress(0, total)
            for i, (t, q) in enumerate(zip(frame_times, qpos, strict=True)):
                data.qpos[:] = q
                mujoco.mj_kinematics(model, data)
                renderer.update_scene(data, camera)
                _draw_path(renderer.scene, result)
                _draw_capture(renderer.scene, result, float(t))
                writer.append_data(renderer.render())
                if progress is not None:
                    progress(i + 1, total)
    except (OSError, RuntimeError, ValueError) as exc:
        raise SmmError(f"could not write {out}: {exc}") from None
    finally:
        renderer.close()
    return RenderStats(len(qpos), time.perf_counter() - began)


#: The view of the videos, the same as the web page's 3-D view (``cameraDirection`` in
#: ``mdb/web/static/js/view3d.js``): from the front (+x, the body frame's forward), turned
#: this many degrees toward the side that plays (both arms: straight on) ...
CAMERA_AZIMUTH = 35.0
#: ... and this many degrees above.
CAMERA_ELEVATION = 20.0


def video_camera(sides: set[str]) -> Any:
    """The free camera of a video of the arms ``sides`` (``{"r"}``, ``{"l"}`` or both): at
    2.2 m from the chest, looking from the front-right (right arm), front-left or the front.
    MuJoCo's ``azimuth`` is the direction the camera looks along (180: toward -x, so the
    camera stands at +x, in front of the humanoid, which faces +x)."""
    import mujoco

    turn = CAMERA_AZIMUTH if sides == {"r"} else -CAMERA_AZIMUTH if sides == {"l"} else 0.0
    camera = mujoco.MjvCamera()
    camera.lookat[:] = (0.15, 0.0, 1.15)
    camera.distance, camera.azimuth, camera.elevation = 2.2, 180.0 - turn, -CAMERA_ELEVATION
    return camera


def _draw_path(scene: object, result: PlayResult) -> None:
    import mujoco

    eye = np.eye(3).ravel()
    for arm in result.arms:
        path = arm.desired[:: max(1, len(arm.desired) // MAX_SEGMENTS)]
        for a, b in zip(path[:-1], path[1:], strict=True):
            if scene.ngeom >= scene.maxgeom:  # type: ignore[attr-defined]
                return
            g = scene.geoms[scene.ngeom]  # type: ignore[attr-defined]
            mujoco.mjv_initGeom(
                g,
                mujoco.mjtGeom.mjGEOM_LINE,
                np.zeros(3),
                np.zeros(3),
                eye,
                np.array([0.1, 0.5, 0.1, 1.0], dtype=np.float32),
            )
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, 3.0, a, b)
            scene.ngeom += 1  # type: ignore[attr-defined]
        for p in arm.targets:
            if scene.ngeom >= scene.maxgeom:  # type: ignore[attr-defined]
                return
            mujoco.mjv_initGeom(
                scene.geoms[scene.ngeom],  # type: ignore[attr-defined]
                mujoco.mjtGeom.mjGEOM_SPHERE,
                np.array([0.006, 0.0, 0.0]),
                p,
                eye,
                np.array([0.85, 0.15, 0.1, 1.0], dtype=np.float32),
            )
            scene.ngeom += 1  # type: ignore[attr-defined]


#: the captured arm's colour in the video
CAPTURE_RGBA = np.array([0.95, 0.55, 0.1, 1.0], dtype=np.float32)
#: how far outward (metres, along the model's y) the captured arm is drawn beside the arm
BESIDE = 0.7


def _draw_capture(scene: object, result: PlayResult, t: float) -> None:
    """The captured arm at time ``t``: the (retargeted) wrist, and shoulder-elbow-wrist when
    the elbow was kept."""
    import mujoco

    eye = np.eye(3).ravel()
    for arm in result.arms:
        i = int(np.clip(np.searchsorted(arm.times, t), 0, len(arm.times) - 1))
        shift = np.array([0.0, -BESIDE if arm.side == "r" else BESIDE, 0.0])
        wrist = arm.capture[i] + shift
        points = [wrist]
        if arm.capture_elbow is not None and np.all(np.isfinite(arm.capture_elbow[i])):
            points = [arm.retargeting.offset + shift, arm.capture_elbow[i] + shift, wrist]
        for a, b in zip(points[:-1], points[1:], strict=True):
            if scene.ngeom >= scene.maxgeom:  # type: ignore[attr-defined]
                return
            g = scene.geoms[scene.ngeom]  # type: ignore[attr-defined]
            mujoco.mjv_initGeom(
                g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), eye, CAPTURE_RGBA
            )
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, 5.0, a, b)
            scene.ngeom += 1  # type: ignore[attr-defined]
        if scene.ngeom >= scene.maxgeom:  # type: ignore[attr-defined]
            return
        mujoco.mjv_initGeom(
            scene.geoms[scene.ngeom],  # type: ignore[attr-defined]
            mujoco.mjtGeom.mjGEOM_SPHERE,
            np.array([0.015, 0.0, 0.0]),
            wrist,
            eye,
            CAPTURE_RGBA,
        )
        scene.ngeom += 1  # type: ignore[attr-defined]
