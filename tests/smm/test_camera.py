"""The videos' camera: the same view as the web page's 3-D view (``cameraDirection`` in
``mdb/web/static/js/view3d.js``; ``tests/web/test_e2e_share.py`` checks the page's)."""

from __future__ import annotations

import numpy as np
import pytest

from mdb.smm.render import CAMERA_AZIMUTH, CAMERA_ELEVATION, video_camera


def expected(turn_degrees: float) -> np.ndarray:
    """From the view's centre to the camera: in front (+x), ``turn`` toward +y, above."""
    az, el = np.radians(turn_degrees), np.radians(CAMERA_ELEVATION)
    return np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])


@pytest.mark.parametrize(
    ("sides", "turn"),
    [({"r"}, -CAMERA_AZIMUTH), ({"l"}, CAMERA_AZIMUTH), ({"r", "l"}, 0.0)],
)
def test_the_video_looks_from_the_front_toward_the_side_that_plays(sides, turn):
    """Where MuJoCo itself puts the camera (mjv_updateScene, no OpenGL needed)."""
    import mujoco

    from mdb.smm.model import load_model

    model = load_model()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    scene = mujoco.MjvScene(model, maxgeom=100)
    camera = video_camera(sides)
    mujoco.mjv_updateScene(
        model, data, mujoco.MjvOption(), None, camera, mujoco.mjtCatBit.mjCAT_ALL, scene
    )
    eye = np.mean([c.pos for c in scene.camera], axis=0)
    direction = (eye - np.asarray(camera.lookat)) / np.linalg.norm(eye - camera.lookat)
    np.testing.assert_allclose(direction, expected(turn), atol=1e-3)
    assert np.linalg.norm(eye - camera.lookat) == pytest.approx(2.2, abs=0.05)
