"""What the composer takes and gives: pieces (one or two wrists), joins, sides, compositions."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: The output rate when no piece says one, Hz.
DEFAULT_RATE = 100.0
#: Side labels: the right and the left wrist.
RIGHT, LEFT = "R", "L"


@dataclass(frozen=True, eq=False)
class Wrist:
    """The other wrist of a two-wrist piece: the same capture, on the same clock.

    Attributes:
        clip: the stored clip (``X.L`` for the piece ``X.R``).
        times: ``(K,)`` target times, seconds, increasing.
        coords: ``(K, p)`` target positions, metres (the first three columns are used).
    """

    clip: str
    times: NDArray[np.float64]
    coords: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Piece:
    """One item of a composition, resolved to a target sequence.

    Attributes:
        item: the item as given (``clip``, ``clip:1-2``, ``like:clip``).
        clip: the stored clip it comes from (the wrist the item names).
        times: ``(K,)`` target times, seconds, increasing, ``K >= 2``.
        coords: ``(K, p)`` target positions, metres (the first three columns are used).
        rate: the clip's frame rate, Hz.
        up: the clip's vertical axis, ``"x"``, ``"y"`` or ``"z"``.
        side: which wrist ``clip`` is, ``"R"`` or ``"L"`` (``"R"`` for a one-wrist clip
            that is not named ``X.L``).
        partner: the capture's other wrist, for a capture stored with both.
        frame: ``"body"`` (targets relative to the shoulder in the torso's axes) or
            ``"world"`` (the room's coordinates).
    """

    item: str
    clip: str
    times: NDArray[np.float64]
    coords: NDArray[np.float64]
    rate: float = DEFAULT_RATE
    up: str = "z"
    side: str = RIGHT
    partner: Wrist | None = None
    frame: str = "world"


@dataclass(frozen=True)
class Join:
    """One join between consecutive pieces on one side, measured at the output rate.

    Attributes:
        index: 1 for the join between the first and second pieces, and so on.
        side: the wrist, ``"R"`` or ``"L"``.
        time: seconds into the composition.
        window: ``(start, end)`` seconds that the smoothing replaced (zero length without it).
        gap_before: distance from the end of one piece to the start of the next as stored
            (after the cut, when the join trimmed them), metres; gap_after: the same after
            placement (0 up to rounding for one wrist; for two wrists placed by their
            midpoint, half the change of the wrists' offset).
        rotation: degrees turned about the vertical axis (0 without ``rotate``).
        corner: ``|v_next - v_prev|``, the jump between the last segment velocity of one piece
            and the first of the next, m/s.
        velocity_jump_before / velocity_jump_after: the largest frame-to-frame velocity change
            in the window (and one frame around it), unsmoothed and smoothed, m/s.
        jerk_before / jerk_after: the largest jerk there, m/s^3.
        clip_dv_p99 / clip_jerk_p99: the two neighbouring clips' own 99th percentiles.
        blend_acceleration: the blend's largest acceleration, m/s^2 (at a window end).
        blend_spacing: seconds between the blend's targets.
        capped: the window hit its longest allowed length before the blend's corners
            (``blend_acceleration * blend_spacing``) came under half of ``clip_dv_p99``.
        trim_before / trim_after: seconds the join cut from the end of the previous piece
            and from the start of the next (body-frame pieces, :mod:`mdb.compose.cuts`).
        gap_whole: the gap the pieces would have left uncut, metres.
    """

    index: int
    side: str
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
    blend_acceleration: float = 0.0
    blend_spacing: float = 0.0
    capped: bool = False
    trim_before: float = 0.0
    trim_after: float = 0.0
    gap_whole: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "side": self.side,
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
            "blend_acceleration": self.blend_acceleration,
            "blend_spacing": self.blend_spacing,
            "capped": self.capped,
            "trim_before": self.trim_before,
            "trim_after": self.trim_after,
            "gap_whole": self.gap_whole,
            "within_clip_p99": self.velocity_jump_after <= self.clip_dv_p99,
        }


@dataclass(frozen=True, eq=False)
class Side:
    """One wrist's composed target sequence.

    Attributes:
        side: ``"R"`` or ``"L"``.
        clips: the clip of each piece on this side.
        times: ``(K,)`` target times, seconds from 0, strictly increasing.
        coords: ``(K, 3)`` target positions, metres.
        joins: one per pair of consecutive pieces.
    """

    side: str
    clips: tuple[str, ...]
    times: NDArray[np.float64]
    coords: NDArray[np.float64]
    joins: tuple[Join, ...] = ()


@dataclass(frozen=True, eq=False)
class Composition:
    """A composed target sequence, one per wrist on one time base.

    Attributes:
        items: the items as given.
        spans: ``(start, end)`` seconds of each piece in the composition (the same for every
            side).
        sides: one :class:`Side` (one wrist) or two (``"R"`` then ``"L"``).
        rate: the output rate (the highest of the pieces'), Hz.
        up: the vertical axis.
        smoothed, rotated: how it was composed.
        placement: ``"wrist"`` (one side: each piece starts where the previous one ends) or
            ``"midpoint"`` (two sides moved rigidly so that the midpoint of the wrists
            continues) or ``"body"`` (body-frame pieces left where they are: arm postures;
            the blends cross the posture gaps).
        notices: what the composer decided that the caller should know (e.g. a mixed
            composition composed on one wrist).
    """

    items: tuple[str, ...]
    spans: tuple[tuple[float, float], ...]
    sides: tuple[Side, ...]
    rate: float
    up: str
    smoothed: bool = True
    rotated: bool = False
    placement: str = "wrist"
    notices: tuple[str, ...] = ()

    @property
    def clips(self) -> tuple[str, ...]:
        """The first side's clip of each piece."""
        return self.sides[0].clips

    @property
    def times(self) -> NDArray[np.float64]:
        """``(K,)`` the first side's target times, seconds."""
        return self.sides[0].times

    @property
    def coords(self) -> NDArray[np.float64]:
        """``(K, 3)`` the first side's target positions, metres."""
        return self.sides[0].coords

    @property
    def joins(self) -> tuple[Join, ...]:
        """The first side's joins."""
        return self.sides[0].joins

    @property
    def labels(self) -> tuple[str, ...]:
        """The sides' labels, ``("R",)``, ``("L",)`` or ``("R", "L")``."""
        return tuple(s.side for s in self.sides)

    @property
    def duration(self) -> float:
        """Seconds from the first target to the last."""
        return float(self.times[-1] - self.times[0])

    def side(self, label: str) -> Side:
        """The side ``"R"`` or ``"L"``.

        Raises:
            KeyError: the composition has no such side.
        """
        for s in self.sides:
            if s.side == label:
                return s
        raise KeyError(label)

    def path(self, label: str | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The composed targets of one side (default: the first): ``(K,)`` seconds from 0 and
        ``(K, 3)`` metres."""
        s = self.sides[0] if label is None else self.side(label)
        return s.times, s.coords

    def summary(self) -> dict[str, Any]:
        """What ``mdb compose --json`` prints (``schemas/compose.schema.json``)."""
        return self.to_json()

    def to_json(self, *, with_targets: bool = False) -> dict[str, Any]:
        """The JSON form (``schemas/compose.schema.json``); every side's targets listed with
        ``with_targets``."""
        tracks = []
        for s in self.sides:
            track: dict[str, Any] = {
                "side": s.side,
                "clips": list(s.clips),
                "targets": int(s.times.shape[0]),
            }
            if with_targets:
                track["target_times"] = s.times.tolist()
                track["target_coords"] = s.coords.tolist()
            tracks.append(track)
        joins = sorted((j for s in self.sides for j in s.joins), key=lambda j: j.index)
        return {
            "items": list(self.items),
            "pieces": [
                {
                    "item": item,
                    "clip": self.sides[0].clips[k],
                    "clips": [s.clips[k] for s in self.sides],
                    "start": start,
                    "end": end,
                }
                for k, (item, (start, end)) in enumerate(zip(self.items, self.spans, strict=True))
            ],
            "duration": self.duration,
            "targets": sum(t["targets"] for t in tracks),
            "rate": self.rate,
            "up": self.up,
            "smoothed": self.smoothed,
            "rotated": self.rotated,
            "sides": list(self.labels),
            "placement": self.placement,
            "notices": list(self.notices),
            "tracks": tracks,
            "joins": [j.to_json() for j in joins],
        }
