"""Where a join cuts body-frame pieces (``mdb.compose.cuts``).

The cost of a pair of cut times is recomputed here from its definition (RMS distance of the
two paths over the window about the cuts, plus ``TRIM_COST`` per second trimmed), and the
chosen pair is checked against every candidate pair.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mdb.compose import Piece, compose_pieces
from mdb.compose.cuts import (
    APART,
    CUT_SHARE,
    CUT_SPAN,
    STEP,
    TRIM_COST,
    WINDOW,
    WINDOW_POINTS,
    Cut,
    ranked_cuts,
)
from mdb.errors import InvalidInputError
from mdb.targets import TargetPath, path_at


def choose_cut(previous: list[TargetPath], following: list[TargetPath], limit: float) -> Cut:
    """The cheapest cut of one join."""
    return ranked_cuts(previous, following, limit, 1)[0]


def _line(times: list[float], points: list[list[float]]) -> TargetPath:
    return TargetPath(np.asarray(times, float), np.asarray(points, float))


def _cost(a: TargetPath, b: TargetPath, ta: float, tb: float) -> float:
    s = np.linspace(-WINDOW, WINDOW, WINDOW_POINTS)
    pa = path_at(a.times, a.coords, ta + s)
    pb = path_at(b.times, b.coords, tb + s)
    rms = float(np.sqrt(np.mean(np.sum((pa - pb) ** 2, axis=1))))
    return rms + TRIM_COST * ((a.end - ta) + (tb - b.start))


def test_a_join_leaves_at_the_posture_the_next_piece_starts_from() -> None:
    # A rests at the origin until 6 s, then raises the arm 0.6 m; B starts resting at the
    # origin: the closest pair is A before its raise and B's start.
    a = _line([0.0, 6.0, 8.0], [[0, 0, 0], [0, 0, 0], [0, 0, 0.6]])
    b = _line([0.0, 8.0], [[0, 0, 0], [0.3, 0, 0]])
    cut = choose_cut([a], [b], 2.0)
    assert cut.gaps_whole == (pytest.approx(0.6),)
    assert 1.8 <= cut.trim_before <= 2.0 and cut.trim_after < 0.2
    end = path_at(a.times, a.coords, np.array([a.end - cut.trim_before]))[0]
    assert end[2] < 0.06  # back before the raise


def test_a_close_join_stays_whole_and_zero_keeps_every_piece_whole() -> None:
    a = _line([0.0, 4.0], [[0, 0, 0], [0.2, 0, 0]])
    b = _line([0.0, 4.0], [[0.2, 0, 0], [0.4, 0, 0]])  # continues A exactly
    cut = choose_cut([a], [b], 2.0)
    assert (cut.trim_before, cut.trim_after) == (0.0, 0.0)
    far = _line([0.0, 4.0], [[1, 0, 0], [1, 0, 0]])
    cut = choose_cut([a], [far], 0.0)
    assert (cut.trim_before, cut.trim_after) == (0.0, 0.0)


def test_a_short_piece_loses_at_most_a_quarter_at_each_end() -> None:
    a = _line([0.0, 0.5, 1.0], [[0, 0, 0], [0, 0, 0], [0, 0, 0.5]])
    b = _line([0.0, 1.0], [[0, 0, 0], [0, 0, 0]])
    cut = choose_cut([a], [b], 2.0)
    assert cut.trim_before <= CUT_SHARE * 1.0 + 1e-12
    assert cut.trim_after <= CUT_SHARE * 1.0 + 1e-12


def test_both_wrists_are_cut_at_the_same_times() -> None:
    # the right wrist would rather cut; the left is close only uncut: the sum decides
    ar = _line([0.0, 3.0, 4.0], [[0, 0, 0], [0, 0, 0], [0, 0, 0.5]])
    br = _line([0.0, 4.0], [[0, 0, 0], [0, 0, 0]])
    al = _line([0.0, 3.0, 4.0], [[0, 0.3, 0], [0, 0.3, 0], [0, 0.3, 0]])
    bl = _line([0.0, 4.0], [[0, 0.3, 0], [0, 0.3, 0]])
    cut = choose_cut([ar, al], [br, bl], 2.0)
    assert cut.gaps_whole == (pytest.approx(0.5), pytest.approx(0.0))
    assert cut.trim_before >= 0.9


def _paths(draw: Callable[[st.SearchStrategy[Any]], Any]) -> TargetPath:
    n = draw(st.integers(2, 8))
    steps = draw(st.lists(st.floats(0.05, 1.5), min_size=n - 1, max_size=n - 1))
    t = np.concatenate([[0.0], np.cumsum(steps)])
    c = draw(
        st.lists(st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3), min_size=n, max_size=n)
    )
    return TargetPath(t, np.asarray(c))


@settings(max_examples=60, deadline=None)
@given(st.data(), st.floats(0.0, 3.0))
def test_the_chosen_cut_costs_least_of_all_candidates(data: st.DataObject, limit: float) -> None:
    a, b = _paths(data.draw), _paths(data.draw)
    cut = choose_cut([a], [b], limit)
    span_a = min(limit, CUT_SHARE * (a.end - a.start))
    span_b = min(limit, CUT_SHARE * (b.end - b.start))
    assert 0.0 <= cut.trim_before <= span_a + 1e-9 and 0.0 <= cut.trim_after <= span_b + 1e-9
    chosen = _cost(a, b, a.end - cut.trim_before, b.start + cut.trim_after)
    for ta in a.end - STEP * np.arange(int(span_a / STEP + 1e-9) + 1):
        for tb in b.start + STEP * np.arange(int(span_b / STEP + 1e-9) + 1):
            assert chosen <= _cost(a, b, ta, tb) + 1e-9


def _piece(name: str, path: TargetPath, frame: str) -> Piece:
    return Piece(name, name, path.times, path.coords, rate=100.0, frame=frame)


def test_only_body_frame_pieces_are_cut() -> None:
    a = _line([0.0, 6.0, 8.0], [[0, 0, 0], [0, 0, 0], [0, 0, 0.6]])
    b = _line([0.0, 8.0], [[0, 0, 0], [0.3, 0, 0]])
    body = compose_pieces([_piece("a", a, "body"), _piece("b", b, "body")])
    (join,) = body.joins
    assert join.trim_before > 1.5 and join.gap_before < 0.05 and join.gap_whole == 0.6
    assert body.spans[-1][1] == pytest.approx(16.0 - join.trim_before - join.trim_after)
    world = compose_pieces([_piece("a", a, "world"), _piece("b", b, "world")])
    (join,) = world.joins
    assert (join.trim_before, join.trim_after) == (0.0, 0.0)
    assert world.spans[-1][1] == pytest.approx(16.0)
    with pytest.raises(InvalidInputError, match="cut"):
        compose_pieces([_piece("a", a, "body"), _piece("b", b, "body")], cut=-1.0)


def test_ranked_cuts_are_distinct_and_best_first() -> None:
    a = _line(
        [0.0, 2.0, 4.0, 6.0, 8.0], [[0, 0, 0], [0, 0, 0.4], [0, 0, 0], [0, 0, 0.4], [0, 0, 0]]
    )
    b = _line([0.0, 8.0], [[0, 0, 0.2], [0.3, 0, 0.2]])
    ranked = ranked_cuts([a], [b], 2.0, count=5)
    assert len(ranked) == 5 and ranked[0] == choose_cut([a], [b], 2.0)
    costs = [_cost(a, b, a.end - c.trim_before, b.start + c.trim_after) for c in ranked]
    assert costs == sorted(costs)
    for i, c in enumerate(ranked):
        for d in ranked[:i]:
            assert abs(c.trim_before - d.trim_before) >= APART - 1e-9 or (
                abs(c.trim_after - d.trim_after) >= APART - 1e-9
            )


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_the_join_chosen_blends_within_the_bar_when_a_ranked_cut_does(
    data: st.DataObject,
) -> None:
    # each ranked cut is tried by the blend it gives: the chosen one is the cheapest within
    # the clips' own p99, and none of those ranked before it was within it
    a, b = _paths(data.draw), _paths(data.draw)
    pieces = [_piece("a", a, "body"), _piece("b", b, "body")]
    (join,) = compose_pieces(pieces).joins
    ranked = ranked_cuts([a], [b], CUT_SPAN)
    chosen = [(c.trim_before, c.trim_after) for c in ranked].index(
        (join.trim_before, join.trim_after)
    )
    ratios = []
    for c in ranked[: chosen + 1]:
        (j,) = compose_pieces(
            [
                _piece(
                    "a", a.excerpt(a.start, a.end - c.trim_before) if c.trim_before else a, "body"
                ),
                _piece(
                    "b", b.excerpt(b.start + c.trim_after, b.end) if c.trim_after else b, "body"
                ),
            ],
            cut=0.0,
        ).joins
        ratios.append(j.velocity_jump_after / j.clip_dv_p99 if j.clip_dv_p99 else math.inf)
    if len(ranked) > 1 and any(r <= 1.0 + 1e-9 for r in ratios):
        assert ratios[-1] <= 1.0 + 1e-9 and all(r > 1.0 - 1e-9 for r in ratios[:-1])
