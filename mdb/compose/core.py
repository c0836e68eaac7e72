"""Chaining target sequences: place each next one where the previous one ends, smooth joins.

Each next piece starts where the previous one ends in time and in space: translated, and with
``rotate`` also turned about the vertical axis (one wrist: so that the horizontal heading of
the motion continues; two wrists: so that the horizontal direction from the right wrist to the
left continues, falling back to the heading when the wrists are close). A composition of
two-wrist pieces moves both wrists of a piece together, rigidly, so that the midpoint of the
two wrists continues; each wrist is then left with half the change of the wrists' offset as a
gap, which its own blend closes. The concatenation jumps in velocity at the join, from the
last segment velocity of one piece to the first of the next; smoothing replaces the targets
within a window around each join by samples of a C1 cubic Hermite segment
(:mod:`mdb.compose.blend`), chosen per wrist.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mdb.compose.blend import EPS, Blend, choose_blend, hermite, segment_velocity
from mdb.compose.metrics import PERCENTILE, FrameDerivatives, frame_derivatives
from mdb.compose.records import (
    DEFAULT_RATE,
    LEFT,
    RIGHT,
    Composition,
    Join,
    Piece,
    Side,
    Wrist,
)
from mdb.descriptors import AXES, excerpt, path_at
from mdb.errors import InvalidInputError

__all__ = [
    "DEFAULT_RATE",
    "HEADING_SPAN",
    "Composition",
    "Join",
    "Piece",
    "Side",
    "Wrist",
    "compose_pieces",
    "hermite",
]

#: Seconds at each end of a piece whose displacement gives its heading (``rotate``).
HEADING_SPAN = 0.25
#: Two wrists closer than this horizontally (metres) give no facing direction (``rotate``).
FACING_SPAN = 0.05

_Path = tuple[NDArray[np.float64], NDArray[np.float64]]


def _check(name: str, t: NDArray[np.float64], c: NDArray[np.float64]) -> None:
    if t.ndim != 1 or c.ndim != 2 or c.shape[0] != t.shape[0] or c.shape[1] < 3:
        raise InvalidInputError(
            f"{name}: targets must be (K,) times and (K, >=3) coordinates, "
            f"not {t.shape} and {c.shape}"
        )
    if t.shape[0] < 2:
        raise InvalidInputError(f"{name}: needs at least 2 targets, has {t.shape[0]}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(c[:, :3]))):
        raise InvalidInputError(f"{name}: targets hold NaN or infinite values")
    if np.any(np.diff(t) <= 0):
        raise InvalidInputError(f"{name}: target times must increase")


def _plane(up: str) -> tuple[int, int]:
    """The horizontal axes ``(i, j)`` for a vertical axis, in right-handed order."""
    if up not in AXES:
        raise InvalidInputError(f"up must be one of x, y, z, not {up!r}")
    u = AXES[up]
    return (u + 1) % 3, (u + 2) % 3


def _heading(paths: list[_Path], at_end: bool, up: str) -> float:
    """Horizontal direction (radians) of the mean displacement of ``paths`` (one per side,
    on one clock) over ``HEADING_SPAN`` at one end; NaN when they barely move there."""
    i, j = _plane(up)
    t = paths[0][0]
    if at_end:
        a, b = max(float(t[0]), float(t[-1]) - HEADING_SPAN), float(t[-1])
    else:
        a, b = float(t[0]), min(float(t[-1]), float(t[0]) + HEADING_SPAN)
    ends = np.array([a, b])
    d = np.mean([np.diff(path_at(tt, pp, ends), axis=0)[0] for tt, pp in paths], axis=0)
    if math.hypot(d[i], d[j]) < 1e-3:
        return math.nan
    return math.atan2(d[j], d[i])


def _facing(points: list[NDArray[np.float64]], up: str) -> float:
    """Horizontal direction (radians) from the right wrist to the left (``points``: one
    ``(3,)`` per side); NaN for one wrist or when they are less than ``FACING_SPAN`` apart
    horizontally."""
    if len(points) < 2:
        return math.nan
    i, j = _plane(up)
    d = points[1] - points[0]
    if math.hypot(d[i], d[j]) < FACING_SPAN:
        return math.nan
    return math.atan2(d[j], d[i])


def _turned(p: NDArray[np.float64], angle: float, up: str) -> NDArray[np.float64]:
    i, j = _plane(up)
    c, s = math.cos(angle), math.sin(angle)
    out = p.copy()
    out[:, i] = c * p[:, i] - s * p[:, j]
    out[:, j] = s * p[:, i] + c * p[:, j]
    return out


def _sides_of(piece: Piece, two: bool) -> list[tuple[str, _Path]]:
    """The piece's tracks as ``(clip, (times, coords))``: the named wrist, or both (right
    first) cut to the span both cover."""
    own = (piece.clip, (piece.times, piece.coords[:, :3]))
    if not two or piece.partner is None:
        return [own]
    other = (piece.partner.clip, (piece.partner.times, piece.partner.coords[:, :3]))
    pair = [own, other] if piece.side == RIGHT else [other, own]
    start = max(float(t[0]) for _, (t, _) in pair)
    end = min(float(t[-1]) for _, (t, _) in pair)
    if not end > start:
        raise InvalidInputError(f"{piece.item}: its two wrists share no time span")
    out = []
    for clip, (t, c) in pair:
        if abs(t[0] - start) <= EPS and abs(t[-1] - end) <= EPS:  # one clock, up to rounding
            t = t.copy()
            t[0], t[-1] = start, end
        else:
            t, c = excerpt(t, c, start, end)
        out.append((clip, (t, c)))
    return out


def _label(pieces: list[Piece], two: bool) -> tuple[str, ...]:
    if two:
        return (RIGHT, LEFT)
    return (LEFT,) if all(p.side == LEFT for p in pieces) else (RIGHT,)


def _pooled(a: FrameDerivatives, b: FrameDerivatives) -> tuple[float, float]:
    """The 99th percentiles of velocity change and jerk over two clips' frames together."""
    dv = np.concatenate([a.dv, b.dv])
    jerk = np.concatenate([a.jerk, b.jerk])
    return (
        float(np.percentile(dv, PERCENTILE)) if dv.size else 0.0,
        float(np.percentile(jerk, PERCENTILE)) if jerk.size else 0.0,
    )


def _concatenated(placed: list[_Path]) -> _Path:
    """The plain chain: each next piece's first target (at the previous one's last time) is
    dropped, so a gap left by the placement is crossed along its first segment."""
    t = np.concatenate([placed[0][0]] + [pt[1:] for pt, _ in placed[1:]])
    p = np.concatenate([placed[0][1]] + [pp[1:] for _, pp in placed[1:]])
    return t, p


def _smoothed(placed: list[_Path], blends: list[Blend]) -> _Path:
    """The chain with each join's window replaced by its blend's samples."""
    ts, ps = [], []
    for k, (t, p) in enumerate(placed):
        lo = blends[k - 1].t1 + EPS if k > 0 else -math.inf
        hi = blends[k].t0 - EPS if k < len(blends) else math.inf
        keep = (t > lo) & (t < hi)
        ts.append(t[keep])
        ps.append(p[keep])
        if k < len(blends):
            bt, bp = blends[k].samples()
            ts.append(bt)
            ps.append(bp)
    return np.concatenate(ts), np.concatenate(ps)


def compose_pieces(
    pieces: list[Piece],
    *,
    smooth: bool = True,
    rotate: bool = False,
    up: str | None = None,
    rate: float | None = None,
    both: bool = True,
) -> Composition:
    """Chain target sequences into one per wrist (see the module docstring for the method).

    Args:
        pieces: at least one.
        smooth: blend each join (False: plain placed concatenation).
        rotate: turn each next piece about the vertical axis so the heading continues.
        up: the vertical axis (default: the first piece's).
        rate: the output rate for measurements and files, Hz (default: the pieces' highest).
        both: when every piece has a ``partner`` wrist, compose both wrists; otherwise (or
            with False) each piece gives the wrist it names, and a mix of one- and two-wrist
            pieces adds a notice.

    Returns:
        The composition; its first target is the first piece's, at time 0.

    Raises:
        InvalidInputError: no pieces, or a piece that is not a valid target sequence.
    """
    if not pieces:
        raise InvalidInputError("nothing to compose: give at least one item")
    for piece in pieces:
        _check(piece.item, piece.times, piece.coords)
        if piece.partner is not None:
            _check(
                f"{piece.item} ({piece.partner.clip})", piece.partner.times, piece.partner.coords
            )
    up = pieces[0].up if up is None else up
    _plane(up)
    out_rate = float(rate) if rate is not None else max(p.rate for p in pieces)
    if not out_rate > 0:
        raise InvalidInputError(f"rate must be positive, not {out_rate!r}")
    two = both and all(p.partner is not None for p in pieces)
    notices = []
    if both and not two and any(p.partner is not None for p in pieces):
        single = [p.item for p in pieces if p.partner is None]
        notices.append(
            f"one wrist composed: {', '.join(single)} {'has' if len(single) == 1 else 'have'} "
            "a single wrist, so every item gives the wrist it names"
        )
    labels = _label(pieces, two)
    tracks = [_sides_of(p, two) for p in pieces]

    # placement: shift in time, turn and translate, rigidly for all sides of a piece
    origin = float(tracks[0][0][1][0][0])
    placed: list[list[_Path]] = [[(t - origin, c.copy())] for _, (t, c) in tracks[0]]
    chains: list[_Path] = [pl[0] for pl in placed]
    spans = [(0.0, float(placed[0][0][0][-1]))]
    gaps: list[list[tuple[float, float]]] = [[] for _ in labels]
    rotations = []
    for sides in tracks[1:]:
        end_time = spans[-1][1]
        start = float(sides[0][1][0][0])
        moved = [(t - start + end_time, c) for _, (t, c) in sides]
        ends = [p[-1] for _, p in chains]
        pivot_prev = np.mean(ends, axis=0)
        pivot_next = np.mean([c[0] for _, c in moved], axis=0)
        angle = 0.0
        if rotate:
            h_prev, h_next = (
                _facing([p[-1] for _, p in chains], up),
                _facing([c[0] for _, c in moved], up),
            )
            if math.isnan(h_prev) or math.isnan(h_next):
                h_prev, h_next = _heading(chains, True, up), _heading(moved, False, up)
            if not (math.isnan(h_prev) or math.isnan(h_next)):
                angle = math.remainder(h_prev - h_next, 2 * math.pi)
        rotations.append(math.degrees(angle))
        for s, (t, c) in enumerate(moved):
            p = (
                _turned(c - pivot_next, angle, up) + pivot_prev
                if angle
                else c - pivot_next + pivot_prev
            )
            gaps[s].append(
                (float(np.linalg.norm(c[0] - ends[s])), float(np.linalg.norm(p[0] - ends[s])))
            )
            placed[s].append((t, p))
            chains[s] = (
                np.concatenate([chains[s][0], t[1:]]),
                np.concatenate([chains[s][1], p[1:]]),
            )
        spans.append((end_time, float(moved[0][0][-1])))

    out = []
    for s, label in enumerate(labels):
        clips = tuple(sides[s][0] for sides in tracks)
        out.append(
            _join_side(
                label, clips, placed[s], tracks, s, spans, gaps[s], rotations, out_rate, smooth
            )
        )
    return Composition(
        items=tuple(p.item for p in pieces),
        spans=tuple(spans),
        sides=tuple(out),
        rate=out_rate,
        up=up,
        smoothed=smooth,
        rotated=rotate,
        placement="midpoint" if two else "wrist",
        notices=tuple(notices),
    )


def _join_side(
    label: str,
    clips: tuple[str, ...],
    placed: list[_Path],
    tracks: list[list[tuple[str, _Path]]],
    s: int,
    spans: list[tuple[float, float]],
    gaps: list[tuple[float, float]],
    rotations: list[float],
    rate: float,
    smooth: bool,
) -> Side:
    """Blend and measure the joins of one side."""
    own = [frame_derivatives(t, c, rate) for _, (t, c) in (sides[s] for sides in tracks)]
    limits = [_pooled(own[k - 1], own[k]) for k in range(1, len(placed))]
    blends = []
    for k in range(1, len(placed)):
        spacing = 0.5 * sum(float(np.median(np.diff(tracks[i][s][1][0]))) for i in (k - 1, k))
        blends.append(
            choose_blend(placed[k - 1], placed[k], spans[k][0], spacing, limits[k - 1][0])
        )
    naive = _concatenated(placed)
    t, p = _smoothed(placed, blends) if smooth else naive
    if np.any(np.diff(t) <= 0):  # pragma: no cover - the windows keep the times apart
        raise InvalidInputError(f"composition of {' '.join(clips)}: target times too close")
    before = frame_derivatives(*naive, rate)
    after = frame_derivatives(t, p, rate) if smooth else before
    pad = 1.5 / rate
    joins = []
    for k, blend in enumerate(blends, start=1):
        tj = spans[k][0]
        gap_before, gap_after = gaps[k - 1]
        # the plain chain crosses a gap along the next piece's first segment: measure it all
        bridge = float(placed[k][0][1]) if gap_after > 1e-12 else tj
        a0, a1 = blend.t0 - pad, max(blend.t1, bridge) + pad
        corner = float(
            np.linalg.norm(segment_velocity(*placed[k], 0) - segment_velocity(*placed[k - 1], -2))
        )
        joins.append(
            Join(
                index=k,
                side=label,
                time=tj,
                window=(blend.t0, blend.t1) if smooth else (tj, tj),
                gap_before=gap_before,
                gap_after=gap_after,
                rotation=rotations[k - 1],
                corner=corner,
                velocity_jump_before=before.dv_within(a0, a1),
                velocity_jump_after=after.dv_within(a0, a1),
                jerk_before=before.jerk_within(a0, a1),
                jerk_after=after.jerk_within(a0, a1),
                clip_dv_p99=limits[k - 1][0],
                clip_jerk_p99=limits[k - 1][1],
                blend_acceleration=blend.acceleration if smooth else 0.0,
                blend_spacing=blend.spacing if smooth else 0.0,
                capped=blend.capped and smooth,
            )
        )
    return Side(label, clips, t, p, tuple(joins))
