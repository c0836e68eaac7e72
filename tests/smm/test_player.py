"""Playback on tiny inline models: tracking, determinism, limits, retargeting, errors."""

from __future__ import annotations

import numpy as np
import pytest

from mdb.errors import InvalidInputError
from mdb.smm import desired_path, play
from mdb.smm.errors import SmmError
from mdb.smm.retarget import REACH
from tests.smm.conftest import TINY_ARM, ellipse_track

SMALL = {"babbling": 3000, "neighbours": 24}


@pytest.fixture(scope="module")
def knn(cache_dir):
    t, x = ellipse_track()
    return play(t, x, xml=TINY_ARM, cache_dir=cache_dir, **SMALL)


def test_learned_inverse_tracks_a_human_speed_ellipse(knn):
    assert knn.retargeting == "centred"
    assert knn.arms[0].retargeting.scale == 1.0  # the ellipse fits the workspace ball
    assert knn.rms < 2e-3
    assert knn.experience[0] > 200  # the incremental update added what the arm did


def test_exact_jacobian_reference_tracks_better_than_2mm(cache_dir):
    t, x = ellipse_track()
    result = play(t, x, xml=TINY_ARM, controller="dls", cache_dir=cache_dir)
    assert result.rms < 2e-3
    assert result.babbling == {}


def test_simulation_is_deterministic_for_a_seed(knn, cache_dir):
    t, x = ellipse_track()
    again = play(t, x, xml=TINY_ARM, cache_dir=cache_dir, **SMALL)
    assert again.babbling["cached"] is True
    np.testing.assert_array_equal(again.qpos, knn.qpos)
    np.testing.assert_array_equal(again.arms[0].simulated, knn.arms[0].simulated)


def test_a_given_retargeting_replays_a_part_where_the_whole_was_played(knn, cache_dir):
    from dataclasses import replace

    t, x = ellipse_track()
    fixed = replace(knn.arms[0].retargeting, offset=knn.arms[0].retargeting.offset + 0.01)
    again = play(t, x, xml=TINY_ARM, cache_dir=cache_dir, retargeting=[fixed], **SMALL)
    assert again.arms[0].retargeting is fixed  # used as given, not fitted again
    np.testing.assert_allclose(again.arms[0].desired - knn.arms[0].desired, 0.01, atol=1e-12)
    with pytest.raises(InvalidInputError, match="one retargeting per track"):
        play(t, x, xml=TINY_ARM, cache_dir=cache_dir, retargeting=[fixed, fixed], **SMALL)


def test_joint_and_torque_limits_hold(cache_dir):
    import mujoco

    model = mujoco.MjModel.from_xml_string(TINY_ARM)
    t = np.arange(200) / 100.0
    # a fast path far outside the ball, scaled into it: pushes joints and torques
    x = np.column_stack([np.zeros(200), 2.0 * np.sin(9 * t), 2.0 * np.cos(13 * t)])
    result = play(t, x, xml=TINY_ARM, cache_dir=cache_dir, **SMALL)
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
    assert np.all(result.qpos >= lo - 0.02) and np.all(result.qpos <= hi + 0.02)
    limit = model.actuator_ctrlrange[:, 1]
    assert np.all(np.abs(result.ctrl) <= limit + 1e-9)


def test_feedforward_tracks_sparse_targets(cache_dir):
    t, x = ellipse_track(150)
    frames = np.r_[np.arange(0, 150, 10), 149]
    result = play(
        t,
        x,
        target_frames=frames,
        xml=TINY_ARM,
        controller="dls",
        feedforward=True,
        cache_dir=cache_dir,
    )
    assert result.arms[0].targets.shape == (frames.size, 3)
    assert result.rms < 5e-3


def test_shoulder_retargeting_scales_by_arm_length(cache_dir):
    t, x = ellipse_track(100)
    shoulder = np.zeros_like(x) + [0.0, 0.0, 0.2]
    wrist = shoulder + [0.3, 0.0, -0.2] + 0.5 * x
    result = play(t, wrist, shoulder=shoulder, xml=TINY_ARM, controller="dls", cache_dir=cache_dir)
    arm = result.arms[0]
    assert result.retargeting == "shoulder"
    reach = np.max(np.linalg.norm(wrist - shoulder, axis=1))
    assert arm.retargeting.scale == pytest.approx(
        REACH * 0.57 / reach, rel=1e-3
    )  # off the straight arm


def test_minimum_jerk_profile_passes_targets_at_rest():
    tt = np.array([0.0, 1.0, 2.0])
    tx = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 1.0, 0]])
    t = np.array([0.0, 0.5, 1.0, 1.001, 2.0])
    lin = desired_path(tt, tx, t)
    mj = desired_path(tt, tx, t, profile="minjerk")
    np.testing.assert_allclose(mj[[0, 2, 4]], tx)
    np.testing.assert_allclose(mj[1], lin[1])  # symmetric profile: halfway at mid-time
    assert mj[3, 1] < lin[3, 1]  # starts slower than constant velocity


def test_bad_input_is_reported():
    t, x = ellipse_track(50)
    with pytest.raises(InvalidInputError, match="controller must be one of dls, knn"):
        play(t, x, xml=TINY_ARM, controller="pid")
    with pytest.raises(InvalidInputError, match="no arm 'l'; arms: r"):
        play(t, x, xml=TINY_ARM, side="l")
    with pytest.raises(InvalidInputError, match="target frames"):
        play(t, x, xml=TINY_ARM, target_frames=np.array([0, 10]))
    with pytest.raises(SmmError, match="does not compile"):
        play(t, x, xml="<mujoco><bogus/></mujoco>")


def test_inverse_dynamics_feedforward_removes_the_lag(cache_dir):
    t, x = ellipse_track(150)
    frames = np.r_[np.arange(0, 150, 10), 149]
    runs = {
        (profile, dynamics): play(
            t,
            x,
            target_frames=frames,
            xml=TINY_ARM,
            controller="dls",
            profile=profile,
            inverse_dynamics=dynamics,
            cache_dir=cache_dir,
        )
        for profile in ("linear", "minjerk")
        for dynamics in (True, False)
    }
    # sparse targets: the PID alone lags at every corner; min-jerk (stop-and-go, 1.9x the
    # mean speed) even loses the cascade's stability; the feed-forward tracks both (under
    # 1 mm with the kinematic layer's 0.1 m damping, 0.5 mm with the 5 mm before it)
    assert runs["linear", True].rms < 1e-3
    assert runs["linear", False].rms > 3 * runs["linear", True].rms
    assert runs["minjerk", True].rms < 1e-3
    assert runs["minjerk", False].rms > 10 * runs["minjerk", True].rms
    limit = 60.0
    assert np.all(np.abs(runs["minjerk", True].ctrl) <= limit)


def test_the_damping_is_a_length_at_the_captures_size(cache_dir):
    """A path shrunk into the workspace ball keeps its precision: the arm's damping is the
    capture-size damping times the scale (an unscaled 0.1 m lagged it ~4x more)."""
    from dataclasses import replace

    from mdb.smm.controllers import KinematicGains

    g = KinematicGains()
    assert g.at_scale(0.1).damping == pytest.approx(0.1 * g.damping)
    assert g.at_scale(1.0) == g
    t, x = ellipse_track(300)
    big = x * 8.0  # a 1.2 m ellipse: centred in the ball at about an eighth of its size
    scaled = play(t, big, controller="dls", cache_dir=cache_dir)
    assert scaled.arms[0].retargeting.scale < 0.3
    unscaled = play(
        t,
        big,
        controller="dls",
        cache_dir=cache_dir,
        gains=replace(g, damping=g.damping / scaled.arms[0].retargeting.scale),
    )
    assert scaled.rms < 0.5e-3
    assert unscaled.rms > 2 * scaled.rms
