"""The humanoid MJCF and the arms found in it by naming convention.

An arm with prefix ``r`` or ``l`` is every hinge joint named ``<side>_*`` (each driven by one
``<motor>`` on it), a site ``<side>_wrist`` (the tracked point) and a sphere site
``<side>_workspace`` (the ball retargeting fits a path into), and optionally a site
``<side>_hand`` (the hand's direction is wrist to it). The joints that move the wrist site are
the arm's *position joints* (shoulder and elbow); the others (forearm and wrist) point the
hand where a track carries a hand marker, and hold their neutral posture otherwise. Tests
build tiny models that follow the same convention.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from importlib import resources
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mdb.smm.errors import SmmError

if TYPE_CHECKING:
    import mujoco

SIDES = ("r", "l")


def gl_backend() -> None:
    """Choose offscreen OpenGL before MuJoCo is imported: EGL unless ``MUJOCO_GL`` is set."""
    os.environ.setdefault("MUJOCO_GL", "egl")


gl_backend()  # at import: MuJoCo is imported later, inside functions, and reads it then


def humanoid_xml() -> str:
    """The MJCF text of the packaged humanoid (``mdb/smm/humanoid.xml``)."""
    return resources.files("mdb.smm").joinpath("humanoid.xml").read_text(encoding="utf-8")


def model_hash(xml: str) -> str:
    """A hex digest of an MJCF text (keys the babbling cache)."""
    return hashlib.sha256(xml.encode("utf-8")).hexdigest()


def load_model(xml: str | None = None) -> mujoco.MjModel:
    """Compile an MJCF text (default: the packaged humanoid).

    Raises:
        SmmError: the XML does not compile; the message carries MuJoCo's.
    """
    gl_backend()
    import mujoco

    try:
        return mujoco.MjModel.from_xml_string(humanoid_xml() if xml is None else xml)
    except ValueError as exc:
        raise SmmError(f"the MJCF model does not compile: {exc}") from None


@dataclass(frozen=True, eq=False)
class Arm:
    """One arm of a compiled model.

    Attributes:
        side: ``"r"`` or ``"l"``.
        joints: the arm's joint names, in model order (d of them).
        qpos: ``(d,)`` int64, the joints' addresses in ``qpos``.
        dofs: ``(d,)`` int64, their addresses in ``qvel``.
        actuators: ``(d,)`` int64, the motor of each joint.
        position: ``(m,)`` int64, indices into ``joints`` of the joints that move the wrist.
        site: the wrist site's id.
        lower, upper: ``(d,)`` float64 joint limits, radians.
        torque: ``(d,)`` float64 torque limits in the positive direction (the motors'
            ctrlrange upper bound), N m.
        torque_lower: ``(d,)`` float64 torque limits in the negative direction (the
            ctrlrange lower bound, negative), N m.
        rest: ``(d,)`` float64 rest posture, radians (keyframe ``rest`` or ``qpos0``).
        centre: ``(3,)`` float64 workspace ball centre, metres (world frame).
        radius: workspace ball radius, metres.
        shoulder: ``(3,)`` float64 the first joint's anchor, metres (world frame).
        length: shoulder-to-wrist distance with every joint at zero (arm straight), metres.
        hand: the id of the site ``<side>_hand`` (the hand's direction is wrist to it), or -1
            when the model has none.
    """

    side: str
    joints: tuple[str, ...]
    qpos: NDArray[np.int64]
    dofs: NDArray[np.int64]
    actuators: NDArray[np.int64]
    position: NDArray[np.int64]
    site: int
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    torque: NDArray[np.float64]
    torque_lower: NDArray[np.float64]
    rest: NDArray[np.float64]
    centre: NDArray[np.float64]
    radius: float
    shoulder: NDArray[np.float64]
    length: float
    hand: int = -1


def find_arms(model: mujoco.MjModel) -> dict[str, Arm]:
    """The arms of ``model``, by side.

    Raises:
        SmmError: a model with no arm, or an arm joint without exactly one motor.
    """
    import mujoco

    arms: dict[str, Arm] = {}
    for side in SIDES:
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{side}_wrist")
        ws = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{side}_workspace")
        if site < 0 or ws < 0:
            continue
        arms[side] = _arm(model, side, site, ws)
    if not arms:
        raise SmmError("the model has no arm: it needs sites r_wrist and r_workspace (or l_)")
    return arms


def _arm(model: mujoco.MjModel, side: str, site: int, ws: int) -> Arm:
    import mujoco

    ids = [
        j
        for j in range(model.njnt)
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
        and model.joint(j).name.startswith(f"{side}_")
    ]
    names = tuple(model.joint(j).name for j in ids)
    actuators = []
    for j, name in zip(ids, names, strict=True):
        acts = [
            a
            for a in range(model.nu)
            if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_trnid[a, 0] == j
        ]
        if len(acts) != 1:
            raise SmmError(f"joint {name!r} needs exactly one <motor>, it has {len(acts)}")
        actuators.append(acts[0])
    qpos = np.array([model.jnt_qposadr[j] for j in ids], dtype=np.int64)
    dofs = np.array([model.jnt_dofadr[j] for j in ids], dtype=np.int64)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "rest")
    rest_all = model.key_qpos[key] if key >= 0 else model.qpos0
    lower = model.jnt_range[ids, 0].astype(np.float64)
    upper = model.jnt_range[ids, 1].astype(np.float64)
    rest = np.clip(np.asarray(rest_all, dtype=np.float64)[qpos], lower, upper)
    data = mujoco.MjData(model)
    jac = np.zeros((3, model.nv))
    moves = np.zeros(len(ids), dtype=bool)
    for fraction in (0.3, 0.65):  # two generic postures: no joint is singular in both
        data.qpos[qpos] = lower + fraction * (upper - lower)
        mujoco.mj_forward(model, data)
        mujoco.mj_jacSite(model, data, jac, None, site)
        moves |= np.linalg.norm(jac[:, dofs], axis=0) > 1e-9
    position = np.flatnonzero(moves).astype(np.int64)
    data.qpos[qpos] = 0.0
    mujoco.mj_forward(model, data)
    shoulder = np.array(data.xanchor[ids[0]], dtype=np.float64)
    length = float(np.linalg.norm(data.site_xpos[site] - shoulder))
    data.qpos[qpos] = rest
    mujoco.mj_forward(model, data)
    return Arm(
        side=side,
        joints=names,
        qpos=qpos,
        dofs=dofs,
        actuators=np.array(actuators, dtype=np.int64),
        position=position,
        site=site,
        lower=lower,
        upper=upper,
        torque=np.array(model.actuator_ctrlrange[actuators, 1], dtype=np.float64),
        torque_lower=np.array(model.actuator_ctrlrange[actuators, 0], dtype=np.float64),
        rest=rest,
        centre=np.array(data.site_xpos[ws], dtype=np.float64),
        radius=float(model.site_size[ws, 0]),
        shoulder=shoulder,
        length=length,
        hand=int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{side}_hand")),
    )
