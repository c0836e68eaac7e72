"""Fixtures of the sensory-motor model tests: a tiny one-arm MJCF and a babbling cache."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

#: A right arm: shoulder 3 DOF, elbow 1 DOF, the wrist site, the workspace ball, motors.
TINY_ARM = """
<mujoco model="tiny_arm">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <default>
    <geom contype="0" conaffinity="0"/>
    <joint type="hinge" damping="0.5" armature="0.02"/>
  </default>
  <worldbody>
    <site name="r_workspace" type="sphere" pos="0.3 -0.19 1.22" size="0.15"/>
    <body name="upper" pos="0 -0.19 1.4">
      <joint name="r_shoulder_flex" axis="0 -1 0" range="-1.0 3.0"/>
      <joint name="r_shoulder_abd" axis="-1 0 0" range="-0.5 3.0"/>
      <joint name="r_shoulder_rot" axis="0 0 1" range="-1.5 1.2"/>
      <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.045" mass="2.0"/>
      <body name="fore" pos="0 0 -0.3">
        <joint name="r_elbow" axis="0 -1 0" range="0 2.5" damping="0.3" armature="0.01"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.27" size="0.035" mass="1.2"/>
        <site name="r_wrist" pos="0 0 -0.27"/>
        <geom type="sphere" pos="0 0 -0.31" size="0.04" mass="0.45"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="r_shoulder_flex" ctrlrange="-60 60"/>
    <motor joint="r_shoulder_abd" ctrlrange="-55 55"/>
    <motor joint="r_shoulder_rot" ctrlrange="-35 35"/>
    <motor joint="r_elbow" ctrlrange="-60 60"/>
  </actuator>
  <keyframe><key name="rest" qpos="0.5 0.2 0 1.3"/></keyframe>
</mujoco>
"""


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One babbling cache for the whole session."""
    return tmp_path_factory.mktemp("smm-cache")


def ellipse_track(n: int = 300) -> tuple[np.ndarray, np.ndarray]:
    """The human-speed ellipse (0.15 x 0.08 m, 1.5 s period) in a vertical plane, 100 Hz."""
    from mdb.datasets import ellipse

    t, p = ellipse(n, rate=100.0)
    return t, np.column_stack([np.zeros(n), p[:, 0], p[:, 1]])
