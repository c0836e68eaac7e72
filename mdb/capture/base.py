"""The records a reader produces: a :class:`Capture` (all points) and a :class:`Track` (what DPPLA
compresses: one or more points stacked into columns)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True, eq=False)
class Capture:
    """One capture file, read into memory.

    Attributes:
        name: short name, the file stem (the store disambiguates clashes).
        path: the source file.
        format: reader name: ``"c3d"``, ``"trc"``, ``"bvh"``, ``"csv"``, ``"svc"``, ``"asf"``,
            ``"vicon-csv"``, ``"motive-csv"``, ``"qualisys"`` or ``"mvnx"``.
        rate: frame rate, Hz.
        times: ``(n_frames,)`` float64, seconds from the first frame.
        labels: ``n_points`` point names, in column order.
        positions: ``(n_frames, n_points, 3)`` float64, metres; NaN where ``gaps`` is True.
        gaps: ``(n_frames, n_points)`` bool, True where a point is missing in a frame.
        units: the units the file stored ("mm", "cm", "m", "in", "cmu" for CMU BVH, "tablet"
            for raw pen-tablet files), after any guess.
        notes: human-readable remarks made while reading (a guessed unit, a skipped channel).
        parents: for skeleton formats (BVH, ASF/AMC), each point's parent point index, -1 for
            a root; None for marker formats.
    """

    name: str
    path: Path
    format: str
    rate: float
    times: NDArray[np.float64]
    labels: tuple[str, ...]
    positions: NDArray[np.float64]
    gaps: NDArray[np.bool_]
    units: str
    notes: tuple[str, ...] = field(default=())
    parents: tuple[int, ...] | None = None

    @property
    def n_frames(self) -> int:
        return int(self.positions.shape[0])

    @property
    def n_points(self) -> int:
        return int(self.positions.shape[1])


@dataclass(frozen=True, eq=False)
class Track:
    """The samples of one end-effector (or several stacked), ready for DPPLA.

    Attributes:
        suffix: the name suffix within its capture: ``""``, ``".R"``, ``".L"``, ``".part2"``,
            ``".R.part2"``.
        points: the capture labels stacked into the columns, ``m`` of them.
        rate: frame rate, Hz.
        start_frame: index in the capture of the first frame of this track.
        times: ``(n,)`` float64, seconds (capture time of each frame).
        samples: ``(n, 3 * m)`` float64, metres, no NaN.
        filled: ``(n,)`` bool, True on frames whose value was interpolated across a gap.
        found: how the points were chosen: ``"convention: RWRA+RWRB"``, ``"skeleton: chain
            ..."``, ``"markers="`` or ``"the only point"``.
        frame: ``"body"`` (``samples`` are the end-effector relative to its shoulder in the
            torso's axes: :mod:`mdb.capture.body`) or ``"world"`` (the room's coordinates).
        frame_note: how the body frame was made, or why the track is in the room's frame.
        up: the capture's vertical in the room, ``"+z"``, ``"+y"``, ``"-y"``...
        extras: named ``(n, 3)`` series that go with the samples, NaN where missing:
            ``"world"`` (the samples in room coordinates, ``(n, 3 * m)``, body-frame tracks
            only), ``"shoulder"`` and ``"other_shoulder"`` (room coordinates: what the frame
            was made from), and ``"elbow"`` and ``"hand"`` in the track's own frame.
    """

    suffix: str
    points: tuple[str, ...]
    rate: float
    start_frame: int
    times: NDArray[np.float64]
    samples: NDArray[np.float64]
    filled: NDArray[np.bool_]
    found: str = ""
    frame: str = "world"
    frame_note: str = ""
    up: str = ""
    extras: dict[str, NDArray[np.float64]] = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(self.samples.shape[0])
