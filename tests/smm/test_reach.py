"""Paths beyond what the arm can reach: the arm tracks the nearest reachable point, with an
error equal to the unreachable distance, and comes back to tracking when the path does."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mdb.smm import ArmTrack, play_tracks
from mdb.smm.model import find_arms, load_model
from mdb.smm.reach import arm_reach
from mdb.smm.report import result_dict, text_lines
from mdb.smm.retarget import Retargeting
from tests.conftest import ROOT

#: the identity: paths given in the model frame are played where they are (not centred)
AS_GIVEN = Retargeting("centred", 1.0, np.eye(3), np.zeros(3), np.zeros(3))
SMALL = {"babbling": 8000, "neighbours": 24}


@pytest.fixture(scope="module")
def arm():
    return find_arms(load_model())["r"]


def _play(t, x, controller, cache_dir):
    frames = np.r_[np.arange(0, t.size - 1, 5), t.size - 1]
    track = ArmTrack("r", t, x, frames)
    return play_tracks(
        [track], retargeting=[AS_GIVEN], controller=controller, cache_dir=cache_dir, **SMALL
    )


def test_the_shell_is_the_arms_reach(arm):
    reach = arm_reach(load_model(), arm)
    assert reach.outer == pytest.approx(0.99 * 0.57, abs=1e-4)  # 1 % inside the straight arm
    assert reach.inner == pytest.approx(0.1197, abs=2e-3)  # the elbow flexed to 2.75 rad
    inside = arm.centre + np.array([[0.0, 0.0, 0.0], [0.1, 0.05, -0.05]])
    np.testing.assert_array_equal(reach.project(inside), inside)
    far = arm.shoulder + np.array([[0.0, 0.0, -0.8], [0.05, 0.0, 0.0]])
    moved = reach.project(far)
    np.testing.assert_allclose(
        np.linalg.norm(moved - arm.shoulder, axis=1), [reach.outer, reach.inner]
    )
    np.testing.assert_allclose(reach.outside(far), [0.8 - reach.outer, reach.inner - 0.05])


@pytest.mark.parametrize("controller", ["knn", "dls"])
def test_a_path_starting_beyond_reach_is_tracked_where_reachable(arm, controller, cache_dir):
    # the reported failure reduced: the first point 0.24 m from the workspace centre, 0.59 m
    # from the shoulder (the straight arm is 0.57 m), lingering near full extension for 0.4 s,
    # then to the centre. The arm used to start straight (a singular posture, where the
    # damped inverse's gain peaks) and swing at its torque limits: with the exact Jacobian
    # 200-500 mm off for good (the left arm of a composed gait: 570-900 mm for 2.8 s)
    t = np.arange(0.0, 1.5, 0.01)
    out = (arm.centre - arm.shoulder) / np.linalg.norm(arm.centre - arm.shoulder)
    x = arm.centre + np.interp(t, [0.0, 0.4, 1.2], [0.24, 0.2, 0.0])[:, None] * out
    a = _play(t, x, controller, cache_dir).arms[0]
    beyond = 0.59 - 0.99 * 0.57
    assert a.unreachable_max == pytest.approx(beyond, abs=1e-3)
    assert 0.0 < a.unreachable_fraction < 0.2
    # the error is what is out of reach, no more (plus the tracking error: 3 mm with a 5 mm
    # damping, 5 mm with the 0.1 m one that keeps walking arms near full extension from
    # bursting, docs/smm.md: the damped arm comes back into reach a little later)
    assert np.all(a.error <= a.unreachable + 6e-3)
    assert a.reach_error.max() < 6e-3
    # tracking again (knn: babbled over the whole joint ranges, sparser near this ball)
    assert a.error[a.times > 0.5].max() < (4e-3 if controller == "knn" else 2.5e-3)


@pytest.mark.parametrize("controller", ["knn", "dls"])
def test_a_large_error_is_closed_without_running_away(arm, controller, cache_dir):
    # a reachable path that jumps 0.3 m sideways and back (a gap in a plain composition):
    # the loop, made for small errors, turned a 0.3 m error into steps the torque limits
    # cannot follow, and the arm swung 200-870 mm off and never came back
    t = np.arange(0.0, 2.0, 0.01)
    side = np.where((t > 0.5) & (t < 1.2), 0.15, -0.15)
    x = arm.centre + np.column_stack([0.05 * np.sin(3 * t), side, 0.05 * np.cos(3 * t)])
    frames = np.arange(t.size)
    track = ArmTrack("r", t, x, frames)
    a = play_tracks(
        [track], retargeting=[AS_GIVEN], controller=controller, cache_dir=cache_dir, **SMALL
    ).arms[0]
    assert a.unreachable_fraction == 0.0
    assert a.error.max() < 0.31  # never farther than the jump
    assert a.error[(a.times > 0.9) & (a.times < 1.2)].max() < 0.05  # caught up
    assert a.error[a.times > 1.8].max() < 3e-3  # and tracking again after the jump back


def test_the_learned_inverse_tracks_the_whole_reach(arm, cache_dir):
    # up above the shoulder and back, 0.71 m from the workspace centre: reachable (the exact
    # Jacobian tracks it); with babbling only near the workspace ball the learned inverse's
    # fits were wrong there (the arm swung 670 mm away, later it stopped at the ball's edge);
    # babbling over the whole joint ranges, it follows the path there too
    t = np.arange(0.0, 2.0, 0.01)
    top = arm.shoulder + np.array([0.1, 0.0, 0.5])
    x = arm.centre + (0.5 - 0.5 * np.cos(np.pi * t))[:, None] * (top - arm.centre)
    exact = _play(t, x, "dls", cache_dir).arms[0]
    assert exact.unreachable_fraction == 0.0
    assert exact.rms < 3e-3  # 0.2 mm with a 5 mm damping; 2.6 mm with 0.1 m near extension
    played = _play(t, x, "knn", cache_dir)
    learned = played.arms[0]
    assert learned.unreachable_fraction == 0.0
    assert learned.rms < 5e-3
    report = result_dict(played, "up")
    schema = json.loads((ROOT / "schemas" / "play.schema.json").read_text())
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(report, schema)
    arm_report = report["arms"][0]
    assert arm_report["unreachable_fraction"] == 0.0
    assert arm_report["reach_rms_mm"] == pytest.approx(arm_report["rms_mm"])
    assert "out of reach" not in text_lines(report)[1]
