"""The sensory-motor model: captured wrist paths drive a simulated 7-DOF humanoid arm.

Target sequences are retargeted into the arm's space and interpolated in time; a kinematic
inverse learned by motor babbling (nearest neighbours, local linear fits, incremental update)
or the exact Jacobian (damped least squares) turns the desired wrist displacement into a joint
reference, and a PID per joint turns that into motor torques (MuJoCo). See docs/smm.md.
MuJoCo is imported only when a model is loaded.
"""

from __future__ import annotations

from mdb.smm.controllers import CONTROLLERS, KinematicGains
from mdb.smm.errors import SmmError
from mdb.smm.path import PROFILES, desired_path
from mdb.smm.player import (
    PLAYER_VERSION,
    ArmResult,
    ArmTrack,
    PlayResult,
    clip_tracks,
    play,
    play_clip,
    play_tracks,
)

__all__ = [
    "CONTROLLERS",
    "PLAYER_VERSION",
    "PROFILES",
    "ArmResult",
    "ArmTrack",
    "KinematicGains",
    "PlayResult",
    "SmmError",
    "clip_tracks",
    "desired_path",
    "play",
    "play_clip",
    "play_tracks",
]
