"""Property tests of the composer on random target sequences (hypothesis).

Pieces: 2-12 targets on a frame grid (25-250 Hz), 1-20 frames apart (a piece may last one
frame), segment velocities up to 3 m/s, some segments still (pauses), one wrist or two on one
clock. Each test composes 1-5 of them.

What is checked, with the definitions the tests use:

* **Placement (position continuity).** A reference placement built here, independently of the
  composer: piece ``i`` shifted in time to start at the end of piece ``i - 1`` and translated
  so that it starts where that one ends (one wrist), or, with two wrists, both translated by
  the move that takes the midpoint of the wrists at its start to their midpoint at the end of
  the previous piece. Outside the join windows the composed path (piecewise-linear through
  the composed targets) equals the reference path; the windows' ends lie on the reference
  paths of the pieces either side, so the path is continuous in position.
* **Discrete velocity (velocity continuity).** The velocity of a target sequence is its
  segment velocity ``v_k = (p[k+1] - p[k]) / (t[k+1] - t[k])``; its jump at target ``k`` is
  ``|v_k - v_{k-1}|``. Inside a window the composed targets are samples, ``h`` seconds apart,
  of the cubic Hermite segment that takes position and velocity of the reference paths at
  both window ends (recomputed here). A cubic's acceleration is linear in time, so its largest
  value ``A`` is at a window end, and every velocity jump at a target inside the window
  (ends included) is at most ``A * h``: the tolerance. ``A * h`` is the blend's only
  discontinuity and goes to 0 with ``h``; the composer keeps it under half the clips' own
  99th-percentile frame-to-frame velocity change unless the window reached its cap.
* Times strictly increasing from 0, spans contiguous; one piece gives the piece back; the
  plain concatenation is associative (composing ``[A, B, C]`` equals composing ``[AB, C]``).
* Files: C3D, CSV and JSON written and read back equal (C3D to float32 precision), one wrist
  and two (a point exactly at the origin is a gap in C3D by convention, so none is drawn).
* An unknown clip name (one edit away from a stored one) is an error suggesting that name.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from mdb.capture import read_capture
from mdb.compose import Composition, Piece, Wrist, compose_items, compose_pieces, hermite
from mdb.compose.blend import MARGIN, hermite_acceleration
from mdb.compose.output import grid_samples, write
from mdb.errors import UnknownClipError
from mdb.targets import path_at

RATES = (25.0, 50.0, 60.0, 100.0, 120.0, 250.0)
FAST = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
Path_ = tuple[NDArray[np.float64], NDArray[np.float64]]


@st.composite
def sequences(
    draw: st.DrawFn, rate: float, frames: list[int] | None = None, start: int | None = None
) -> Path_:
    """Targets on the frame grid of ``rate``: times from a random start frame, positions from
    random segment velocities (some zero)."""
    if frames is None:
        k = draw(st.integers(2, 12))
        frames = draw(st.lists(st.integers(1, 20), min_size=k - 1, max_size=k - 1))
    if start is None:
        start = draw(st.integers(0, 500))
    idx = start + np.concatenate([[0], np.cumsum(frames)])
    t = idx / rate
    v = draw(
        st.lists(
            st.one_of(
                st.just((0.0, 0.0, 0.0)),
                st.tuples(*[st.floats(-3.0, 3.0, allow_nan=False)] * 3),
            ),
            min_size=len(frames),
            max_size=len(frames),
        )
    )
    origin = np.array(draw(st.tuples(*[st.floats(-2.0, 2.0, allow_nan=False)] * 3)))
    steps = np.array(v) * np.diff(t)[:, None]
    return t, origin + np.concatenate([np.zeros((1, 3)), np.cumsum(steps, axis=0)])


@st.composite
def pieces(draw: st.DrawFn, two: bool) -> Piece:
    rate = draw(st.sampled_from(RATES))
    t, x = draw(sequences(rate))
    name = f"p{draw(st.integers(0, 10**6))}"
    if not two:
        return Piece(name, name, t, x, rate)
    # the other wrist: its own targets on the same frames from the same first to last one
    total = int(round((t[-1] - t[0]) * rate))
    cuts = draw(st.lists(st.integers(1, max(1, total - 1)), max_size=6, unique=True))
    inner = sorted(c for c in cuts if 0 < c < total)
    frames = list(np.diff([0, *inner, total]).astype(int))
    tl, xl = draw(sequences(rate, frames, int(round(t[0] * rate))))
    return Piece(name, f"{name}.R", t, x, rate, "z", "R", Wrist(f"{name}.L", tl, xl))


def _tracks(piece: Piece, two: bool) -> list[Path_]:
    own = (piece.times, piece.coords[:, :3])
    if not two:
        return [own]
    assert piece.partner is not None
    return [own, (piece.partner.times, piece.partner.coords[:, :3])]


def reference(ps: list[Piece], two: bool) -> tuple[list[list[Path_]], list[tuple[float, float]]]:
    """Each side's placed pieces and the spans, by the rule in the module docstring."""
    placed: list[list[Path_]] = [[] for _ in range(2 if two else 1)]
    spans: list[tuple[float, float]] = []
    end = 0.0
    for piece in ps:
        tracks = _tracks(piece, two)
        start = float(tracks[0][0][0])
        shift = np.zeros(3)
        if spans:
            ends = np.mean([side[-1][1][-1] for side in placed], axis=0)
            starts = np.mean([c[0] for _, c in tracks], axis=0)
            shift = ends - starts
        for s, (t, c) in enumerate(tracks):
            placed[s].append((t - start + end, c + shift))
        spans.append((end, end + float(tracks[0][0][-1] - start)))
        end = spans[-1][1]
    return placed, spans


def _scale(ps: list[Piece]) -> float:
    return (
        1.0
        + sum(float(np.abs(p.coords).max()) for p in ps)
        + 3.0 * sum(float(p.times[-1] - p.times[0]) for p in ps)
    )


def _check_composition(comp: Composition, ps: list[Piece], two: bool) -> None:
    placed, spans = reference(ps, two)
    tol = 1e-9 * _scale(ps)
    np.testing.assert_allclose(comp.spans, spans, atol=1e-9)
    for s, side in enumerate(comp.sides):
        t, p = side.times, side.coords
        assert t[0] == 0.0 and np.all(np.diff(t) > 0)
        assert t[-1] == pytest.approx(spans[-1][1], abs=1e-9)
        windows = [j.window for j in side.joins]
        # outside the windows the composed path is the reference path
        probe = np.linspace(0.0, spans[-1][1], 400)
        keep = np.ones_like(probe, dtype=bool)
        for w0, w1 in windows:
            keep &= (probe < w0 - 1e-6) | (probe > w1 + 1e-6)
        got = path_at(t, p, probe[keep])
        for k, (a, b) in enumerate(spans):
            inside = (probe[keep] >= a) & (probe[keep] <= b)
            want = path_at(*placed[s][k], probe[keep][inside])
            np.testing.assert_allclose(got[inside], want, atol=tol)
        for k, j in enumerate(side.joins, start=1):
            prev, after = placed[s][k - 1], placed[s][k]
            w0, w1 = j.window
            assert prev[0][0] < w0 < j.time < w1 < after[0][-1]
            # the window ends lie on the reference paths: continuous in position
            ends = np.array([w0, w1])
            got_ends = path_at(t, p, ends)
            np.testing.assert_allclose(got_ends[0], path_at(*prev, ends[:1])[0], atol=tol)
            np.testing.assert_allclose(got_ends[1], path_at(*after, ends[1:])[0], atol=tol)
            # velocities of the reference paths there: the last kept segment, the first
            v0 = _segment(prev, int(np.searchsorted(prev[0], w0 - 1e-9, side="left") - 1))
            v1 = _segment(after, int(np.searchsorted(after[0], w1 + 1e-9, side="right") - 1))
            p0, p1 = path_at(*prev, np.array([w0]))[0], path_at(*after, np.array([w1]))[0]
            accel = hermite_acceleration(w0, w1, p0, v0, p1, v1)
            assert j.blend_acceleration == pytest.approx(accel, rel=1e-6, abs=1e-9)
            inside = (t >= w0 - 1e-12) & (t <= w1 + 1e-12)
            ti = t[inside]
            np.testing.assert_allclose(p[inside], hermite(ti, w0, w1, p0, v0, p1, v1), atol=tol)
            h = float(np.max(np.diff(ti)))
            assert h == pytest.approx(j.blend_spacing, rel=1e-6)
            # the discrete velocity jumps at every target in the window, ends included
            first, last = int(np.flatnonzero(inside)[0]), int(np.flatnonzero(inside)[-1])
            v = np.diff(p, axis=0) / np.diff(t)[:, None]
            jumps = np.linalg.norm(np.diff(v[first - 1 : last + 1], axis=0), axis=1)
            vel_scale = 1.0 + float(np.abs(v).max())
            assert np.all(jumps <= accel * h * (1 + 1e-6) + 1e-9 * vel_scale / h), (
                jumps,
                accel * h,
            )
            if not j.capped:
                assert accel * j.blend_spacing <= MARGIN * j.clip_dv_p99 * (1 + 1e-9) + 1e-12


def _segment(path: Path_, k: int) -> NDArray[np.float64]:
    t, p = path
    k = int(np.clip(k, 0, len(t) - 2))
    return np.asarray((p[k + 1] - p[k]) / (t[k + 1] - t[k]))


@FAST
@given(st.data())
def test_joins_are_continuous_in_position_and_velocity(data: st.DataObject) -> None:
    two = data.draw(st.booleans())
    ps = data.draw(st.lists(pieces(two), min_size=2, max_size=5))
    comp = compose_pieces(ps)
    assert comp.labels == (("R", "L") if two else ("R",))
    _check_composition(comp, ps, two)


@FAST
@given(st.data())
def test_one_piece_gives_the_piece_back(data: st.DataObject) -> None:
    two = data.draw(st.booleans())
    piece = data.draw(pieces(two))
    comp = compose_pieces([piece])
    for side, (t, c) in zip(comp.sides, _tracks(piece, two), strict=True):
        np.testing.assert_array_equal(side.coords, c)
        np.testing.assert_allclose(side.times, t - piece.times[0], atol=1e-12)
        assert side.joins == ()


@FAST
@given(st.data())
def test_plain_concatenation_is_associative(data: st.DataObject) -> None:
    two = data.draw(st.booleans())
    a, b, c = (data.draw(pieces(two)) for _ in range(3))
    whole = compose_pieces([a, b, c], smooth=False)
    first = compose_pieces([a, b], smooth=False)
    ab_r = first.sides[0]
    partner = None
    if two:
        ab_l = first.sides[1]
        partner = Wrist("ab.L", ab_l.times, ab_l.coords)
    ab = Piece("ab", "ab.R", ab_r.times, ab_r.coords, max(a.rate, b.rate), "z", "R", partner)
    again = compose_pieces([ab, c], smooth=False, rate=whole.rate)
    for x, y in zip(whole.sides, again.sides, strict=True):
        np.testing.assert_allclose(x.times, y.times, atol=1e-9)
        np.testing.assert_allclose(x.coords, y.coords, atol=1e-9 * _scale([a, b, c]))
    # and the plain composition's parts are the placed pieces
    placed, spans = reference([a, b, c], two)
    for s, side in enumerate(whole.sides):
        for k, (start, end) in enumerate(spans):
            tk, pk = placed[s][k]
            inner = tk[(tk > start) & (tk <= end)] if k else tk
            got = path_at(side.times, side.coords, inner)
            np.testing.assert_allclose(got, path_at(tk, pk, inner), atol=1e-9 * _scale([a, b, c]))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_files_read_back_equal(data: st.DataObject) -> None:
    two = data.draw(st.booleans())
    ps = data.draw(st.lists(pieces(two), min_size=1, max_size=3))
    comp = compose_pieces(ps)
    times, samples = grid_samples(comp)
    # C3D readers take a point at (0, 0, 0) (in float32 mm) for a missing one, as mdb's does
    assume(not ((samples * 1000.0).astype(np.float32) == 0.0).all(axis=-1).any())
    with tempfile.TemporaryDirectory() as tmp:
        for suffix, tol in ((".c3d", 2.5e-7), (".csv", 0.0)):
            out = Path(tmp) / f"x{suffix}"
            write(comp, out)
            back = read_capture(out)
            assert back.rate == pytest.approx(comp.rate)
            assert back.positions.shape == samples.shape
            atol = tol * float(np.abs(samples).max()) + 1e-9  # float32 mm; CSV: 1e-6 mm
            np.testing.assert_allclose(back.positions, samples, atol=atol)
            np.testing.assert_allclose(back.times - back.times[0], times, atol=1e-6)
        write(comp, Path(tmp) / "x.json")
        doc = json.loads((Path(tmp) / "x.json").read_text())
    for track, side in zip(doc["tracks"], comp.sides, strict=True):
        np.testing.assert_array_equal(track["target_times"], side.times)
        np.testing.assert_array_equal(track["target_coords"], side.coords)
    assert doc["duration"] == comp.duration and len(doc["joins"]) == len(comp.sides) * (len(ps) - 1)


NAMES = ("walk_fast", "hop.R", "hop.L", "tennis_serve", "sit_down")


@pytest.fixture(scope="module")
def named_store(tmp_path_factory: pytest.TempPathFactory):
    from mdb.store import CaptureInfo, Store, TrackRecord

    path = tmp_path_factory.mktemp("names") / "mdb.sqlite"
    with Store(path) as s:
        for stem in ("walk_fast", "hop", "tennis_serve", "sit_down"):
            suffixes = (".R", ".L") if stem == "hop" else ("",)
            samples = np.column_stack([np.linspace(0, 1, 20)] * 3)
            tracks = [
                TrackRecord(sfx, ("RWR",), 0, 100.0, 0.0, samples, np.zeros(20, bool),
                            np.array([0, 7, 19]), 0.85, None, 0, 0.0, "test")
                for sfx in suffixes
            ]  # fmt: skip
            info = CaptureInfo(f"/x/{stem}.c3d", stem, 1, "c3d", 100.0, 20, 1, "m")
            s.write_capture(info, stem, tracks)
    return path


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(NAMES), data=st.data())
def test_an_unknown_name_suggests_close_names(
    named_store: Path, name: str, data: st.DataObject
) -> None:
    from mdb.store import Store

    at = data.draw(st.integers(0, len(name) - 1))
    letter = data.draw(st.sampled_from("abcdefghijklmnopqrstuvwxyz_"))
    edit = data.draw(st.sampled_from(("delete", "replace", "insert")))
    typo = {
        "delete": name[:at] + name[at + 1 :],
        "replace": name[:at] + letter + name[at + 1 :],
        "insert": name[:at] + letter + name[at:],
    }[edit]
    assume(typo not in NAMES and typo != "hop" and not typo.startswith("hop."))
    with Store(named_store) as s, pytest.raises(UnknownClipError) as err:
        compose_items(s, ["walk_fast", typo])
    message = str(err.value)
    assert message.startswith(f"no clip {typo!r}; did you mean ")
    assert name in message.split("did you mean ", 1)[1].rstrip("?").split(", ")


def test_property_bounds_are_not_vacuous() -> None:
    """The velocity bound is tight: a join of two straight, perpendicular pieces has jumps
    that reach ``A * h`` inside the window (and the naive join's jump is the whole corner)."""
    t = np.arange(0.0, 1.0001, 0.05)
    a = Piece("a", "a", t, np.column_stack([t, 0 * t, 0 * t]), 20.0)
    b = Piece("b", "b", t, np.column_stack([0 * t, t, 0 * t]), 20.0)
    comp = compose_pieces([a, b])
    j = comp.joins[0]
    v = np.diff(comp.coords, axis=0) / np.diff(comp.times)[:, None]
    jumps = np.linalg.norm(np.diff(v, axis=0), axis=1)
    assert jumps.max() == pytest.approx(j.blend_acceleration * j.blend_spacing, rel=1e-6)
    assert compose_pieces([a, b], smooth=False).joins[0].corner == pytest.approx(math.sqrt(2))
