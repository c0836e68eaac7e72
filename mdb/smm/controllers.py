"""Kinematic controllers: from a desired wrist path to a joint reference, per arm.

Every control period ``h`` the controller asks its :class:`~mdb.smm.inverse.Inverse` for the
wrist Jacobian at the measured posture and moves the joint reference by

    dq = J+ (x_des(t + h) - x_des(t) + h k_task (x_des(t) - x))
         + h k_null (I - J+ J) (q_rest - q_ref)

(``J+`` the damped pseudo-inverse): the path's own displacement, a correction of the sensed
wrist error, and a slow pull of the redundant elbow swivel toward rest. A joint whose step
would pass its range is held at its limit and the step solved again over the others (joint
clamping, :meth:`ArmController._clamped`). The period's
reference is a cubic Hermite from the current reference to the new one, whose end velocity
is the mean of this step and the next one of the path (``J+ (x_des(t + 2h) - x_des(t + h))``):
its velocity is continuous, so its acceleration can be fed forward (:mod:`mdb.smm.player`).

The forearm and wrist joints hold their neutral (rest) posture, unless the track carries a
hand marker: then they point the hand (wrist-to-hand direction ``u``) along the desired
direction, a second task with the same form on those joints only,

    dq_d = J_u,d+ (u_des(t + h) - u_des(t) + h k_hand (u_des(t) - u) - J_u,p dq)

where ``J_u`` is the direction's Jacobian (the model's, ``mj_jacSite``), split into the
forearm/wrist columns ``d`` and the position joints' ``p`` (whose step ``dq`` turns the hand
too), plus a null-space pull to rest and a speed limit. The PID of :mod:`mdb.smm.pid` tracks
the reference. Controllers are registered by name in :data:`CONTROLLERS`: ``knn`` (learned)
and ``dls`` (exact Jacobian, damped least squares)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mdb.smm.babbling import cached_babble
from mdb.smm.inverse import ExactInverse, Inverse, KnnInverse, damped_pinv
from mdb.smm.model import Arm

if TYPE_CHECKING:
    import mujoco


@dataclass(frozen=True)
class KinematicGains:
    """The kinematic layer's constants.

    Attributes:
        task: gain of the sensed wrist error, 1/s.
        null: pull of the null space toward rest, 1/s (2: with 1 the elbow's swivel drifted
            on the CMU walks).
        damping: of the pseudo-inverse, metres at the capture's size (the arm's is
            ``damping * scale``, :meth:`at_scale`). 0.1 (it was 0.005): the walking arm
            swings near full extension, where the learned Jacobian's small singular value
            made joint steps that lost the path for 0.5-1 s (bursts of 40-120 mm); the cost
            is 1-3 mm more lag near full extension at real size; a path shrunk into the
            workspace ball (scale ~0.1) keeps ~0.01 m and its sub-millimetre precision
            (docs/smm.md, "Which limit binds").
        margin: the reference keeps this far inside the joint limits, radians.
        hand: gain of the sensed hand-direction error (the forearm and wrist joints' task), 1/s.
        hand_damping: of the hand-direction pseudo-inverse (dimensionless, a unit vector's
            change per radian).
        hand_speed: the forearm and wrist joints' reference speed limit, rad/s.
        clamp: joint clamping (:meth:`ArmController._clamped`): a joint whose step would pass
            its range is held at its limit and the others re-solve the wrist's step; False
            only clips the reference at the limits (the behaviour before 2026-12-22, kept to
            measure what clamping buys: docs/smm.md, "Which limit binds").
        correction_speed: the wrist-error correction's speed limit, m/s (the correction
            ``k_task (x_des - x)`` is scaled down to it, an error over 25 mm at the defaults):
            a large error, after a jump of the path or a push, is closed at about a fast human
            reach's speed instead of in one period (the loop assumes small errors; at 0.2 m it
            drove the arm at its torque limits and never recovered).
    """

    task: float = 80.0
    null: float = 2.0
    damping: float = 0.1
    margin: float = 0.02
    hand: float = 50.0
    hand_damping: float = 0.05
    hand_speed: float = 20.0
    correction_speed: float = 2.0
    clamp: bool = True

    def at_scale(self, scale: float) -> KinematicGains:
        """The gains for a path played at ``scale`` times the capture's size: ``damping`` is
        a length at the capture's size, so the arm's is ``damping * scale`` (a path shrunk
        into the workspace ball, far from full extension, keeps a small one and its
        precision; a real-size one the 0.1 m that keeps a swinging arm from bursting)."""
        return replace(self, damping=self.damping * float(scale))


@dataclass(frozen=True)
class Learning:
    """How the learned inverse is built.

    Attributes:
        size: babbling samples.
        seed: babbling seed.
        neighbours: babbling neighbours per local fit.
        experience: experience neighbours per fit; 0 turns the incremental update off.
        rebuild_every: new experience samples between rebuilds of its tree.
        cache_dir: the babbling cache (None: the default folder).
        xml_hash: the model's hash, the cache key.
        refit: reuse a local fit until the posture moves this far, radians.
    """

    size: int = 8000
    seed: int = 0
    neighbours: int = 32
    experience: int = 8
    rebuild_every: int = 50
    cache_dir: Path | None = None
    xml_hash: str = ""
    refit: float = 0.03


@dataclass(frozen=True, eq=False)
class Segment:
    """The joint reference over one control period: a cubic Hermite from ``(q0, v0)`` at the
    period's start to ``(q1, v1)`` at its end; all ``(d,)``, radians and rad/s."""

    q0: NDArray[np.float64]
    v0: NDArray[np.float64]
    q1: NDArray[np.float64]
    v1: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class HandSense:
    """What the hand-direction task needs at one control tick.

    Attributes:
        sensed: ``(3,)`` the hand's unit direction (wrist to hand site).
        now, next, after: ``(3,)`` the desired unit direction now, one and two periods ahead.
        jac: ``(3, d)`` the direction's Jacobian over the arm's joints, 1/radian.
    """

    sensed: NDArray[np.float64]
    now: NDArray[np.float64]
    next: NDArray[np.float64]
    after: NDArray[np.float64]
    jac: NDArray[np.float64]


class ArmController:
    """The kinematic layer of one arm.

    Args:
        arm: the arm.
        inverse: its Jacobian source.
        gains: the kinematic constants.
    """

    def __init__(self, arm: Arm, inverse: Inverse, gains: KinematicGains) -> None:
        self.arm = arm
        self.inverse = inverse
        self.gains = gains
        pos = arm.position
        dist = np.setdiff1d(np.arange(len(arm.joints)), pos)
        self._n_dist = dist.size
        self._pos, self._dist = _as_slice(pos), _as_slice(dist)  # views where contiguous
        self._lo = arm.lower + gains.margin
        self._hi = arm.upper - gains.margin
        self._rest = arm.rest
        self._eye = np.eye(pos.size)
        self._eye_d = np.eye(dist.size)
        self.q_ref = arm.rest.copy()
        self.v_ref = np.zeros_like(self.q_ref)
        self._last: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        self._fit: tuple[NDArray[np.float64], ...] | None = None

    def reset(self, q: NDArray[np.float64]) -> None:
        """Start from rest at posture ``q`` ``(d,)`` radians."""
        self.q_ref = q.copy()
        self.v_ref = np.zeros_like(self.q_ref)
        self._last = None

    def update(
        self,
        q: NDArray[np.float64],
        x: NDArray[np.float64],
        x_now: NDArray[np.float64],
        x_next: NDArray[np.float64],
        h: float,
        data: mujoco.MjData,
        x_after: NDArray[np.float64] | None = None,
        hand: HandSense | None = None,
    ) -> Segment:
        """One control period.

        Args:
            q: ``(d,)`` measured posture, radians.
            x: ``(3,)`` sensed wrist, metres.
            x_now, x_next, x_after: ``(3,)`` desired wrist now, one and two periods ahead,
                metres (``x_after`` None: the path stops at ``x_next``).
            h: the control period, seconds.
            data: the simulation state (for the exact inverse).
            hand: the hand-direction task's inputs, or None to hold the forearm and wrist
                joints at their neutral posture.

        Returns:
            The reference over the period: from the current reference to the new one, with
            the end velocity taken from the path one period further on (so the reference's
            velocity is continuous and its acceleration can be fed forward).
        """
        g = self.gains
        pos = self._pos
        qp = q[pos]
        if self._last is not None:
            self.inverse.observe(self._last[0], qp - self._last[0], x - self._last[1])
        self._last = (qp.copy(), x.copy())
        jac = self.inverse.jacobian(qp, data)
        if self._fit is None or self._fit[0] is not jac:  # a learned fit is reused a while
            pinv = damped_pinv(jac, g.damping)
            self._fit = (jac, pinv, self._eye - pinv @ jac)
        _, pinv, null = self._fit
        ref = self.q_ref
        new = ref.copy()
        correction = (h * g.task) * (x_now - x)
        size = float(np.sqrt(correction @ correction))
        if size > h * g.correction_speed:  # a large error is closed at a bounded speed
            correction *= h * g.correction_speed / size
        dx = x_next - x_now + correction
        pull = (h * g.null) * (self._rest[pos] - ref[pos])
        dqp = pinv @ dx + null @ pull
        step = ref[pos] + dqp
        lo, hi = self._lo[pos], self._hi[pos]
        if g.clamp and ((step < lo).any() or (step > hi).any()):  # a joint would pass its limit
            dqp, free, sub = self._clamped(jac, ref[pos], dqp, dx, pull, lo, hi)
            dqp_next = np.zeros_like(dqp)
            if x_after is not None and sub is not None:
                dqp_next[free] = sub @ (x_after - x_next)
        else:
            dqp_next = np.zeros_like(dqp) if x_after is None else pinv @ (x_after - x_next)
        new[pos] = ref[pos] + dqp
        v_end = np.zeros_like(ref)
        v_end[pos] = (dqp + dqp_next) / (2.0 * h)
        if hand is not None and self._n_dist:
            dist = self._dist
            ju = hand.jac
            jd = ju[:, dist]
            pinv_d = damped_pinv(jd, g.hand_damping)
            du = hand.next - hand.now + (h * g.hand) * (hand.now - hand.sensed) - ju[:, pos] @ dqp
            dqd = pinv_d @ du + (self._eye_d - pinv_d @ jd) @ (
                (h * g.null) * (self._rest[dist] - ref[dist])
            )
            du_next = hand.after - hand.next - ju[:, pos] @ dqp_next
            dqd = np.clip(dqd, -h * g.hand_speed, h * g.hand_speed)
            new[dist] = ref[dist] + dqd
            v_end[dist] = np.clip((dqd + pinv_d @ du_next) / (2.0 * h), -g.hand_speed, g.hand_speed)
        clipped = np.clip(new, self._lo, self._hi)
        v_end[clipped != new] = 0.0
        segment = Segment(ref.copy(), self.v_ref.copy(), clipped, v_end)
        self.q_ref = clipped
        self.v_ref = v_end
        return segment

    def _clamped(
        self,
        jac: NDArray[np.float64],
        ref: NDArray[np.float64],
        dqp: NDArray[np.float64],
        dx: NDArray[np.float64],
        pull: NDArray[np.float64],
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64] | None]:
        """The position joints' step with those that would pass a limit held at it and the
        wrist's displacement ``dx`` solved again by the others (joint clamping): the arm's
        redundancy keeps the wrist on its path where one joint has run out of range, instead
        of the clipped joint's share of the motion being lost.

        Returns:
            The step ``(p,)``, the joints left free ``(p,)``, and the free joints' damped
            pseudo-inverse ``(free, 3)`` (None when none is free).
        """
        dqp = dqp.copy()
        free = np.ones(dqp.size, dtype=bool)
        sub: NDArray[np.float64] | None = None
        for _ in range(dqp.size):
            step = ref + dqp
            out = free & ((step < lo) | (step > hi))
            if not out.any():
                break
            free &= ~out
            dqp[out] = np.clip(step[out], lo[out], hi[out]) - ref[out]
            if not free.any():
                sub = None
                break
            jf = jac[:, free]
            sub = damped_pinv(jf, self.gains.damping)
            rest = dx - jac[:, ~free] @ dqp[~free]
            dqp[free] = sub @ rest + (np.eye(jf.shape[1]) - sub @ jf) @ pull[free]
        return dqp, free, sub


def _as_slice(index: NDArray[np.int64]) -> NDArray[np.int64] | slice:
    """``index`` as a slice when it is a contiguous run (indexing then gives views)."""
    if index.size and np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        return slice(int(index[0]), int(index[0]) + index.size)
    return index


def _knn(model: mujoco.MjModel, arm: Arm, learning: Learning) -> tuple[Inverse, dict[str, object]]:
    samples, cached = cached_babble(
        model,
        arm,
        xml_hash=learning.xml_hash,
        n=learning.size,
        seed=learning.seed,
        cache_dir=learning.cache_dir,
    )
    inverse = KnnInverse(
        samples,
        k=learning.neighbours,
        k_experience=learning.experience,
        rebuild_every=learning.rebuild_every,
        refit=learning.refit,
    )
    return inverse, {"size": len(samples), "seed": learning.seed, "cached": cached}


def _dls(model: mujoco.MjModel, arm: Arm, learning: Learning) -> tuple[Inverse, dict[str, object]]:
    return ExactInverse(model, arm), {}


#: controller name -> builder of its inverse (and a note on how it was built)
CONTROLLERS: dict[
    str, Callable[[mujoco.MjModel, Arm, Learning], tuple[Inverse, dict[str, object]]]
] = {"knn": _knn, "dls": _dls}
