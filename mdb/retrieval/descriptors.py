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
from mdb.targets import AXES, path_at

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
    """

    points: int = 16
    speed_points: int = 16
    resample: Resample = "both"
    scale: bool = False
    rotation: bool = False
    vertical: str = "z"
    speed_weight: float = 1.0
    duration_weight: float = 0.01

    @property
    def dim(self) -> int:
        """Length of the descriptor vector."""
        return 3 * self.points + self.speed_points + (1 if self.duration_weight else 0)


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
    vec = np.concatenate(parts)
    return vec.astype(np.float32)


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
    out = [
        Descriptor(
            "clip", None, float(times[0]), float(times[-1]), describe(times, coords, options)
        )
    ]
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
