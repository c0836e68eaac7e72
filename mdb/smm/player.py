"""Playback: a captured wrist path, retargeted, drives the dynamical arm; errors and speed.

The loop, per control period ``h`` (``control_rate`` Hz; several 2 ms physics steps):
sense the posture and the wrist, let each arm's :class:`~mdb.smm.controllers.ArmController`
move its joint reference, then at every physics step let the PID turn the reference
(advanced along its velocity) into torques. The arm starts from rest at the first target,
its integral preset to the gravity torque (a bumpless start) unless the feed-forward gives
it. The other arm, if the model has one, holds its rest posture.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mdb.errors import InvalidInputError
from mdb.smm.controllers import CONTROLLERS, ArmController, KinematicGains, Learning
from mdb.smm.inverse import KnnInverse, solve_posture
from mdb.smm.model import Arm, find_arms, humanoid_xml, load_model, model_hash
from mdb.smm.path import PROFILES, desired_path
from mdb.smm.pid import Pid, PidGains
from mdb.smm.retarget import Retargeting, centred, from_shoulder

if TYPE_CHECKING:
    from mdb.store import Store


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
    """

    side: str
    times: NDArray[np.float64]
    samples: NDArray[np.float64]
    target_frames: NDArray[np.int64] | None = None
    shoulder: NDArray[np.float64] | None = None
    name: str | None = None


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

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.duration / self.wall if self.wall > 0 else math.inf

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
    babbling: int = 8000,
    seed: int = 0,
    neighbours: int = 32,
    experience: int = 8,
    control_rate: float = 100.0,
    up: str = "z",
    gains: KinematicGains | None = None,
    xml: str | None = None,
    cache_dir: Path | None = None,
) -> PlayResult:
    """Simulate arms following their tracks.

    Args:
        tracks: one per arm (sides distinct).
        controller: ``"knn"`` (learned inverse) or ``"dls"`` (exact Jacobian).
        profile: the path between targets, ``"linear"`` or ``"minjerk"``.
        feedforward: add gravity and Coriolis torques (``qfrc_bias``), with softer gains.
        babbling: babbling samples per arm (knn).
        seed: babbling seed (knn).
        neighbours: babbling neighbours per local fit (knn).
        experience: experience neighbours per fit, 0 for no incremental update (knn).
        control_rate: kinematic control rate, Hz (the PID runs at every physics step).
        up: the capture's vertical axis, ``"z"`` or ``"y"``.
        gains: the kinematic constants (default :class:`KinematicGains`).
        xml: the MJCF text (default: the packaged humanoid).
        cache_dir: the babbling cache folder.
    """
    import mujoco

    if controller not in CONTROLLERS:
        raise InvalidInputError(
            f"controller must be one of {', '.join(sorted(CONTROLLERS))}, not {controller!r}"
        )
    if profile not in PROFILES:
        raise InvalidInputError(f"profile must be one of {', '.join(PROFILES)}, not {profile!r}")
    xml = humanoid_xml() if xml is None else xml
    model = load_model(xml)
    arms_by_side = find_arms(model)
    arms, tracks = _check_tracks(tracks, arms_by_side)
    targeting = _retarget(tracks, arms, up)
    dt = float(model.opt.timestep)
    steps = max(1, round(1.0 / (control_rate * dt)))
    h = steps * dt

    learning = Learning(
        size=babbling,
        seed=seed,
        neighbours=neighbours,
        experience=experience,
        cache_dir=cache_dir,
        xml_hash=model_hash(xml),
    )
    kin = KinematicGains() if gains is None else gains
    controllers, notes = [], {}
    for arm in arms:
        inverse, note = CONTROLLERS[controller](model, arm, learning)
        controllers.append(ArmController(arm, inverse, kin))
        notes = note

    # the desired paths at every tick, and the targets
    t0 = max(float(tr.times[0]) for tr in tracks)
    t1 = min(float(tr.times[-1]) for tr in tracks)
    n_ticks = max(1, math.ceil((t1 - t0) / h - 1e-9))
    ticks: NDArray[np.float64] = t0 + h * np.arange(n_ticks + 2, dtype=np.float64)
    wanted, target_sets = [], []
    for tr, rt in zip(tracks, targeting, strict=True):
        rel = tr.samples if tr.shoulder is None else tr.samples - tr.shoulder
        frames = _frames(tr)
        tt, tx = tr.times[frames], rt.apply(rel[frames])
        target_sets.append((tt, tx, rt.apply(rel)))
        wanted.append(desired_path(tt, tx, ticks, profile=profile))

    data = mujoco.MjData(model)
    all_arms = list(arms_by_side.values())
    for arm in all_arms:
        data.qpos[arm.qpos] = arm.rest
    for arm, ctl, path in zip(arms, controllers, wanted, strict=True):
        q0 = solve_posture(model, arm, path[0])
        data.qpos[arm.qpos] = q0
        ctl.reset(q0)
    mujoco.mj_forward(model, data)

    qadr = np.concatenate([a.qpos for a in all_arms])
    dadr = np.concatenate([a.dofs for a in all_arms])
    act = np.concatenate([a.actuators for a in all_arms])
    joints = [j for a in all_arms for j in a.joints]
    pid = Pid(
        PidGains.default(joints, feedforward=feedforward),
        np.concatenate([a.torque for a in all_arms]),
        dt,
    )
    if not feedforward:
        pid.reset(data.qfrc_bias[dadr].copy())
    slices, start = [], 0
    for arm in all_arms:
        slices.append(slice(start, start + len(arm.joints)))
        start += len(arm.joints)
    played = {a.side: i for i, a in enumerate(arms)}
    q_ref = data.qpos[qadr].copy()
    qd_ref = np.zeros_like(q_ref)
    wrist_log = np.zeros((len(arms), n_ticks + 1, 3))
    qpos_log = np.zeros((n_ticks + 1, model.nq))
    ctrl_log = np.zeros((n_ticks + 1, model.nu))
    offsets = dt * np.arange(steps)[:, None]
    # contiguous addresses (the humanoid's) index as views: no copies in the inner loop
    iq, idof, iact = (_as_slice(a) for a in (qadr, dadr, act))

    began = time.perf_counter()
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
            sl = slices[side_index]
            q_ref[sl], qd_ref[sl] = controllers[i].update(
                q[sl], x, wanted[i][k], wanted[i][k + 1], h, data
            )
        if k == n_ticks:
            break
        refs = q_ref + offsets * qd_ref
        for s in range(steps):
            ff = data.qfrc_bias[idof] if feedforward else None
            data.ctrl[iact] = pid(refs[s], qd_ref, data.qpos[iq], data.qvel[idof], ff)
            mujoco.mj_step(model, data)
        ctrl_log[k] = data.ctrl
    wall = time.perf_counter() - began

    results = []
    for i, (tr, rt) in enumerate(zip(tracks, targeting, strict=True)):
        inside = (tr.times >= t0) & (tr.times <= t1)
        t = tr.times[inside]
        sim = np.column_stack(
            [np.interp(t, ticks[: n_ticks + 1], wrist_log[i, :, c]) for c in range(3)]
        )
        tt, tx, capture = target_sets[i]
        results.append(
            ArmResult(
                side=tr.side,
                name=tr.name,
                times=t,
                capture=capture[inside],
                desired=desired_path(tt, tx, t, profile=profile),
                simulated=sim,
                target_times=tt,
                targets=tx,
                retargeting=rt,
            )
        )
    return PlayResult(
        arms=tuple(results),
        controller=controller,
        duration=n_ticks * h,
        wall=wall,
        babbling=notes,
        experience=tuple(
            c.inverse.n_experience if isinstance(c.inverse, KnnInverse) else 0 for c in controllers
        ),
        tick_times=ticks[: n_ticks + 1],
        qpos=qpos_log,
        ctrl=ctrl_log,
        xml=xml,
    )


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


def clip_tracks(store: Store, name: str, *, both: bool = True) -> list[ArmTrack]:
    """The tracks of clip ``name``: its wrist on the matching arm (``.L`` is the left), and
    with ``both`` the other wrist of the same capture (``X.R`` with ``X.L``) when stored.

    Raises:
        UnknownClipError: no clip ``name``.
        InvalidInputError: the clip does not hold 3-D points.
    """
    names = [name]
    stem, _, suffix = name.rpartition(".")
    if both and stem and suffix in ("R", "L"):
        partner = f"{stem}.{'L' if suffix == 'R' else 'R'}"
        if partner in store.names():
            names.append(partner)
    tracks = []
    for n in names:
        data = store.clip_data(n)
        if data.samples.shape[1] != 3:
            raise InvalidInputError(
                f"clip {n!r} has {data.samples.shape[1]} columns: playback needs one 3-D point"
            )
        side = "l" if n.endswith(".L") else "r"
        tracks.append(ArmTrack(side, data.times, data.samples, data.target_frames, name=n))
    return tracks


def play_clip(store: Store, name: str, *, both: bool = True, **options: object) -> PlayResult:
    """Play a stored clip (both wrists of a capture with ``both``); options of
    :func:`play_tracks`. A BVH clip is taken as y-up unless ``up`` is given."""
    tracks = clip_tracks(store, name, both=both)
    if "up" not in options and store.clip(name).format.lower() == "bvh":
        options["up"] = "y"
    return play_tracks(tracks, **options)  # type: ignore[arg-type]
