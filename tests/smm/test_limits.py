"""Joint and torque limits: a joint at its range's end leaves the wrist's step to the others
(joint clamping), and the motors' torque limits may differ by direction."""

from __future__ import annotations

import numpy as np
import pytest

from mdb.smm.controllers import ArmController, KinematicGains
from mdb.smm.inverse import ExactInverse
from mdb.smm.model import find_arms, load_model
from mdb.smm.pid import Pid, PidGains


@pytest.fixture(scope="module")
def humanoid():
    import mujoco

    model = load_model()
    return model, mujoco.MjData(model), find_arms(model)["r"]


def _at(model, data, arm, q):
    import mujoco

    data.qpos[arm.qpos] = q
    mujoco.mj_forward(model, data)
    return data.site_xpos[arm.site].copy()


def _step(humanoid, clamp: bool):
    """One control period from a posture with the abduction at its lower end (within the
    margin), asked for a wrist displacement that a further adduction would give."""
    model, data, arm = humanoid
    gains = KinematicGains(damping=1e-4, null=0.0, clamp=clamp)
    control = ArmController(arm, ExactInverse(model, arm), gains)
    q = arm.rest.copy()
    abd = arm.joints.index("r_shoulder_abd")
    q[arm.position] = [0.6, arm.lower[abd] + gains.margin, 0.3, 1.2]
    control.reset(q)
    x = _at(model, data, arm, q)
    # the displacement of a step that adducts further and moves every other joint too
    dq = np.zeros_like(q)
    dq[arm.position] = [0.002, -0.004, 0.003, 0.002]
    dx = _at(model, data, arm, q + dq) - x
    _at(model, data, arm, q)
    segment = control.update(q, x, x, x + dx, 0.01, data)
    return arm, abd, segment.q1, q, dx, _at(model, data, arm, segment.q1) - x


def test_a_joint_at_its_limit_leaves_the_wrist_step_to_the_others(humanoid):
    arm, abd, q1, q0, dx, moved = _step(humanoid, clamp=True)
    assert q1[abd] == pytest.approx(q0[abd])  # held at its limit, not pushed past it
    # the other three position joints make the whole displacement (to first order)
    assert np.linalg.norm(moved - dx) < 0.02 * np.linalg.norm(dx)
    assert np.all(q1 >= arm.lower) and np.all(q1 <= arm.upper)


def test_clipping_alone_loses_the_clipped_joints_share(humanoid):
    _, abd, q1, q0, dx, moved = _step(humanoid, clamp=False)
    assert q1[abd] == pytest.approx(q0[abd])
    assert np.linalg.norm(moved - dx) > 0.2 * np.linalg.norm(dx)


def test_the_pid_clips_each_direction_to_its_own_limit():
    gains = PidGains.default(["r_shoulder_abd"])
    pid = Pid(gains, np.array([55.0]), 0.002, lower=np.array([-110.0]))
    zero = np.zeros(1)
    up = pid.step(np.array([5.0]), zero, zero, zero, zero, zero).copy()
    down = pid.step(np.array([-5.0]), zero, zero, zero, zero, zero).copy()
    assert up[0] == 55.0 and down[0] == -110.0
    symmetric = Pid(gains, np.array([55.0]), 0.002)
    assert symmetric.step(np.array([-5.0]), zero, zero, zero, zero, zero)[0] == -55.0


def test_the_shoulder_is_stronger_in_adduction_extension_and_internal_rotation():
    """The humanoid's torque limits follow the strength ratios of normal shoulders
    (docs/smm.md, "Model"): adduction twice abduction, extension 5:4 over flexion, internal
    rotation 3:2 over external rotation."""
    for arm in find_arms(load_model()).values():
        limits = {j.split("_", 1)[1]: (-lo, hi) for j, lo, hi in zip(
            arm.joints, arm.torque_lower, arm.torque, strict=True
        )}  # fmt: skip
        assert limits["shoulder_abd"][0] == 2 * limits["shoulder_abd"][1]
        assert limits["shoulder_flex"][0] == 1.25 * limits["shoulder_flex"][1]
        assert limits["shoulder_rot"][1] == 1.5 * limits["shoulder_rot"][0]
        assert limits["elbow"][0] == limits["elbow"][1]
