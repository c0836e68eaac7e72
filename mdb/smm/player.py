"""Playback: a captured wrist path, retargeted, drives the dynamical arm; errors and speed.

The loop, per control period ``h`` (``control_rate`` Hz; several 2 ms physics steps):
sense the posture and the wrist (and the hand), let each arm's
:class:`~mdb.smm.controllers.ArmController` give the joint reference over the period (a
cubic Hermite segment), then at every physics step let the PID turn the reference into
torques, plus by default the model's inverse dynamics of the reference,
``M(q) qdd_ref + qfrc_bias + damping qd_ref`` (feed-forward: the PID only corrects). The arm
starts from rest at the first target. The other arm, if the model has one, holds its rest
posture. Each arm is steered along the desired path's nearest points it can reach
(:mod:`mdb.smm.reach`); what lies beyond is reported (:attr:`ArmResult.unreachable`)."""

from __future__ import annotations

import math
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mdb.errors import InvalidInputError
from mdb.smm.controllers import CONTROLLERS, ArmController, HandSense, KinematicGains, Learning
from mdb.smm.errors import SmmError
from mdb.smm.inverse import KnnInverse, damped_pinv, solve_posture
from mdb.smm.model import Arm, find_arms, humanoid_xml, load_model, model_hash
from mdb.smm.path import PROFILES, desired_path
from mdb.smm.pid import Pid, PidGains
from mdb.smm.reach import Reach, arm_reach
from mdb.smm.retarget import Retargeting, centred, from_shoulder
from mdb.store import has_clip, wrist_side

if TYPE_CHECKING:
    import mujoco

    from mdb.store import Store


#: changes whenever the same track and options play or render differently (a key for caches
#: of renders): 2026-12-21, the damping at the capture's size and the shared camera
PLAYER_VERSION = "2026-12-21.1"


@dataclass(frozen=True, eq=False)
class ArmTrack:
    """What one arm plays.

    Attributes:
        side: ``"r"`` or ``"l"``.
        times: ``(n,)`` seconds, increasing.
        samples: ``(n, 3)`` the captured wrist, metres.
        target_frames: ``(K,)`` indices into ``samples``, increasing, first 0 and last n - 1
            (None: every sample is a target).
        shoulder: ``(n, 3)`` the same side's shoulder marker, metres, or None.
        name: the clip's name, if any.
        hand: ``(n, 3)`` a hand marker (a finger) of the same side, metres, or None: the
            direction wrist to hand is then the forearm and wrist joints' task.
        elbow: ``(n, 3)`` the captured elbow, metres (NaN where missing), or None: drawn in
            the video beside the arm, never played.
    """

    side: str
    times: NDArray[np.float64]
    samples: NDArray[np.float64]
    target_frames: NDArray[np.int64] | None = None
    shoulder: NDArray[np.float64] | None = None
    name: str | None = None
    hand: NDArray[np.float64] | None = None
    elbow: NDArray[np.float64] | None = None


@dataclass(frozen=True, eq=False)
class ArmResult:
    """One arm's playback, in the model frame (metres) at the capture's sample times.

    Attributes:
        side, name: as the :class:`ArmTrack`.
        times: ``(n,)`` seconds.
        capture: ``(n, 3)`` the retargeted capture.
        desired: ``(n, 3)`` the retargeted targets' reconstruction (the desired path).
        simulated: ``(n, 3)`` the simulated wrist.
        target_times: ``(K,)`` seconds.
        targets: ``(K, 3)`` the retargeted targets.
        retargeting: how the capture was mapped.
        hand_desired: ``(n, 3)`` unit vectors, the hand direction of the targets'
            reconstruction (wrist to hand), or None when the track has no hand marker.
        hand_simulated: ``(n, 3)`` unit vectors, the model's wrist-to-hand direction, or None.
        reachable: ``(n, 3)`` the desired path's nearest points the arm can reach (its
            :class:`~mdb.smm.reach.Reach` shell), what the arm was steered along; None: the
            desired path itself.
        capture_elbow: ``(n, 3)`` the retargeted captured elbow (NaN where missing), or None.
    """

    side: str
    name: str | None
    times: NDArray[np.float64]
    capture: NDArray[np.float64]
    desired: NDArray[np.float64]
    simulated: NDArray[np.float64]
    target_times: NDArray[np.float64]
    targets: NDArray[np.float64]
    retargeting: Retargeting
    hand_desired: NDArray[np.float64] | None = None
    hand_simulated: NDArray[np.float64] | None = None
    reachable: NDArray[np.float64] | None = None
    capture_elbow: NDArray[np.float64] | None = None

    @property
    def unreachable(self) -> NDArray[np.float64]:
        """``(n,)`` metres: how far each desired point lies beyond what the arm can reach (0
        where it is reachable). Where it is not, the error is at least this."""
        if self.reachable is None:
            return np.zeros(self.times.shape[0])
        return np.asarray(np.linalg.norm(self.desired - self.reachable, axis=1))

    @property
    def unreachable_fraction(self) -> float:
        """The fraction of the samples whose desired point is out of reach (by over 0.1 mm)."""
        return float(np.mean(self.unreachable > 1e-4))

    @property
    def unreachable_max(self) -> float:
        """The largest distance of the desired path beyond reach, metres."""
        return float(np.max(self.unreachable))

    @property
    def reach_error(self) -> NDArray[np.float64]:
        """``(n,)`` distance from the reachable path (:attr:`reachable`), metres: the tracking
        error with what is out of reach taken away."""
        target = self.desired if self.reachable is None else self.reachable
        return np.asarray(np.linalg.norm(self.simulated - target, axis=1))

    @property
    def hand_error(self) -> NDArray[np.float64] | None:
        """``(n,)`` angle between the simulated and the desired hand direction, radians, or
        None without a hand marker."""
        if self.hand_desired is None or self.hand_simulated is None:
            return None
        cos = np.sum(self.hand_desired * self.hand_simulated, axis=1)
        return np.asarray(np.arccos(np.clip(cos, -1.0, 1.0)), dtype=np.float64)

    @property
    def error(self) -> NDArray[np.float64]:
        """``(n,)`` distance from the desired path, metres."""
        return np.linalg.norm(self.simulated - self.desired, axis=1)

    @property
    def rms(self) -> float:
        """RMS distance from the targets' reconstruction, metres."""
        return float(np.sqrt(np.mean(self.error**2)))

    @property
    def max(self) -> float:
        """Largest distance from the targets' reconstruction, metres."""
        return float(np.max(self.error))

    @property
    def rms_capture(self) -> float:
        """RMS distance from the (retargeted) captured samples, metres."""
        return float(np.sqrt(np.mean(np.sum((self.simulated - self.capture) ** 2, axis=1))))


@dataclass(frozen=True, eq=False)
class PlayResult:
    """A playback.

    Attributes:
        arms: one result per played arm.
        controller: ``"knn"`` or ``"dls"``.
        duration: simulated seconds.
        wall: seconds the simulation loop took (no babbling, no rendering).
        cpu: CPU seconds this process spent in the loop (``time.process_time``): less
            sensitive than ``wall`` to other work on a shared machine.
        babbling: how the learned inverse was built (size, seed, cached), empty for dls.
        experience: samples each learned inverse added during playback.
        tick_times: ``(T,)`` seconds of the control ticks.
        qpos: ``(T, nq)`` the posture at every tick, radians.
        ctrl: ``(T, nu)`` the torques applied after every tick, N m.
        xml: the MJCF that was simulated.
    """

    arms: tuple[ArmResult, ...]
    controller: str
    duration: float
    wall: float
    babbling: dict[str, object] = field(default_factory=dict)
    experience: tuple[int, ...] = ()
    tick_times: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    qpos: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    ctrl: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    xml: str = ""
    cpu: float = 0.0

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.duration / self.wall if self.wall > 0 else math.inf

    @property
    def cpu_realtime_factor(self) -> float:
        """Simulated seconds per CPU second of the loop."""
        return self.duration / self.cpu if self.cpu > 0 else math.inf

    @property
    def rms(self) -> float:
        """RMS over all arms' samples, metres."""
        return float(np.sqrt(np.mean(np.concatenate([a.error**2 for a in self.arms]))))

    @property
    def max(self) -> float:
        """Largest error over all arms, metres."""
        return max(a.max for a in self.arms)

    @property
    def rms_capture(self) -> float:
        """RMS distance from the captured samples over all arms, metres."""
        sq = [np.sum((a.simulated - a.capture) ** 2, axis=1) for a in self.arms]
        return float(np.sqrt(np.mean(np.concatenate(sq))))

    @property
    def hand_error(self) -> NDArray[np.float64] | None:
        """The hand-direction angles of every arm with a hand marker, radians, or None."""
        errors = [e for e in (a.hand_error for a in self.arms) if e is not None]
        return np.concatenate(errors) if errors else None

    @property
    def retargeting(self) -> str:
        """The retargeting kind(s), e.g. ``"centred"``."""
        return "+".join(sorted({a.retargeting.kind for a in self.arms}))


def play(
    times: NDArray[np.float64],
    samples: NDArray[np.float64],
    *,
    target_frames: NDArray[np.int64] | None = None,
    side: str = "r",
    shoulder: NDArray[np.float64] | None = None,
    **options: object,
) -> PlayResult:
    """Play one wrist track on one arm (see :func:`play_tracks` for the options).

    Args:
        times: ``(n,)`` seconds.
        samples: ``(n, 3)`` metres, the captured wrist.
        target_frames: ``(K,)`` indices of the targets (None: all samples).
        side: ``"r"`` or ``"l"``.
        shoulder: ``(n, 3)`` metres, the same side's shoulder, for shoulder retargeting.
    """
    track = ArmTrack(side, times, samples, target_frames, shoulder)
    return play_tracks([track], **options)  # type: ignore[arg-type]


def play_tracks(
    tracks: Sequence[ArmTrack],
    *,
    controller: str = "knn",
    profile: str = "linear",
    feedforward: bool = False,
    inverse_dynamics: bool = True,
    babbling: int = 8000,
    seed: int = 0,
    neighbours: int = 32,
    experience: int = 8,
    control_rate: float = 100.0,
    up: str = "z",
    gains: KinematicGains | None = None,
    xml: str | None = None,
    cache_dir: Path | None = None,
    retargeting: Sequence[Retargeting] | None = None,
) -> PlayResult:
    """Simulate arms following their tracks.

    Args:
        tracks: one per arm (sides distinct).
        controller: ``"knn"`` (learned inverse) or ``"dls"`` (exact Jacobian).
        profile: the path between targets, ``"linear"`` or ``"minjerk"``.
        feedforward: the soft (human-like) PID gains; the torque feed-forward of
            ``inverse_dynamics`` carries the motion.
        inverse_dynamics: add the model's inverse dynamics of the joint reference to the PID
            output, ``M(q) qdd_ref + qfrc_bias + damping qd_ref`` (default). False: the PID
            alone, its integral preset to the start posture's gravity torque, or, with
            ``feedforward``, plus ``qfrc_bias`` only (the behaviour before 2026-12-12).
        babbling: babbling samples per arm (knn).
        seed: babbling seed (knn).
        neighbours: babbling neighbours per local fit (knn).
        experience: experience neighbours per fit, 0 for no incremental update (knn).
        control_rate: kinematic control rate, Hz (the PID runs at every physics step).
        up: the capture's vertical axis, ``"z"`` or ``"y"``.
        gains: the kinematic constants (default :class:`KinematicGains`).
        xml: the MJCF text (default: the packaged humanoid).
        cache_dir: the babbling cache folder.
        retargeting: one per track, in the order of ``tracks``: use these maps into the
            arms' space instead of fitting them to the tracks (to replay part of a motion
            exactly where the whole was played). The path may then leave what the arm
            reaches: the arm tracks the nearest reachable point (the shell of
            :func:`mdb.smm.reach.arm_reach`, which ``knn`` babbles over too) and each
            :class:`ArmResult` reports how much was out of reach (``unreachable``,
            ``unreachable_fraction``, ``unreachable_max``, ``reach_error``).

    Raises:
        InvalidInputError: a bad option or track.
        SmmError: the model lacks an arm a track needs, or a hand site a hand track needs.
    """
    _check_options(controller, profile, control_rate)
    xml = humanoid_xml() if xml is None else xml
    model = load_model(xml)
    arms_by_side = find_arms(model)
    arms, tracks = _check_tracks(tracks, arms_by_side)
    if retargeting is not None and len(retargeting) != len(tracks):
        raise InvalidInputError(
            f"give one retargeting per track: {len(retargeting)} for {len(tracks)} tracks"
        )
    targeting = _retarget(tracks, arms, up) if retargeting is None else list(retargeting)
    learning = Learning(
        size=babbling,
        seed=seed,
        neighbours=neighbours,
        experience=experience,
        cache_dir=cache_dir,
        xml_hash=model_hash(xml),
    )
    kin = KinematicGains() if gains is None else gains
    built = [CONTROLLERS[controller](model, arm, learning) for arm in arms]
    controllers = [
        ArmController(arm, inverse, kin.at_scale(rt.scale))
        for arm, (inverse, _), rt in zip(arms, built, targeting, strict=True)
    ]
    plan = _plan(model, arms, tracks, targeting, controllers, control_rate, profile)
    logs = _simulate(model, plan, list(arms_by_side.values()), feedforward, inverse_dynamics)
    return PlayResult(
        arms=tuple(_arm_results(plan, logs, profile)),
        controller=controller,
        duration=plan.n_ticks * plan.h,
        wall=logs.wall,
        babbling=_babbling_note([note for _, note in built]),
        experience=tuple(
            c.inverse.n_experience if isinstance(c.inverse, KnnInverse) else 0 for c in controllers
        ),
        tick_times=plan.ticks[: plan.n_ticks + 1],
        qpos=logs.qpos,
        ctrl=logs.ctrl,
        xml=xml,
        cpu=logs.cpu,
    )


def _check_options(controller: str, profile: str, control_rate: float) -> None:
    if controller not in CONTROLLERS:
        raise InvalidInputError(
            f"controller must be one of {', '.join(sorted(CONTROLLERS))}, not {controller!r}"
        )
    if profile not in PROFILES:
        raise InvalidInputError(f"profile must be one of {', '.join(PROFILES)}, not {profile!r}")
    if not control_rate > 0:
        raise InvalidInputError(f"control_rate must be > 0 Hz, not {control_rate!r}")


def _babbling_note(notes: list[dict[str, object]]) -> dict[str, object]:
    """How the learned inverses were built, over all arms (empty for dls): their size and
    seed (the same for every arm), and whether every arm's babbling came from the cache."""
    if not notes or not notes[0]:
        return {}
    return {**notes[0], "cached": all(bool(n.get("cached")) for n in notes)}


@dataclass(frozen=True, eq=False)
class _Plan:
    """What the loop plays, made before it starts.

    Attributes:
        arms, tracks, targeting, controllers, reaches: one per played arm.
        h, steps: the control period (s) and the physics steps in it.
        t0, t1: the span all tracks cover, s.
        ticks: ``(n_ticks + 3,)`` control tick times, s (two of look-ahead).
        wanted: per arm, ``(n_ticks + 3, 3)`` the reachable desired path at the ticks, m.
        hand_wanted: per arm, the desired hand directions at the ticks, or None.
        target_sets: per arm, the target times ``(K,)``, the retargeted targets ``(K, 3)`` and
            the retargeted capture ``(n, 3)``.
    """

    arms: list[Arm]
    tracks: list[ArmTrack]
    targeting: list[Retargeting]
    controllers: list[ArmController]
    reaches: list[Reach]
    h: float
    steps: int
    t0: float
    t1: float
    n_ticks: int
    ticks: NDArray[np.float64]
    wanted: list[NDArray[np.float64]]
    hand_wanted: list[NDArray[np.float64] | None]
    target_sets: list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]]


def _plan(
    model: mujoco.MjModel,
    arms: list[Arm],
    tracks: list[ArmTrack],
    targeting: list[Retargeting],
    controllers: list[ArmController],
    control_rate: float,
    profile: str,
) -> _Plan:
    """The control clock and each arm's desired path at every tick, steered along what the
    arm can reach."""
    dt = float(model.opt.timestep)
    steps = max(1, round(1.0 / (control_rate * dt)))
    h = steps * dt
    t0 = max(float(tr.times[0]) for tr in tracks)
    t1 = min(float(tr.times[-1]) for tr in tracks)
    n_ticks = max(1, math.ceil((t1 - t0) / h - 1e-9))
    ticks: NDArray[np.float64] = t0 + h * np.arange(n_ticks + 3, dtype=np.float64)
    # what each arm can reach: the shell about its shoulder (the learned inverse babbled over
    # the whole joint ranges, so its region is the same)
    reaches = [arm_reach(model, arm) for arm in arms]
    wanted, target_sets = [], []
    hand_wanted: list[NDArray[np.float64] | None] = []
    for tr, rt, reach in zip(tracks, targeting, reaches, strict=True):
        frames = _frames(tr)
        tt = tr.times[frames]
        tx, capture = (
            rt.apply(_relative(tr, tr.samples)[frames]),
            rt.apply(_relative(tr, tr.samples)),
        )
        target_sets.append((tt, tx, capture))
        path = desired_path(tt, tx, ticks, profile=profile)
        if tr.hand is None:
            hand_wanted.append(None)
        else:
            hx = rt.apply(_relative(tr, tr.hand)[frames])
            hand_wanted.append(_unit(desired_path(tt, hx, ticks, profile=profile) - path))
        wanted.append(reach.project(path))  # the arm is steered along what it can reach
    return _Plan(
        arms,
        tracks,
        targeting,
        controllers,
        reaches,
        h,
        steps,
        t0,
        t1,
        n_ticks,
        ticks,
        wanted,
        hand_wanted,
        target_sets,
    )


@dataclass(frozen=True, eq=False)
class _Logs:
    """What the loop recorded: per played arm the wrist and hand sites at every tick
    ``(arms, n_ticks + 1, 3)`` m; the posture ``(n_ticks + 1, nq)`` and torques
    ``(n_ticks + 1, nu)``; the loop's wall and CPU seconds."""

    wrist: NDArray[np.float64]
    hand: NDArray[np.float64]
    qpos: NDArray[np.float64]
    ctrl: NDArray[np.float64]
    wall: float
    cpu: float


def _start(model: mujoco.MjModel, data: mujoco.MjData, plan: _Plan, all_arms: list[Arm]) -> None:
    """Every arm at rest, then each played arm in the posture of its first desired point
    (its hand pointing the first desired way)."""
    import mujoco

    for arm in all_arms:
        data.qpos[arm.qpos] = arm.rest
    for arm, ctl, path, hw in zip(
        plan.arms, plan.controllers, plan.wanted, plan.hand_wanted, strict=True
    ):
        q0 = solve_posture(model, arm, path[0])
        if hw is not None:
            q0 = _point_hand(model, arm, q0, hw[0])
        data.qpos[arm.qpos] = q0
        ctl.reset(q0)
    mujoco.mj_forward(model, data)


def _simulate(  # noqa: PLR0915 - the hot loop binds its state to locals
    model: mujoco.MjModel,
    plan: _Plan,
    all_arms: list[Arm],
    feedforward: bool,
    inverse_dynamics: bool,
) -> _Logs:
    """The control loop (see the module docstring), from the start posture to the last tick."""
    import mujoco

    data = mujoco.MjData(model)
    _start(model, data, plan, all_arms)
    steps, h, n_ticks = plan.steps, plan.h, plan.n_ticks
    arms, controllers, wanted, hand_wanted = (
        plan.arms,
        plan.controllers,
        plan.wanted,
        plan.hand_wanted,
    )
    dt = float(model.opt.timestep)
    qadr = np.concatenate([a.qpos for a in all_arms])
    dadr = np.concatenate([a.dofs for a in all_arms])
    act = np.concatenate([a.actuators for a in all_arms])
    joints = [j for a in all_arms for j in a.joints]
    pid = Pid(
        PidGains.default(joints, feedforward=feedforward),
        np.concatenate([a.torque for a in all_arms]),
        dt,
        lower=np.concatenate([a.torque_lower for a in all_arms]),
    )
    if not feedforward and not inverse_dynamics:
        pid.reset(data.qfrc_bias[dadr].copy())
    slices, start = [], 0
    for arm in all_arms:
        slices.append(slice(start, start + len(arm.joints)))
        start += len(arm.joints)
    played = {a.side: i for i, a in enumerate(arms)}
    # the reference over a period: cubic Hermite coefficients (p0, m0, c, d) of s in [0, 1)
    p0 = data.qpos[qadr].copy()
    coef = np.zeros((4, p0.size))
    coef[0] = p0
    s = np.arange(steps, dtype=np.float64) / steps
    basis_q = np.column_stack([np.ones(steps), s, s * s, s * s * s])
    basis_v = np.column_stack([np.zeros(steps), np.ones(steps), 2 * s, 3 * s * s]) / h
    damping = np.asarray(model.dof_damping[dadr], dtype=np.float64)
    acc_full = np.zeros(model.nv)
    m_acc0, m_acc1 = np.zeros(model.nv), np.zeros(model.nv)
    wrist_log = np.zeros((len(arms), n_ticks + 1, 3))
    hand_log = np.zeros((len(arms), n_ticks + 1, 3))
    qpos_log = np.zeros((n_ticks + 1, model.nq))
    ctrl_log = np.zeros((n_ticks + 1, model.nu))
    jac_r = np.zeros((3, model.nv))
    # contiguous addresses (the humanoid's) index as views: no copies in the inner loop
    iq, idof, iact = (_as_slice(a) for a in (qadr, dadr, act))

    # MjData's arrays, bound once (views: mj_step writes into them)
    qpos, qvel, ctrl, bias = data.qpos, data.qvel, data.ctrl, data.qfrc_bias
    with_bias = inverse_dynamics or feedforward  # qfrc_bias fed forward
    zero = np.zeros(len(joints))
    ffs = np.zeros((steps, len(joints)))
    integral = pid.integral.copy()
    pid.step(zero, zero, zero, zero, zero, zero)  # compile (or load) it before the clock
    pid.reset(integral)
    began, began_cpu = time.perf_counter(), time.process_time()
    for k in range(n_ticks + 1):
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        q = data.qpos[iq]
        qpos_log[k] = data.qpos
        for side_index, arm in enumerate(all_arms):
            i = played.get(arm.side)
            if i is None:
                continue
            x = data.site_xpos[arm.site].copy()
            wrist_log[i, k] = x
            if arm.hand >= 0:
                hand_log[i, k] = data.site_xpos[arm.hand]
            sl = slices[side_index]
            path = wanted[i]
            sense, hw = None, hand_wanted[i]
            if hw is not None:
                sense = _hand_sense(model, data, arm, hw, k, jac_r)
            seg = controllers[i].update(
                q[sl], x, path[k], path[k + 1], h, data, x_after=path[k + 2], hand=sense
            )
            m0, m1 = seg.v0 * h, seg.v1 * h
            coef[0, sl] = seg.q0
            coef[1, sl] = m0
            coef[2, sl] = 3.0 * (seg.q1 - seg.q0) - 2.0 * m0 - m1
            coef[3, sl] = 2.0 * (seg.q0 - seg.q1) + m0 + m1
        if k == n_ticks:
            break
        refs = basis_q @ coef
        vels = basis_v @ coef
        if inverse_dynamics:
            # qdd_ref(s) = (2 c + 6 d s) / h^2: M qdd_ref is linear in s too
            acc_full[dadr] = 2.0 * coef[2] / (h * h)
            mujoco.mj_mulM(model, data, m_acc0, acc_full)
            acc_full[dadr] = 6.0 * coef[3] / (h * h)
            mujoco.mj_mulM(model, data, m_acc1, acc_full)
            ffs = m_acc0[dadr] + s[:, None] * m_acc1[dadr] + damping * vels
        for j in range(steps):
            gravity = bias[idof] if with_bias else zero
            ctrl[iact] = pid.step(refs[j], vels[j], qpos[iq], qvel[idof], ffs[j], gravity)
            mujoco.mj_step(model, data)
        ctrl_log[k] = data.ctrl
    wall = time.perf_counter() - began
    cpu = time.process_time() - began_cpu
    return _Logs(wrist_log, hand_log, qpos_log, ctrl_log, wall, cpu)


def _arm_results(plan: _Plan, logs: _Logs, profile: str) -> list[ArmResult]:
    """Each arm's playback at the capture's sample times inside the played span."""
    ticks = plan.ticks[: plan.n_ticks + 1]
    results = []
    for i, (tr, rt) in enumerate(zip(plan.tracks, plan.targeting, strict=True)):
        inside = (tr.times >= plan.t0) & (tr.times <= plan.t1)
        t = tr.times[inside]
        sim = _resample(t, ticks, logs.wrist[i])
        tt, tx, capture = plan.target_sets[i]
        desired = desired_path(tt, tx, t, profile=profile)
        hand_dir = hand_sim = None
        if tr.hand is not None:
            hx = rt.apply(_relative(tr, tr.hand)[_frames(tr)])
            hand_dir = _unit(desired_path(tt, hx, t, profile=profile) - desired)
            hand_sim = _unit(_resample(t, ticks, logs.hand[i] - logs.wrist[i]))
        results.append(
            ArmResult(
                side=tr.side,
                name=tr.name,
                times=t,
                capture=capture[inside],
                desired=desired,
                simulated=sim,
                target_times=tt,
                targets=tx,
                retargeting=rt,
                hand_desired=hand_dir,
                hand_simulated=hand_sim,
                reachable=plan.reaches[i].project(desired),
                capture_elbow=None
                if tr.elbow is None
                else rt.apply(_relative(tr, tr.elbow))[inside],
            )
        )
    return results


def _relative(track: ArmTrack, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points ``(n, 3)`` as retargeting takes them: shoulder-relative when it is shoulder's."""
    return points if track.shoulder is None else points - track.shoulder


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rows of ``v`` ``(n, 3)`` scaled to unit length (zero rows stay zero)."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.asarray(np.where(norm > 0, v / np.where(norm > 0, norm, 1.0), 0.0))


def _resample(
    t: NDArray[np.float64], ticks: NDArray[np.float64], values: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``(T, 3)`` values at the ticks, linearly interpolated at times ``t``: ``(n, 3)``."""
    return np.column_stack([np.interp(t, ticks, values[:, c]) for c in range(3)])


def _point_hand(
    model: mujoco.MjModel, arm: Arm, q: NDArray[np.float64], u: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Posture ``q`` ``(d,)`` with its forearm and wrist joints turned (damped least squares,
    within the limits) so that the hand points along the unit vector ``u`` ``(3,)``."""
    import mujoco

    data = mujoco.MjData(model)
    q = q.copy()
    dist = np.setdiff1d(np.arange(len(arm.joints)), arm.position)
    jac_r = np.zeros((3, model.nv))
    for _ in range(100):
        data.qpos[arm.qpos] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        sense = _hand_sense(model, data, arm, np.repeat(u[None], 3, axis=0), 0, jac_r)
        err = u - sense.sensed
        if np.linalg.norm(err) < 1e-6:
            break
        step = damped_pinv(sense.jac[:, dist], 0.05) @ err
        q[dist] = np.clip(q[dist] + step, arm.lower[dist], arm.upper[dist])
    return q


def _hand_sense(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    arm: Arm,
    wanted: NDArray[np.float64],
    k: int,
    jac_r: NDArray[np.float64],
) -> HandSense:
    """The hand-direction task's inputs at tick ``k``: the sensed direction ``u`` and its
    Jacobian over the arm's joints, ``d u / d q = J_rot x u`` (the hand's rotational Jacobian
    crossed with the direction, which turns with the hand)."""
    import mujoco

    rel = data.site_xpos[arm.hand] - data.site_xpos[arm.site]
    u = rel / float(np.linalg.norm(rel))
    mujoco.mj_jacSite(model, data, None, jac_r, arm.hand)
    # w x u = -[u]x w, column by column
    skew = np.array([[0.0, u[2], -u[1]], [-u[2], 0.0, u[0]], [u[1], -u[0], 0.0]])
    jac = skew @ jac_r[:, arm.dofs]
    return HandSense(u, wanted[k], wanted[k + 1], wanted[k + 2], jac)


def _as_slice(index: NDArray[np.int64]) -> NDArray[np.int64] | slice:
    if index.size and np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        return slice(int(index[0]), int(index[0]) + index.size)
    return index


def _frames(track: ArmTrack) -> NDArray[np.int64]:
    n = track.samples.shape[0]
    return np.arange(n) if track.target_frames is None else np.asarray(track.target_frames)


def _check_tracks(
    tracks: Sequence[ArmTrack], arms: dict[str, Arm]
) -> tuple[list[Arm], list[ArmTrack]]:
    if not tracks:
        raise InvalidInputError("nothing to play: no track")
    sides = [t.side for t in tracks]
    if len(set(sides)) != len(sides):
        raise InvalidInputError(f"one track per arm, not {sides}")
    for t in tracks:
        if t.side not in arms:
            raise InvalidInputError(
                f"the model has no arm {t.side!r}; arms: {', '.join(sorted(arms))}"
            )
        n = t.times.shape[0]
        if t.samples.shape != (n, 3) or n < 2:
            raise InvalidInputError(
                f"a track needs (n, 3) samples with n >= 2 matching its {n} times, "
                f"not {t.samples.shape}"
            )
        if not np.all(np.isfinite(t.samples)) or not np.all(np.diff(t.times) > 0):
            raise InvalidInputError("a track needs finite samples and increasing times")
        for what, extra in (("shoulder", t.shoulder), ("hand", t.hand)):
            if extra is not None and (extra.shape != (n, 3) or not np.all(np.isfinite(extra))):
                raise InvalidInputError(
                    f"a track's {what} marker needs finite (n, 3) samples matching its {n} "
                    f"times, not {extra.shape}"
                )
        if t.hand is not None:
            if arms[t.side].hand < 0:
                raise SmmError(
                    f"the track has a hand marker but the model has no site {t.side}_hand"
                )
            if np.any(np.linalg.norm(t.hand - t.samples, axis=1) == 0.0):
                raise InvalidInputError("the hand marker coincides with the wrist")
        f = _frames(t)
        if f.size < 2 or f[0] != 0 or f[-1] != n - 1 or np.any(np.diff(f) <= 0):
            raise InvalidInputError(
                "target frames must increase from 0 to the last sample, "
                f"got {f.size} frames from {f[0] if f.size else None}"
            )
    return [arms[t.side] for t in tracks], list(tracks)


def _retarget(tracks: Sequence[ArmTrack], arms: Sequence[Arm], up: str) -> list[Retargeting]:
    out: list[Retargeting | None] = [None] * len(tracks)
    free = [i for i, t in enumerate(tracks) if t.shoulder is None]
    for i, t in enumerate(tracks):
        if t.shoulder is not None:
            out[i] = from_shoulder(t.samples, t.shoulder, arms[i], up=up)
    if free:
        for i, rt in zip(
            free,
            centred([tracks[i].samples for i in free], [arms[i] for i in free], up=up),
            strict=True,
        ):
            out[i] = rt
    return [rt for rt in out if rt is not None]


#: a stacked point after the wrist that is a hand marker (a finger, the hand, a knuckle)
HAND_LABEL = re.compile(r"fin|hnd|hand|mcp|knuckle|index", re.IGNORECASE)
#: a stacked point after the wrist that is a shoulder marker
SHOULDER_LABEL = re.compile(r"sho|shoulder|acromion", re.IGNORECASE)


def _bare(label: str) -> str:
    return label.rsplit(":", 1)[-1]


#: A stored hand point nearer the wrist than this (median, m) is the wrist itself (a BVH
#: whose hand joint sits at the wrist): no hand direction to point.
HAND_MIN_METRES = 0.01


def clip_tracks(
    store: Store, name: str, *, both: bool = True, hand: bool = False
) -> list[ArmTrack]:
    """The tracks of clip ``name``: its wrist on the matching arm (``.L`` is the left), and
    with ``both`` the other wrist of the same capture (``X.R`` with ``X.L``) when stored.

    A clip in the body frame (the wrist relative to its shoulder in the torso's axes, the
    default of ``mdb ingest``) is played relative to the arm's shoulder: its ``shoulder`` is the
    origin, so :func:`play_tracks` retargets it at the arm-length ratio. Otherwise the clip's
    first point is the wrist; further stacked points (``mdb ingest --marker RWRA+RWRB
    --marker RFIN``) are recognised by label: a hand marker (a finger, ``FIN``, ``HND``,
    ``Hand``, ...) becomes the track's ``hand``, a shoulder marker (``SHO``, ``Shoulder``) its
    ``shoulder`` (shoulder retargeting).

    With ``hand``, a body-frame clip's stored hand point (``Store.track_points``, kept by
    ingest in the track's frame) becomes the track's ``hand``: the forearm and wrist joints then
    point the hand as the capture's does. Off by default: it costs the wrist some precision
    (the tennis serve 36 -> 40 mm at the capture's size, docs/smm.md).

    Raises:
        UnknownClipError: no clip ``name``.
        InvalidInputError: the clip does not hold 3-D points, or holds a point that is neither
            a hand nor a shoulder marker after its wrist; with ``hand``, the clip keeps no
            hand point apart from its wrist.
    """
    names = [name]
    _, partner = wrist_side(name)
    if both and partner is not None and has_clip(store, partner):
        names.append(partner)
    tracks = []
    for n in names:
        data = store.clip_data(n)
        points = data.clip.points
        if data.samples.shape[1] != 3 * max(1, len(points)) or data.samples.shape[1] < 3:
            raise InvalidInputError(
                f"clip {n!r} has {data.samples.shape[1]} columns: playback needs 3-D points"
            )
        extra: dict[str, NDArray[np.float64]] = {}
        for j, label in enumerate(points[1:], start=1):
            bare = _bare(label)
            kind = (
                "hand"
                if HAND_LABEL.search(bare)
                else "shoulder"
                if SHOULDER_LABEL.search(bare)
                else None
            )
            if kind is None or kind in extra:
                raise InvalidInputError(
                    f"clip {n!r}: its point {label!r} after the wrist is not a hand or "
                    "shoulder marker (or a second one): playback needs the wrist, optionally "
                    "with one hand and one shoulder marker"
                )
            extra[kind] = data.samples[:, 3 * j : 3 * j + 3]
        side = wrist_side(n)[0].lower()
        elbow = None
        kept = store.track_points(n) if data.clip.frame == "body" or hand else {}
        if data.clip.frame == "body":  # shoulder-relative already: the origin is the shoulder
            extra.setdefault("shoulder", np.zeros((data.samples.shape[0], 3)))
            elbow = kept.get("elbow")
        if hand and "hand" not in extra:
            extra["hand"] = _kept_hand(n, data.clip.frame, data.samples[:, :3], kept.get("hand"))
        tracks.append(
            ArmTrack(
                side,
                data.times,
                data.samples[:, :3],
                data.target_frames,
                shoulder=extra.get("shoulder"),
                name=n,
                hand=extra.get("hand"),
                elbow=elbow,
            )
        )
    return tracks


def _kept_hand(
    name: str, frame: str, wrist: NDArray[np.float64], kept: NDArray[np.float64] | None
) -> NDArray[np.float64]:
    """The stored hand point of a clip, gaps filled from the nearest frames; or a one-line
    error saying why there is none to point."""
    if frame != "body" or kept is None:
        raise InvalidInputError(
            f"clip {name!r} keeps no hand point (body-frame clips do, when the capture has a "
            "hand marker or joint); for a room-frame clip give one: mdb ingest --marker WRIST "
            "--marker FINGER"
        )
    ok = np.isfinite(kept).all(axis=1)
    if not ok.any() or np.median(np.linalg.norm(kept[ok] - wrist[ok], axis=1)) < HAND_MIN_METRES:
        raise InvalidInputError(
            f"clip {name!r}: its hand point is its wrist (no hand direction to point)"
        )
    frames = np.arange(len(kept))
    return np.column_stack([np.interp(frames, frames[ok], kept[ok, k]) for k in range(3)])


def play_clip(
    store: Store, name: str, *, both: bool = True, hand: bool = False, **options: object
) -> PlayResult:
    """Play a stored clip (both wrists of a capture with ``both``, pointing the hand with
    ``hand``: :func:`clip_tracks`); options of :func:`play_tracks`. The clip is taken with its
    stored vertical axis unless ``up`` is given (body-frame clips: z)."""
    tracks = clip_tracks(store, name, both=both, hand=hand)
    options.setdefault("up", store.clip(name).vertical)
    return play_tracks(tracks, **options)  # type: ignore[arg-type]
