"""Target sequences -> fixed-length vectors for similarity search.

A descriptor is computed from a clip's DPPLA targets (times and positions), never from its
raw samples: the piecewise-linear path through the targets is resampled to a fixed number of
points, positioned at its centroid (optionally scaled to unit size and turned about the
vertical axis to a canonical heading), and joined by its speed profile. Whole clips get one
descriptor; *segments* (windows of consecutive targets of a few fixed durations) get one each,
so that a part of a clip can be found inside a longer one.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from mdb.errors import InvalidInputError
from mdb.targets import AXES, excerpt, path_at

if TYPE_CHECKING:
    from mdb.store import Store

Resample = Literal["time", "arc", "both"]


@dataclass(frozen=True)
class DescriptorOptions:
    """How a target sequence becomes a vector (the defaults are measured: docs/retrieval.md).

    Attributes:
        points: resampled path points (split half/half between time and arc length with
            ``resample="both"``).
        speed_points: samples of the speed profile.
        resample: "time" (uniform in time), "arc" (uniform in path length) or "both".
        scale: divide by the path's RMS radius (size-invariant search).
        rotation: turn about ``vertical`` so the main horizontal direction is +x.
        vertical: the room's vertical axis ("z" in most C3D labs, "y" in BVH).
        speed_weight: weight of the speed profile against the shape.
        duration_weight: metres per unit of log-duration (seconds): the last element, so
            that clips with no shape to speak of (a still wrist) still differ by how long
            they last, while a 20 % change of tempo costs only ~2 mm. 0 leaves it out.
        trim: whole clips are described (and re-ranked) without their still ends
            (:func:`trim_still`); segment windows never are.
        size_weight: with ``scale``: weight of one more element, the log of the RMS radius
            (metres), so that a size-invariant shape still tells a 2 cm from a 20 cm
            movement a little. 0 leaves it out.
    """

    points: int = 16
    speed_points: int = 16
    resample: Resample = "both"
    scale: bool = False
    rotation: bool = False
    vertical: str = "z"
    speed_weight: float = 1.0
    duration_weight: float = 0.01
    trim: bool = False
    size_weight: float = 0.0

    @property
    def dim(self) -> int:
        """Length of the descriptor vector."""
        extra = (1 if self.duration_weight else 0) + (1 if self.scale and self.size_weight else 0)
        return 3 * self.points + self.speed_points + extra


#: Still-end trimming (:func:`trim_still`): a clip's leading (trailing) targets within this
#: fraction of the path's extent (the largest coordinate spread) of its first (last)
#: position are dropped, the path cut where it leaves that ball; at least TRIM_MIN metres,
#: so that sensor noise on a resting wrist (1-2 mm) never counts as motion ...
TRIM_FRACTION = 0.03
TRIM_MIN = 0.002
#: ... and clips whose extent is below TRIM_STILL metres (a wrist at rest) are not trimmed.
TRIM_STILL = 0.01


def stored_options(store: Store) -> DescriptorOptions:
    """The options the descriptors in ``store`` were computed with (the defaults when none
    are recorded yet)."""
    stored = store.descriptor_settings()
    if stored is None:
        return DescriptorOptions()
    stored.setdefault("duration_weight", 0.0)  # recorded before the duration feature
    return DescriptorOptions(**stored)


def keep_options(store: Store, options: DescriptorOptions | None = None) -> DescriptorOptions:
    """Record ``options`` (default: mdb's defaults) in ``store`` unless options are recorded
    already, and return the options in force there."""
    store.keep_descriptor_settings(asdict(options or DescriptorOptions()))
    return stored_options(store)


def settings_of(options: DescriptorOptions) -> dict[str, object]:
    """``options`` as the plain data the store records."""
    return asdict(options)


#: Segment window durations, seconds.
SEGMENT_DURATIONS = (1.0, 2.0, 4.0)
#: Consecutive windows of one duration start this fraction of a window apart (in targets).
SEGMENT_STEP = 0.25


def describe(
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    options: DescriptorOptions | None = None,
    *,
    turn: float = 0.0,
) -> NDArray[np.float32]:
    """The descriptor of one target sequence.

    Args:
        times: ``(K,)`` target times, seconds, increasing.
        coords: ``(K, p)`` target positions, metres; the first point (3 columns) is used.
        options: see :class:`DescriptorOptions`.
        turn: with ``rotation``: radians to turn the path about the vertical axis after the
            canonical heading (the query side of a multi-heading search; stored descriptors
            use 0).

    Returns:
        ``(options.dim,)`` float32.
    """
    opt = options or DescriptorOptions()
    times = np.asarray(times, dtype=np.float64)
    X = np.asarray(coords, dtype=np.float64)[:, :3]
    if X.ndim != 2 or X.shape[1] != 3 or len(times) != len(X) or len(X) < 2:
        raise InvalidInputError("a descriptor needs at least 2 targets with 3-D positions")
    duration = float(times[-1] - times[0])
    if not duration > 0:
        raise InvalidInputError("a descriptor needs targets spanning a positive time")
    n_time, n_arc = {
        "time": (opt.points, 0),
        "arc": (0, opt.points),
        "both": (opt.points - opt.points // 2, opt.points // 2),
    }[opt.resample]
    shape = []
    if n_time:
        shape.append(path_at(times, X, np.linspace(times[0], times[-1], n_time)))
    if n_arc:
        seg = np.linalg.norm(np.diff(X, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        if arc[-1] > 0:
            keep = np.concatenate([[True], seg > 0])  # arc length must increase strictly
            shape.append(path_at(arc[keep], X[keep], np.linspace(0, arc[-1], n_arc)))
        else:
            shape.append(np.repeat(X[:1], n_arc, axis=0))
    P, radius = normalise(np.vstack(shape), opt, turn=turn)
    # speed of the piecewise-linear path, sampled at the middles of equal time slices: in
    # metres per slice, the same unit and size as the shape (scaled with it)
    edges = np.linspace(times[0], times[-1], opt.speed_points + 1)
    speed = np.linalg.norm(np.diff(path_at(times, X, edges), axis=0), axis=1) / radius
    parts = [P.ravel(), opt.speed_weight * speed]
    if opt.duration_weight:
        parts.append([opt.duration_weight * math.log(duration)])
    if opt.scale and opt.size_weight:
        parts.append([opt.size_weight * math.log(max(radius, 1e-6))])
    vec = np.concatenate(parts)
    return vec.astype(np.float32)


def still_span(times: NDArray[np.float64], coords: NDArray[np.float64]) -> tuple[float, float]:
    """The span ``(start, end)`` seconds of a target path without its still ends.

    The path (piecewise linear through the targets ``(K, 3+)`` at ``times (K,)``) starts
    where it first leaves a ball around its first position and ends where it last enters
    one around its last, of radius ``max(TRIM_MIN, TRIM_FRACTION x extent)``; a clip with an
    extent below TRIM_STILL keeps its whole span. Working on the path, not on samples, makes
    the cut independent of the sample rate and of noise inside the ball.
    """
    X = np.asarray(coords, dtype=np.float64)[:, :3]
    t = np.asarray(times, dtype=np.float64)
    extent = float(np.max(np.ptp(X, axis=0))) if len(X) else 0.0
    if len(X) < 3 or extent < TRIM_STILL:
        return float(t[0]), float(t[-1])
    r = max(TRIM_MIN, TRIM_FRACTION * extent)
    start = _leave_time(t, X, r)
    end = -_leave_time(-t[::-1], X[::-1], r)
    if not end > start:
        return float(t[0]), float(t[-1])
    return start, end


def _leave_time(t: NDArray[np.float64], X: NDArray[np.float64], r: float) -> float:
    """The time the path through ``(t, X)`` first leaves the ball of radius ``r`` around
    ``X[0]`` (``t[0]`` if it never does)."""
    d = np.linalg.norm(X - X[0], axis=1)
    out = np.nonzero(d > r)[0]
    if len(out) == 0:
        return float(t[0])
    i = int(out[0])
    a, b = X[i - 1] - X[0], X[i] - X[i - 1]
    # |a + f b| = r, the root in [0, 1] (|a| <= r < |a + b|)
    bb, ab, aa = float(b @ b), float(a @ b), float(a @ a)
    f = (-ab + math.sqrt(max(ab * ab - bb * (aa - r * r), 0.0))) / bb if bb > 0 else 0.0
    f = min(max(f, 0.0), 1.0)
    return float(t[i - 1] + f * (t[i] - t[i - 1]))


def trim_still(
    times: NDArray[np.float64], coords: NDArray[np.float64], options: DescriptorOptions
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The targets of :func:`still_span` (with ``options.trim``; else unchanged)."""
    if not options.trim:
        return times, coords
    start, end = still_span(times, coords)
    if start <= times[0] and end >= times[-1]:
        return times, coords
    return excerpt(times, coords, start, end)


def describe_clip(
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    options: DescriptorOptions | None = None,
) -> tuple[NDArray[np.float32], float, float]:
    """The whole-clip descriptor (still ends trimmed with ``options.trim``) and its span
    ``(start, end)`` in seconds."""
    opt = options or DescriptorOptions()
    t, c = trim_still(times, coords, opt)
    return describe(t, c, opt), float(t[0]), float(t[-1])


def normalise(
    P: NDArray[np.float64], options: DescriptorOptions | None = None, *, turn: float = 0.0
) -> tuple[NDArray[np.float64], float]:
    """Remove what should not count from path points ``P (m, 3)``: the position (always),
    the heading about the vertical axis (``rotation``; then turned by ``turn`` radians) and
    the size (``scale``).

    Returns:
        The normalised points, and the factor they were divided by (1 without ``scale``).
    """
    opt = options or DescriptorOptions()
    P = P - P.mean(axis=0)
    if opt.rotation:
        P = _canonical_heading(P, AXES[opt.vertical], turn)
    radius = 1.0
    if opt.scale:
        rms = math.sqrt(float(np.mean(np.sum(P**2, axis=1))))
        if rms > 0:
            radius = rms
            P = P / radius
    return P, radius


def _canonical_heading(P: NDArray[np.float64], up: int, turn: float = 0.0) -> NDArray[np.float64]:
    """Turn ``P`` about axis ``up`` so that its main horizontal direction is +x (then on by
    ``turn`` radians)."""
    h = [a for a in range(3) if a != up]
    H = P[:, h]
    cov = H.T @ H
    w, v = np.linalg.eigh(cov)
    main = v[:, np.argmax(w)]
    proj = H @ main
    if np.sum(proj**3) < 0:  # fix the sign by the skew along the main direction
        main = -main
    c, s = main
    R = np.array([[c, s], [-s, c]])
    if turn:
        ct, st = math.cos(turn), math.sin(turn)
        R = np.array([[ct, -st], [st, ct]]) @ R
    out = P.copy()
    out[:, h] = H @ R.T
    return out


@dataclass(frozen=True)
class Segment:
    """A window of consecutive targets: target indices ``[first, last]`` and times (s)."""

    first: int
    last: int
    start: float
    end: float
    duration_class: float


def segments(times: NDArray[np.float64]) -> list[Segment]:
    """The segment windows of a target sequence, for every duration in SEGMENT_DURATIONS.

    A window starts at a target and ends at the first target at least the duration later;
    consecutive windows of one duration start ``SEGMENT_STEP`` of a window apart. Clips
    shorter than a duration get no window of it.
    """
    out: list[Segment] = []
    K = len(times)
    for d in SEGMENT_DURATIONS:
        if times[-1] - times[0] < d:
            continue
        ends = np.searchsorted(times, times + d, side="left")
        valid = np.nonzero(ends < K)[0]
        if len(valid) == 0:
            continue
        span = max(1, int(np.median(ends[valid] - valid)))
        step = max(1, int(round(span * SEGMENT_STEP)))
        for i in valid[::step]:
            j = int(ends[i])
            out.append(Segment(int(i), j, float(times[i]), float(times[j]), d))
    return out


@dataclass(frozen=True, eq=False)
class Descriptor:
    """One vector of a track: the whole clip (``duration`` None) or a segment window."""

    kind: Literal["clip", "segment"]
    duration: float | None
    start: float
    end: float
    vector: NDArray[np.float32]


def track_descriptors(
    times: NDArray[np.float64],
    coords: NDArray[np.float64],
    options: DescriptorOptions | None = None,
) -> list[Descriptor]:
    """The clip descriptor and every segment descriptor of a target sequence.

    Args:
        times: ``(K,)`` target times, seconds.
        coords: ``(K, p)`` target positions, metres.
    """
    vec, start, end = describe_clip(times, coords, options)
    out = [Descriptor("clip", None, start, end, vec)]
    for s in segments(times):
        sl = slice(s.first, s.last + 1)
        out.append(
            Descriptor(
                "segment",
                s.duration_class,
                s.start,
                s.end,
                describe(times[sl], coords[sl], options),
            )
        )
    return out
