"""Chaining target sequences: place each next one where the previous one ends, smooth joins.

Pieces in the body frame (the default: each wrist relative to its shoulder in the torso's
axes) are arm postures, not places in a room: each next piece starts where the previous one
ends in time only, and each wrist's blend crosses the posture gap between them (placement
``"body"``). Pieces in the room's frame start where the previous one ends in time and in
space: translated, and with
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
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from mdb.compose.blend import EPS, Blend, choose_blend, hermite, segment_velocity
from mdb.compose.cuts import CUT_SPAN, Cut, cut_end, cut_start, ranked_cuts, trimmed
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
from mdb.errors import InvalidInputError
from mdb.targets import AXES, TargetPath, excerpt, path_at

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
#: A join's velocity jump and jerk are measured over its window and this many output frames
#: either side.
MEASURE_PAD = 1.5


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


def _heading(paths: list[TargetPath], at_end: bool, up: str) -> float:
    """Horizontal direction (radians) of the mean displacement of ``paths`` (one per side,
    on one clock) over ``HEADING_SPAN`` at one end; NaN when they barely move there."""
    i, j = _plane(up)
    t = paths[0].times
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


class _Source(NamedTuple):
    """One wrist of one piece: the clip it comes from and its targets."""

    clip: str
    path: TargetPath


def _sides_of(piece: Piece, two: bool) -> list[_Source]:
    """The piece's wrists: the named one, or both (right first) cut to the span both cover."""
    own = _Source(piece.clip, TargetPath(piece.times, piece.coords[:, :3]))
    if not two or piece.partner is None:
        return [own]
    other = _Source(
        piece.partner.clip, TargetPath(piece.partner.times, piece.partner.coords[:, :3])
    )
    pair = [own, other] if piece.side == RIGHT else [other, own]
    start = max(src.path.start for src in pair)
    end = min(src.path.end for src in pair)
    if not end > start:
        raise InvalidInputError(f"{piece.item}: its two wrists share no time span")
    out = []
    for clip, (t, c) in pair:
        if abs(t[0] - start) <= EPS and abs(t[-1] - end) <= EPS:  # one clock, up to rounding
            t = t.copy()
            t[0], t[-1] = start, end
            out.append(_Source(clip, TargetPath(t, c)))
        else:
            out.append(_Source(clip, excerpt(t, c, start, end)))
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


def _concatenated(placed: list[TargetPath]) -> TargetPath:
    """The plain chain: each next piece's first target (at the previous one's last time) is
    dropped, so a gap left by the placement is crossed along its first segment."""
    t = np.concatenate([placed[0].times] + [pt[1:] for pt, _ in placed[1:]])
    p = np.concatenate([placed[0].coords] + [pp[1:] for _, pp in placed[1:]])
    return TargetPath(t, p)


def _smoothed(placed: list[TargetPath], blends: list[Blend]) -> TargetPath:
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
    return TargetPath(np.concatenate(ts), np.concatenate(ps))


def _check_pieces(pieces: list[Piece]) -> None:
    if not pieces:
        raise InvalidInputError("nothing to compose: give at least one item")
    for piece in pieces:
        _check(piece.item, piece.times, piece.coords)
        if piece.partner is not None:
            _check(
                f"{piece.item} ({piece.partner.clip})", piece.partner.times, piece.partner.coords
            )


def _wrists(pieces: list[Piece], both: bool) -> tuple[bool, list[str]]:
    """Whether both wrists are composed, and the notice when some pieces have one only."""
    two = both and all(p.partner is not None for p in pieces)
    notices = []
    if both and not two and any(p.partner is not None for p in pieces):
        single = [p.item for p in pieces if p.partner is None]
        notices.append(
            f"one wrist composed: {', '.join(single)} {'has' if len(single) == 1 else 'have'} "
            "a single wrist, so every item gives the wrist it names"
        )
    return two, notices


@dataclass
class _Placement:
    """Where the pieces went: per side, each piece's targets as placed; each piece's span on
    the composition's clock (s); per side and join, the gap before and after placement (m);
    per join, the turn about the vertical (degrees)."""

    placed: list[list[TargetPath]]
    spans: list[tuple[float, float]]
    gaps: list[list[tuple[float, float]]]
    rotations: list[float]


def _turn(chains: list[TargetPath], moved: list[TargetPath], up: str) -> float:
    """The turn (radians) that makes the next piece's facing direction (two wrists), else its
    heading, continue the chain's; 0 when either is undefined."""
    h_prev = _facing([c.coords[-1] for c in chains], up)
    h_next = _facing([m.coords[0] for m in moved], up)
    if math.isnan(h_prev) or math.isnan(h_next):
        h_prev, h_next = _heading(chains, True, up), _heading(moved, False, up)
    if math.isnan(h_prev) or math.isnan(h_next):
        return 0.0
    return math.remainder(h_prev - h_next, 2 * math.pi)


def _place(
    tracks: list[list[_Source]], rotate: bool, up: str, *, anchored: bool = False
) -> _Placement:
    """Shift each next piece in time to start where the chain ends, then turn (``rotate``)
    and translate all its sides rigidly so their midpoint continues the chain's; with
    ``anchored`` (body-frame pieces: positions are arm postures about the shoulder) only in
    time, leaving the posture gap to each side's blend."""
    origin = tracks[0][0].path.start
    placed = [[TargetPath(t - origin, c.copy())] for _, (t, c) in tracks[0]]
    chains = [pl[0] for pl in placed]
    out = _Placement(placed, [(0.0, placed[0][0].end)], [[] for _ in placed], [])
    for sides in tracks[1:]:
        end_time = out.spans[-1][1]
        start = sides[0].path.start
        moved = [TargetPath(t - start + end_time, c) for _, (t, c) in sides]
        ends = [chain.coords[-1] for chain in chains]
        pivot_prev = np.mean(ends, axis=0)
        pivot_next = np.mean([m.coords[0] for m in moved], axis=0)
        angle = _turn(chains, moved, up) if rotate and not anchored else 0.0
        out.rotations.append(math.degrees(angle))
        for s, (t, c) in enumerate(moved):
            if anchored:
                p = c
            elif angle:
                p = _turned(c - pivot_next, angle, up) + pivot_prev
            else:
                p = c - pivot_next + pivot_prev
            out.gaps[s].append(
                (float(np.linalg.norm(c[0] - ends[s])), float(np.linalg.norm(p[0] - ends[s])))
            )
            placed[s].append(TargetPath(t, p))
            chains[s] = TargetPath(
                np.concatenate([chains[s].times, t[1:]]), np.concatenate([chains[s].coords, p[1:]])
            )
        out.spans.append((end_time, float(moved[0].times[-1])))
    return out


def compose_pieces(
    pieces: list[Piece],
    *,
    smooth: bool = True,
    rotate: bool = False,
    up: str | None = None,
    rate: float | None = None,
    both: bool = True,
    cut: float = CUT_SPAN,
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
        cut: body-frame pieces only: the most seconds each join may trim from the end of
            the previous piece and from the start of the next to join at closer arm postures
            (:mod:`mdb.compose.cuts`); 0 keeps every piece whole.

    Returns:
        The composition; its first target is the first piece's, at time 0.

    Raises:
        InvalidInputError: no pieces, or a piece that is not a valid target sequence.
    """
    _check_pieces(pieces)
    up = pieces[0].up if up is None else up
    _plane(up)
    out_rate = float(rate) if rate is not None else max(p.rate for p in pieces)
    if not out_rate > 0:
        raise InvalidInputError(f"rate must be positive, not {out_rate!r}")
    two, notices = _wrists(pieces, both)
    tracks = [_sides_of(p, two) for p in pieces]
    anchored = all(p.frame == "body" for p in pieces)
    if not anchored and any(p.frame == "body" for p in pieces):
        notices.append(
            "room-frame pieces among body-frame ones: every piece is placed by translation"
        )
    if not cut >= 0:
        raise InvalidInputError(f"cut must be 0 or more seconds, not {cut!r}")
    paths = [[src.path for src in piece] for piece in tracks]
    cuts = _cuts(paths, cut if anchored else 0.0, out_rate)
    tracks = [
        [_Source(src.clip, p) for src, p in zip(piece, kept, strict=True)]
        for piece, kept in zip(tracks, trimmed(paths, cuts), strict=True)
    ]
    placement = _place(tracks, rotate, up, anchored=anchored)
    sides = [
        _join_side(label, [piece[s] for piece in tracks], s, placement, out_rate, smooth, cuts)
        for s, label in enumerate(_label(pieces, two))
    ]
    return Composition(
        items=tuple(p.item for p in pieces),
        spans=tuple(placement.spans),
        sides=tuple(sides),
        rate=out_rate,
        up=up,
        smoothed=smooth,
        rotated=rotate,
        placement="body" if anchored else "midpoint" if two else "wrist",
        notices=tuple(notices),
    )


def _spacing(a: TargetPath, b: TargetPath) -> float:
    """The mean of two pieces' median target spacings, seconds (the blends' sample spacing)."""
    return 0.5 * sum(float(np.median(np.diff(p.times))) for p in (a, b))


def _blend_ratio(prev: TargetPath, after: TargetPath, rate: float) -> float:
    """The velocity jump of one side's smoothed join between ``prev`` and ``after`` (on its
    own clock), measured as :func:`_join` does, over the two pieces' own 99th percentile."""
    after = TargetPath(after.times - after.start + prev.end, after.coords)
    limit = _pooled(frame_derivatives(*prev, rate), frame_derivatives(*after, rate))[0]
    blend = choose_blend(prev, after, prev.end, _spacing(prev, after), limit)
    t, p = _smoothed([prev, after], [blend])
    pad = MEASURE_PAD / rate
    jump = frame_derivatives(t, p, rate).dv_within(blend.t0 - pad, blend.t1 + pad)
    return jump / limit if limit > 0 else 0.0 if jump == 0 else math.inf


def _cuts(paths: list[list[TargetPath]], limit: float, rate: float) -> list[Cut]:
    """One cut per join, in order: the cheapest of :func:`ranked_cuts` whose blend keeps
    every side's velocity jump within its clips' p99, else the one that comes nearest (the
    same with or without smoothing, so a plain composition is the smoothed one unblended)."""
    out: list[Cut] = []
    prev = paths[0]
    for k in range(1, len(paths)):
        ranked = ranked_cuts(prev, paths[k], limit)
        chosen, worst = ranked[0], math.inf
        for c in ranked if len(ranked) > 1 else ():
            a, b = cut_end(prev, c.trim_before), cut_start(paths[k], c.trim_after)
            ratio = max(_blend_ratio(pa, pb, rate) for pa, pb in zip(a, b, strict=True))
            if ratio < worst:
                chosen, worst = c, ratio
            if ratio <= 1.0:
                break
        out.append(chosen)
        prev = cut_start(paths[k], chosen.trim_after)
    return out


def _join_side(
    label: str,
    sources: list[_Source],
    s: int,
    placement: _Placement,
    rate: float,
    smooth: bool,
    cuts: list[Cut],
) -> Side:
    """Blend and measure the joins of side ``s`` (``sources``: its wrist of each piece)."""
    placed = placement.placed[s]
    own = [frame_derivatives(*src.path, rate) for src in sources]
    limits = [_pooled(own[k - 1], own[k]) for k in range(1, len(placed))]
    blends = []
    for k in range(1, len(placed)):
        spacing = _spacing(sources[k - 1].path, sources[k].path)
        blends.append(
            choose_blend(placed[k - 1], placed[k], placement.spans[k][0], spacing, limits[k - 1][0])
        )
    clips = tuple(src.clip for src in sources)
    naive = _concatenated(placed)
    t, p = _smoothed(placed, blends) if smooth else naive
    if np.any(np.diff(t) <= 0):  # pragma: no cover - the windows keep the times apart
        raise InvalidInputError(f"composition of {' '.join(clips)}: target times too close")
    before = frame_derivatives(*naive, rate)
    after = frame_derivatives(t, p, rate) if smooth else before
    joins = [
        _join(
            label, k, blend, placement, s, limits[k - 1], before, after, rate, smooth, cuts[k - 1]
        )
        for k, blend in enumerate(blends, start=1)
    ]
    return Side(label, clips, t, p, tuple(joins))


def _join(
    label: str,
    k: int,
    blend: Blend,
    placement: _Placement,
    s: int,
    limits: tuple[float, float],
    before: FrameDerivatives,
    after: FrameDerivatives,
    rate: float,
    smooth: bool,
    cut: Cut,
) -> Join:
    """The measurements of join ``k`` (between pieces ``k - 1`` and ``k``) of side ``s``."""
    placed = placement.placed[s]
    tj = placement.spans[k][0]
    gap_before, gap_after = placement.gaps[s][k - 1]
    # the plain chain crosses a gap along the next piece's first segment: measure it all
    bridge = float(placed[k].times[1]) if gap_after > 1e-12 else tj
    pad = MEASURE_PAD / rate
    a0, a1 = blend.t0 - pad, max(blend.t1, bridge) + pad
    corner = float(
        np.linalg.norm(segment_velocity(*placed[k], 0) - segment_velocity(*placed[k - 1], -2))
    )
    return Join(
        index=k,
        side=label,
        time=tj,
        window=(blend.t0, blend.t1) if smooth else (tj, tj),
        gap_before=gap_before,
        gap_after=gap_after,
        rotation=placement.rotations[k - 1],
        corner=corner,
        velocity_jump_before=before.dv_within(a0, a1),
        velocity_jump_after=after.dv_within(a0, a1),
        jerk_before=before.jerk_within(a0, a1),
        jerk_after=after.jerk_within(a0, a1),
        clip_dv_p99=limits[0],
        clip_jerk_p99=limits[1],
        blend_acceleration=blend.acceleration if smooth else 0.0,
        blend_spacing=blend.spacing if smooth else 0.0,
        capped=blend.capped and smooth,
        trim_before=cut.trim_before,
        trim_after=cut.trim_after,
        gap_whole=cut.gaps_whole[s],
    )
