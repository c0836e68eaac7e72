"""Chaining target sequences: translate, optionally turn, and smooth each join.

Each next sequence starts where the previous one ends (translated; with ``rotate`` also turned
about the vertical axis so that the horizontal heading continues), so the concatenation is
continuous in position but jumps in velocity at the join, from the last segment velocity of
one piece to the first of the next. Smoothing replaces the targets within a window around
each join by samples of the C1 cubic Hermite segment that matches the piecewise-linear path's
position and velocity at both window ends; on straight ends this is the constant-acceleration
blend between the two velocities. The window is long enough that the blend's corners (its
acceleration times the target spacing) stay under half the clips' own 99th-percentile
frame-to-frame velocity change, clamped to ``[MIN_BLEND, MAX_BLEND]`` seconds and to
``MAX_SHARE`` of either piece.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mdb.compose.metrics import PERCENTILE, FrameDerivatives, frame_derivatives
from mdb.descriptors import AXES, path_at
from mdb.errors import InvalidInputError

#: Shortest and longest join window, seconds.
MIN_BLEND = 0.1
MAX_BLEND = 1.0
#: A join window takes at most this share of the duration of either piece.
MAX_SHARE = 0.45
#: The blend's corners are kept under this fraction of the clips' own 99th percentile.
MARGIN = 0.5
#: Seconds at each end of a piece whose displacement gives its heading (``rotate``).
HEADING_SPAN = 0.25
#: The output rate when no piece says one, Hz.
DEFAULT_RATE = 100.0


@dataclass(frozen=True, eq=False)
class Piece:
    """One item of a composition, resolved to a target sequence.

    Attributes:
        item: the item as given (``clip``, ``clip:1-2``, ``like:clip``).
        clip: the stored clip it comes from.
        times: ``(K,)`` target times, seconds, increasing, ``K >= 2``.
        coords: ``(K, p)`` target positions, metres (the first three columns are used).
        rate: the clip's frame rate, Hz.
        up: the clip's vertical axis, ``"x"``, ``"y"`` or ``"z"``.
    """

    item: str
    clip: str
    times: NDArray[np.float64]
    coords: NDArray[np.float64]
    rate: float = DEFAULT_RATE
    up: str = "z"


@dataclass(frozen=True)
class Join:
    """One join between consecutive pieces, measured at the output rate.

    Attributes:
        time: seconds into the composition.
        window: ``(start, end)`` seconds that the smoothing replaced (zero length without it).
        gap_before: distance from the end of one piece to the start of the next as stored,
            metres; gap_after: the same in the composition, after translation (0 up to
            rounding; the blend starts and ends on the path, so smoothing opens no gap).
        rotation: degrees turned about the vertical axis (0 without ``rotate``).
        corner: ``|v_next - v_prev|``, the jump between the segment velocities meeting at the
            join of the unsmoothed concatenation, m/s.
        velocity_jump_before / velocity_jump_after: the largest frame-to-frame velocity change
            in the window (and one frame around it), unsmoothed and smoothed, m/s.
        jerk_before / jerk_after: the largest jerk there, m/s^3.
        clip_dv_p99 / clip_jerk_p99: the two neighbouring clips' own 99th percentiles.
    """

    time: float
    window: tuple[float, float]
    gap_before: float
    gap_after: float
    rotation: float
    corner: float
    velocity_jump_before: float
    velocity_jump_after: float
    jerk_before: float
    jerk_after: float
    clip_dv_p99: float
    clip_jerk_p99: float

    def to_json(self) -> dict[str, Any]:
        return {
            "time": self.time,
            "window": list(self.window),
            "gap_before": self.gap_before,
            "gap_after": self.gap_after,
            "rotation_deg": self.rotation,
            "corner": self.corner,
            "velocity_jump_before": self.velocity_jump_before,
            "velocity_jump_after": self.velocity_jump_after,
            "jerk_before": self.jerk_before,
            "jerk_after": self.jerk_after,
            "clip_dv_p99": self.clip_dv_p99,
            "clip_jerk_p99": self.clip_jerk_p99,
            "within_clip_p99": self.velocity_jump_after <= self.clip_dv_p99,
        }


@dataclass(frozen=True, eq=False)
class Composition:
    """A composed target sequence.

    Attributes:
        items: the items as given.
        clips: the clip each item resolved to.
        spans: ``(start, end)`` seconds of each piece in the composition.
        times: ``(K,)`` target times, seconds from 0, increasing.
        coords: ``(K, 3)`` target positions, metres.
        rate: the output rate (the highest of the pieces'), Hz.
        up: the vertical axis.
        joins: one per pair of consecutive pieces.
        smoothed, rotated: how it was composed.
    """

    items: tuple[str, ...]
    clips: tuple[str, ...]
    spans: tuple[tuple[float, float], ...]
    times: NDArray[np.float64]
    coords: NDArray[np.float64]
    rate: float
    up: str
    joins: tuple[Join, ...] = ()
    smoothed: bool = True
    rotated: bool = False
    points: tuple[str, ...] = field(default=("composed",))

    @property
    def duration(self) -> float:
        """Seconds from the first target to the last."""
        return float(self.times[-1] - self.times[0])

    def to_json(self, *, with_targets: bool = False) -> dict[str, Any]:
        """The JSON form (``schemas/compose.schema.json``); targets listed with
        ``with_targets``."""
        out: dict[str, Any] = {
            "items": list(self.items),
            "pieces": [
                {"item": i, "clip": c, "start": s, "end": e}
                for i, c, (s, e) in zip(self.items, self.clips, self.spans, strict=True)
            ],
            "duration": self.duration,
            "targets": int(self.times.shape[0]),
            "rate": self.rate,
            "up": self.up,
            "smoothed": self.smoothed,
            "rotated": self.rotated,
            "joins": [j.to_json() for j in self.joins],
        }
        if with_targets:
            out["target_times"] = self.times.tolist()
            out["target_coords"] = self.coords.tolist()
        return out


def _check(piece: Piece) -> None:
    t, c = piece.times, piece.coords
    if t.ndim != 1 or c.ndim != 2 or c.shape[0] != t.shape[0] or c.shape[1] < 3:
        raise InvalidInputError(
            f"{piece.item}: targets must be (K,) times and (K, >=3) coordinates, "
            f"not {t.shape} and {c.shape}"
        )
    if t.shape[0] < 2:
        raise InvalidInputError(f"{piece.item}: needs at least 2 targets, has {t.shape[0]}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(c[:, :3]))):
        raise InvalidInputError(f"{piece.item}: targets hold NaN or infinite values")
    if np.any(np.diff(t) <= 0):
        raise InvalidInputError(f"{piece.item}: target times must increase")


def _plane(up: str) -> tuple[int, int]:
    """The horizontal axes ``(i, j)`` for a vertical axis, in right-handed order."""
    if up not in AXES:
        raise InvalidInputError(f"up must be one of x, y, z, not {up!r}")
    u = AXES[up]
    return (u + 1) % 3, (u + 2) % 3


def _heading(t: NDArray[np.float64], p: NDArray[np.float64], at_end: bool, up: str) -> float:
    """Horizontal direction (radians) of the displacement over ``HEADING_SPAN`` at one end;
    NaN when the path barely moves horizontally there."""
    i, j = _plane(up)
    if at_end:
        a, b = max(float(t[0]), float(t[-1]) - HEADING_SPAN), float(t[-1])
    else:
        a, b = float(t[0]), min(float(t[-1]), float(t[0]) + HEADING_SPAN)
    d = path_at(t, p, np.array([b]))[0] - path_at(t, p, np.array([a]))[0]
    if math.hypot(d[i], d[j]) < 1e-3:
        return math.nan
    return math.atan2(d[j], d[i])


def _turned(p: NDArray[np.float64], angle: float, up: str) -> NDArray[np.float64]:
    i, j = _plane(up)
    c, s = math.cos(angle), math.sin(angle)
    out = p.copy()
    out[:, i] = c * p[:, i] - s * p[:, j]
    out[:, j] = s * p[:, i] + c * p[:, j]
    return out


def _segment_velocity(t: NDArray[np.float64], p: NDArray[np.float64], k: int) -> Any:
    """Velocity of segment ``[k, k+1]``, m/s."""
    return (p[k + 1] - p[k]) / (t[k + 1] - t[k])


def hermite(
    t: NDArray[np.float64],
    t0: float,
    t1: float,
    p0: NDArray[np.float64],
    v0: NDArray[np.float64],
    p1: NDArray[np.float64],
    v1: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The cubic Hermite segment with position and velocity ``p0, v0`` at ``t0`` and
    ``p1, v1`` at ``t1``, at times ``t`` (``(n,)`` s): ``(n, 3)`` metres."""
    h = t1 - t0
    s = ((t - t0) / h)[:, None]
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * p0
        + (s3 - 2 * s2 + s) * h * v0
        + (-2 * s3 + 3 * s2) * p1
        + (s3 - s2) * h * v1
    )


def _smooth_join(
    t: NDArray[np.float64], p: NDArray[np.float64], t0: float, t1: float, spacing: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Replace the targets in ``[t0, t1]`` by the Hermite blend sampled every ~``spacing``."""
    k = len(t)
    a = int(np.clip(np.searchsorted(t, t0, side="left") - 1, 0, k - 2))  # segment left of t0
    b = int(np.clip(np.searchsorted(t, t1, side="right") - 1, 0, k - 2))  # right of t1
    v0, v1 = _segment_velocity(t, p, a), _segment_velocity(t, p, b)
    ends = path_at(t, p, np.array([t0, t1]))
    n = max(2, math.ceil((t1 - t0) / spacing))
    tb = np.linspace(t0, t1, n + 1)
    pb = hermite(tb, t0, t1, ends[0], v0, ends[1], v1)
    keep_left = t < t0 - 1e-9
    keep_right = t > t1 + 1e-9
    return (
        np.concatenate([t[keep_left], tb, t[keep_right]]),
        np.concatenate([p[keep_left], pb, p[keep_right]]),
    )


def _pooled(a: FrameDerivatives, b: FrameDerivatives) -> tuple[float, float]:
    """The 99th percentiles of velocity change and jerk over two clips' frames together."""
    dv = np.concatenate([a.dv, b.dv])
    jerk = np.concatenate([a.jerk, b.jerk])
    return (
        float(np.percentile(dv, PERCENTILE)) if dv.size else 0.0,
        float(np.percentile(jerk, PERCENTILE)) if jerk.size else 0.0,
    )


def compose_pieces(
    pieces: list[Piece],
    *,
    smooth: bool = True,
    rotate: bool = False,
    up: str | None = None,
    rate: float | None = None,
) -> Composition:
    """Chain target sequences into one (see the module docstring for the method).

    Args:
        pieces: at least one.
        smooth: blend each join (False: plain translated concatenation).
        rotate: turn each next piece about the vertical axis so the heading continues.
        up: the vertical axis (default: the first piece's).
        rate: the output rate for measurements and files, Hz (default: the pieces' highest).

    Returns:
        The composition; its first target is the first piece's, at time 0.

    Raises:
        InvalidInputError: no pieces, or a piece that is not a valid target sequence.
    """
    if not pieces:
        raise InvalidInputError("nothing to compose: give at least one item")
    for piece in pieces:
        _check(piece)
    up = pieces[0].up if up is None else up
    _plane(up)
    out_rate = float(rate) if rate is not None else max(p.rate for p in pieces)
    if not out_rate > 0:
        raise InvalidInputError(f"rate must be positive, not {out_rate!r}")

    first = pieces[0]
    t = first.times - first.times[0]
    p = first.coords[:, :3].astype(np.float64, copy=True)
    spans = [(0.0, float(t[-1]))]
    gaps, rotations, joined = [], [], []
    for piece in pieces[1:]:
        bt = piece.times - piece.times[0] + t[-1]
        bp = piece.coords[:, :3] - piece.coords[0, :3]
        gaps.append(float(np.linalg.norm(piece.coords[0, :3] - p[-1])))
        angle = 0.0
        if rotate:
            h_prev = _heading(t, p, True, up)
            h_next = _heading(bt, bp, False, up)
            if not (math.isnan(h_prev) or math.isnan(h_next)):
                angle = h_prev - h_next
                bp = _turned(bp, angle, up)
        rotations.append(math.degrees(angle))
        bp = bp + p[-1]
        joined.append(float(np.linalg.norm(bp[0] - p[-1])))
        spans.append((float(t[-1]), float(bt[-1])))
        t, p = np.concatenate([t, bt[1:]]), np.concatenate([p, bp[1:]])

    naive_t, naive_p = t, p
    own = [frame_derivatives(pc.times, pc.coords[:, :3], out_rate) for pc in pieces]
    limits = [_pooled(own[i - 1], own[i]) for i in range(1, len(pieces))]
    windows = []
    for i in range(1, len(pieces)):
        tj = spans[i][0]
        ka = int(np.searchsorted(naive_t, tj) - 1)
        corner = float(
            np.linalg.norm(
                _segment_velocity(naive_t, naive_p, ka + 1)
                - _segment_velocity(naive_t, naive_p, ka)
            )
        )
        spacing = 0.5 * (
            float(np.median(np.diff(pieces[i - 1].times)))
            + float(np.median(np.diff(pieces[i].times)))
        )
        limit = limits[i - 1][0]
        want = corner * spacing / (MARGIN * limit) if limit > 0 else MAX_BLEND
        width = float(np.clip(want, MIN_BLEND, MAX_BLEND))
        half = min(
            0.5 * width,
            MAX_SHARE * (spans[i - 1][1] - spans[i - 1][0]),
            MAX_SHARE * (spans[i][1] - spans[i][0]),
        )
        windows.append((tj - half, tj + half, spacing, corner))
    if smooth:
        for t0, t1, spacing, _ in windows:
            t, p = _smooth_join(t, p, t0, t1, spacing)

    before = frame_derivatives(naive_t, naive_p, out_rate)
    after = frame_derivatives(t, p, out_rate) if smooth else before
    joins = []
    pad = 1.5 / out_rate
    for i, (t0, t1, _, corner) in enumerate(windows, start=1):
        tj = spans[i][0]
        a0, a1 = t0 - pad, t1 + pad
        joins.append(
            Join(
                time=tj,
                window=(t0, t1) if smooth else (tj, tj),
                gap_before=gaps[i - 1],
                gap_after=joined[i - 1],
                rotation=rotations[i - 1],
                corner=corner,
                velocity_jump_before=before.dv_within(a0, a1),
                velocity_jump_after=after.dv_within(a0, a1),
                jerk_before=before.jerk_within(a0, a1),
                jerk_after=after.jerk_within(a0, a1),
                clip_dv_p99=limits[i - 1][0],
                clip_jerk_p99=limits[i - 1][1],
            )
        )
    return Composition(
        items=tuple(pc.item for pc in pieces),
        clips=tuple(pc.clip for pc in pieces),
        spans=tuple(spans),
        times=t,
        coords=p,
        rate=out_rate,
        up=up,
        joins=tuple(joins),
        smoothed=smooth,
        rotated=rotate,
    )
