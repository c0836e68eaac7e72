"""The composer: continuity at the joins, identity on one clip, files, the store, the CLI;
one wrist and both wrists."""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterator
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from click.testing import CliRunner

from mdb.capture import read_capture
from mdb.capture.effectors import extract_tracks
from mdb.cli import main
from mdb.compose import Piece, Wrist, compose_items, compose_pieces, frame_derivatives
from mdb.compose.output import grid_samples, on_grid, save, write
from mdb.errors import InvalidInputError, UnknownClipError
from mdb.ingest import IngestOptions, ingest
from mdb.items import Item, parse_item
from mdb.store import Store
from mdb.targets import path_at


def parsed(texts: list[str]) -> list[Item]:
    """Items from their text forms, as the CLI reads them."""
    return [parse_item(t) for t in texts]


ROOT = Path(__file__).resolve().parents[2]
SCHEMA = json.loads((ROOT / "schemas" / "compose.schema.json").read_text())
EXAMPLES = ROOT / "examples" / "captures"


def _wave(rate: float, seconds: float, phase: float, step: int) -> Piece:
    """Targets every ``step`` frames of a smooth 3-D curve."""
    t = np.arange(0.0, seconds, 1.0 / rate)[::step]
    x = np.column_stack([0.3 * np.sin(2 * t + phase), 0.2 * np.cos(3 * t), 0.1 * t])
    return Piece(f"w{phase}", f"w{phase}", t, x + [1.0, 2.0, phase], rate)


def _pair(rate: float, seconds: float, phase: float, offset: list[float]) -> Piece:
    """A two-wrist piece: the right wrist a wave, the left the same wave turned and moved."""
    right = _wave(rate, seconds, phase, 5)
    t = right.times[::2] if len(right.times) > 4 else right.times
    left = np.column_stack([0.2 * np.cos(2 * t + phase), 0.1 * np.sin(4 * t), 0.05 * t])
    return Piece(
        right.item, f"{right.clip}.R", right.times, right.coords, rate, "z", "R",
        Wrist(f"{right.clip}.L", t, left + right.coords[0] + offset),
    )  # fmt: skip


def _ingest(folder: Path, names: tuple[str, ...], effector: str, path: Path) -> None:
    for name in names:
        shutil.copy(EXAMPLES / name, folder / name)
    with Store(path) as s:
        ingest(s, [folder / n for n in names], IngestOptions(workers=1, effector=effector))


@pytest.fixture(scope="module")
def db(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The sample captures, right wrist only."""
    folder = tmp_path_factory.mktemp("captures")
    path = folder / "mdb.sqlite"
    _ingest(folder, ("131_01.bvh", "131_03.bvh", "gait.c3d", "tennis_serve.c3d"), "right", path)
    yield path


@pytest.fixture(scope="module")
def both_db(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """131_01, 131_03, gait and tennis_serve with both wrists; pig_motion right only."""
    folder = tmp_path_factory.mktemp("both")
    path = folder / "mdb.sqlite"
    _ingest(folder, ("131_01.bvh", "131_03.bvh", "gait.c3d", "tennis_serve.c3d"), "both", path)
    _ingest(folder, ("pig_motion.c3d",), "right", path)
    yield path


def test_one_clip_gives_the_clip_back() -> None:
    piece = _wave(100.0, 3.0, 0.5, 7)
    comp = compose_pieces([piece])
    np.testing.assert_array_equal(comp.coords, piece.coords)
    np.testing.assert_allclose(comp.times, piece.times - piece.times[0], atol=1e-12)
    assert comp.joins == () and comp.labels == ("R",) and comp.placement == "wrist"


def test_joins_are_continuous_in_position_and_velocity() -> None:
    pieces = [_wave(100.0, 3.0, 0.0, 6), _wave(120.0, 2.5, 1.0, 8), _wave(50.0, 3.0, 2.0, 3)]
    comp = compose_pieces(pieces)
    naive = compose_pieces(pieces, smooth=False)
    assert len(comp.joins) == 2
    for piece, (start, end) in zip(pieces, comp.spans, strict=True):
        # each piece is translated only: its shape is kept outside the join windows
        assert end - start == pytest.approx(piece.times[-1] - piece.times[0])
    d = frame_derivatives(comp.times, comp.coords, comp.rate)
    own = max(np.percentile(frame_derivatives(p.times, p.coords, comp.rate).dv, 99) for p in pieces)
    p = on_grid(comp)[1]
    for j, jn in zip(comp.joins, naive.joins, strict=True):
        assert j.gap_after < 1e-12 and j.gap_before > 0.5
        # the finite-difference velocity changes around the join are the clips' own size
        assert d.dv_within(j.window[0], j.window[1]) <= own
        assert j.velocity_jump_after <= j.clip_dv_p99
        assert j.velocity_jump_after < jn.velocity_jump_before
        assert j.blend_acceleration * j.blend_spacing <= 0.5 * j.clip_dv_p99 or j.capped
    # and the position is continuous: no step larger than the speed allows
    assert np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) < 0.05


def test_rotate_continues_the_heading() -> None:
    a = Piece("a", "a", np.array([0.0, 1.0, 2.0]), np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]]))
    b = Piece("b", "b", np.array([0.0, 1.0, 2.0]), np.array([[0, 0, 0], [0, 1, 0], [0, 2, 0.0]]))
    comp = compose_pieces([a, b], rotate=True, smooth=False)
    np.testing.assert_allclose(comp.coords[-1], [4.0, 0.0, 0.0], atol=1e-12)
    assert comp.joins[0].rotation == pytest.approx(-90.0)


def test_bad_input_is_an_error() -> None:
    with pytest.raises(InvalidInputError):
        compose_pieces([])
    with pytest.raises(InvalidInputError, match="at least 2 targets"):
        compose_pieces([Piece("x", "x", np.zeros(1), np.zeros((1, 3)))])
    bad = Wrist("x.L", np.array([0.0, 0.0]), np.zeros((2, 3)))
    with pytest.raises(InvalidInputError, match=r"x \(x.L\): target times must increase"):
        compose_pieces([Piece("x", "x.R", np.array([0.0, 1.0]), np.zeros((2, 3)), partner=bad)])
    late = Wrist("x.L", np.array([2.0, 3.0]), np.zeros((2, 3)))
    with pytest.raises(InvalidInputError, match="share no time span"):
        compose_pieces([Piece("x", "x.R", np.array([0.0, 1.0]), np.zeros((2, 3)), partner=late)])


def test_two_wrists_move_together_and_each_join_is_blended() -> None:
    pieces = [_pair(100.0, 3.0, 0.0, [0.0, 0.4, 0.0]), _pair(120.0, 2.5, 1.0, [0.1, 0.2, 0.1])]
    comp = compose_pieces(pieces)
    assert comp.labels == ("R", "L") and comp.placement == "midpoint"
    naive = compose_pieces(pieces, smooth=False)
    # the second piece is moved rigidly: outside the windows both wrists keep their offset
    second = pieces[1]
    assert second.partner is not None
    late = naive.spans[1][0] + 1.0  # one second into the second piece, both on one clock
    stored = path_at(second.partner.times, second.partner.coords, np.array([1.0])) - path_at(
        second.times, second.coords, np.array([1.0])
    )
    composed = path_at(*naive.path("L"), np.array([late])) - path_at(
        *naive.path("R"), np.array([late])
    )
    np.testing.assert_allclose(composed, stored, atol=1e-12)
    # the midpoint continues: the two residual gaps are equal and opposite
    jr, jl = comp.side("R").joins[0], comp.side("L").joins[0]
    assert jr.gap_after == pytest.approx(jl.gap_after) and jr.gap_after > 0.05
    for j in (jr, jl):
        assert j.window[0] < j.time < j.window[1]
        assert j.velocity_jump_after < j.velocity_jump_before
    # one time base: the same spans, the same frames
    assert comp.side("R").times[-1] == comp.side("L").times[-1] == comp.duration
    times, samples = grid_samples(comp)
    assert samples.shape == (len(times), 2, 3)
    # both=False composes the wrist each piece names
    one = compose_pieces(pieces, both=False)
    assert one.labels == ("R",) and one.notices == ()


def test_mixed_pieces_compose_one_wrist_with_a_notice() -> None:
    pieces = [_pair(100.0, 3.0, 0.0, [0.0, 0.4, 0.0]), _wave(100.0, 2.0, 1.0, 5)]
    comp = compose_pieces(pieces)
    assert comp.labels == ("R",) and comp.clips == ("w0.0.R", "w1.0")
    assert comp.notices == (
        "one wrist composed: w1.0 has a single wrist, so every item gives the wrist it names",
    )
    left = Piece("l", "x.L", pieces[1].times, pieces[1].coords, side="L")
    assert compose_pieces([left, left]).labels == ("L",)


def test_store_items_like_and_parts(db: Path) -> None:
    from mdb.retrieval.query import query

    with Store(db) as s:
        nearest = query(s, "131_01", k=1).results[0].name
        comp = compose_items(s, parsed(["131_01", "like:131_01", "tennis_serve:1-3"]))
        assert comp.clips == ("131_01", nearest, "tennis_serve")
        assert comp.spans[2][1] - comp.spans[2][0] == pytest.approx(2.0)
        with pytest.raises(UnknownClipError, match="did you mean"):
            compose_items(s, parsed(["131_0"]))
        with pytest.raises(InvalidInputError, match=r"gait:0-9: the part .* outside .*\(gait\)"):
            compose_items(s, parsed(["gait:0-9"]))


def test_two_wrist_items(both_db: Path) -> None:
    with Store(both_db) as s:
        for items in (["gait", "131_01.R"], ["gait.L", "131_01"], ["gait:1.5-2.5", "gait.R:2-3"]):
            comp = compose_items(s, parsed(items))
            assert comp.labels == ("R", "L"), items
            assert comp.side("L").clips[0] == "gait.L"
        comp = compose_items(s, parsed(["gait:1.5-2.5", "131_03"]))
        assert comp.spans[0] == pytest.approx((0.0, 1.0))
        # like: on a two-wrist clip is the nearest same-side clip of another two-wrist capture
        comp = compose_items(s, parsed(["131_01", "like:131_01"]))
        assert comp.labels == ("R", "L")
        assert comp.clips[1].endswith(".R") and not comp.clips[1].startswith("131_01")
        # a one-wrist item makes it one wrist, the one each item names
        comp = compose_items(s, parsed(["gait.L", "pig_motion"]))
        assert comp.clips == ("gait.L", "pig_motion") and comp.notices[0].startswith("one wrist")
        # gait keeps the room's frame (its shoulders are missing), pig_motion is in the body's
        assert comp.notices[1].startswith("room-frame pieces among body-frame ones")
        assert compose_items(s, parsed(["gait", "131_01"]), both=False).clips == (
            "gait.R",
            "131_01.R",
        )
        with pytest.raises(UnknownClipError, match="did you mean"):
            compose_items(s, parsed(["gaitt"]))


def test_files_round_trip(db: Path, tmp_path: Path) -> None:
    with Store(db) as s:
        comp = compose_items(s, parsed(["gait", "like:131_03", "gait"]))
    _, samples, _ = on_grid(comp)
    for suffix in (".c3d", ".csv"):
        write(comp, tmp_path / f"out{suffix}")
        back = read_capture(tmp_path / f"out{suffix}")
        assert back.rate == pytest.approx(comp.rate) and back.labels == ("composed",)
        np.testing.assert_allclose(back.positions[:, 0, :], samples, atol=2e-6)  # float32 mm
    write(comp, tmp_path / "out.json")
    data = json.loads((tmp_path / "out.json").read_text())
    jsonschema.validate(data, SCHEMA)
    np.testing.assert_allclose(data["tracks"][0]["target_coords"], comp.coords)
    with pytest.raises(InvalidInputError, match="unknown output format"):
        write(comp, tmp_path / "out.txt")


def test_two_wrist_files_round_trip(both_db: Path, tmp_path: Path) -> None:
    with Store(both_db) as s:
        comp = compose_items(s, parsed(["gait", "131_03:2-4", "gait"]))
    assert comp.labels == ("R", "L")
    _, samples = grid_samples(comp)
    for suffix in (".c3d", ".csv"):
        write(comp, tmp_path / f"two{suffix}")
        back = read_capture(tmp_path / f"two{suffix}")
        assert back.labels == ("composed:RWR", "composed:LWR")
        np.testing.assert_allclose(back.positions, samples, atol=2e-6)
        # and mdb's ingest finds both wrists in it
        tracks = extract_tracks(back, effector="both")
        assert [t.suffix for t in tracks] == [".R", ".L"]
        np.testing.assert_allclose(tracks[1].samples, samples[:, 1], atol=2e-6)
    write(comp, tmp_path / "two.json")
    data = json.loads((tmp_path / "two.json").read_text())
    jsonschema.validate(data, SCHEMA)
    assert [t["side"] for t in data["tracks"]] == ["R", "L"]
    for track, side in zip(data["tracks"], comp.sides, strict=True):
        np.testing.assert_array_equal(track["target_times"], side.times)
        np.testing.assert_array_equal(track["target_coords"], side.coords)
    assert [(j["index"], j["side"]) for j in data["joins"]] == [
        (1, "R"),
        (1, "L"),
        (2, "R"),
        (2, "L"),
    ]


def test_save_stores_a_queryable_clip(db: Path, tmp_path: Path) -> None:
    path = tmp_path / "copy.sqlite"
    shutil.copy(db, path)
    with Store(path) as s:
        comp = compose_items(s, parsed(["131_01", "131_03"]))
        clip = save(s, comp, "walk2")
        assert clip.path == "composed:walk2"
        data = s.clip_data("walk2")
        t, targets = s.targets_of("walk2")
        assert len(targets) >= len(comp.coords) - 2
        np.testing.assert_allclose(data.samples[data.target_frames], targets, atol=1e-6)
        from mdb.retrieval.query import query

        assert query(s, "walk2", k=1).results


def test_save_two_wrists_stores_both(both_db: Path, tmp_path: Path) -> None:
    from mdb.smm import clip_tracks

    path = tmp_path / "copy.sqlite"
    shutil.copy(both_db, path)
    with Store(path) as s:
        comp = compose_items(s, parsed(["gait", "131_03"]))
        clip = save(s, comp, "mix")
        assert clip.name == "mix.R" and {"mix.R", "mix.L"} <= set(s.names())
        for side in comp.sides:
            times, samples, frames = on_grid(comp, side=side.side)
            data = s.clip_data(f"mix.{side.side}")
            np.testing.assert_allclose(data.samples, samples, atol=1e-6)
            np.testing.assert_array_equal(data.target_frames, frames)
        assert [t.side for t in clip_tracks(s, "mix.R")] == ["r", "l"]
        # the stored pair composes as a pair again
        assert compose_items(s, parsed(["mix", "gait"])).labels == ("R", "L")


def test_two_arms_play_the_composition(both_db: Path, tmp_path: Path, monkeypatch) -> None:
    from mdb.compose.figure import play_composition, plot_composition, render_composition

    monkeypatch.setenv("MDB_CACHE", str(tmp_path))
    with Store(both_db) as s:
        comp = compose_items(s, parsed(["gait:1.4-2.2", "gait:2.4-3.2"]))
    result = play_composition(comp, controller="dls")
    assert [a.side for a in result.arms] == ["r", "l"]
    for arm, side in zip(result.arms, comp.sides, strict=True):
        np.testing.assert_allclose(
            arm.target_times, on_grid(comp, side=side.side)[0][on_grid(comp, side=side.side)[2]]
        )
        assert np.isfinite(arm.rms)
    plot_composition(tmp_path / "two.png", comp)
    assert (tmp_path / "two.png").stat().st_size > 0
    report = render_composition(comp, tmp_path / "two.gif", controller="dls")
    assert [a["side"] for a in report["arms"]] == ["r", "l"] and report["frames"] > 0
    jsonschema.validate({**comp.summary(), "video": report}, SCHEMA)


def test_cli(db: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    result = runner.invoke(main, ["--db", str(db), "compose", "131_01", "131_03", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    jsonschema.validate(report, SCHEMA)
    assert {"duration", "targets", "joins"} <= set(report)
    (join,) = report["joins"]
    assert join["trim_before"] > 0 and join["gap_before"] < 0.5 < join["gap_whole"]
    result = runner.invoke(main, ["--db", str(db), "compose", "131_01", "131_03"])
    assert "join 1: cut " in result.output and "(uncut gap 714 mm)" in result.output
    args = ["--db", str(db), "compose", "131_01", "131_03", "--cut", "0", "--json"]
    (join,) = json.loads(runner.invoke(main, args).output)["joins"]
    assert join["trim_before"] == join["trim_after"] == 0 and join["gap_before"] > 0.5
    result = runner.invoke(main, ["--db", str(db), "compose", "131_01", "131_03", "--cut", "-1"])
    assert result.exit_code == 2 and "--cut" in result.output
    from mdb.compose.cuts import CUT_SPAN  # the help states the library's default

    help_text = " ".join(runner.invoke(main, ["compose", "--help"]).output.split())
    assert f"(default {CUT_SPAN:g}; 0: keep the pieces whole)" in help_text
    result = runner.invoke(main, ["--db", str(db), "compose", "131_01", "gaitt"])
    assert result.exit_code == 1
    assert result.output.strip().splitlines() == ["Error: no clip 'gaitt'; did you mean gait?"]
    plot = tmp_path / "c.png"
    result = runner.invoke(main, ["--db", str(db), "compose", "gait", "gait", "--plot", str(plot)])
    assert result.exit_code == 0, result.output
    assert plot.stat().st_size > 0 and "join 1" in result.output


def test_cli_two_wrists(both_db: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    path = tmp_path / "copy.sqlite"
    shutil.copy(both_db, path)
    args = ["--db", str(path), "compose", "gait", "131_01", "--save", "pair", "--json"]
    result = runner.invoke(main, args)
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    jsonschema.validate(report, SCHEMA)
    assert report["sides"] == ["R", "L"] and report["saved"] == ["pair.R", "pair.L"]
    result = runner.invoke(main, ["--db", str(path), "compose", "gait", "pig_motion"])
    assert result.exit_code == 0, result.output
    assert "note: one wrist composed: pig_motion has a single wrist" in result.output
    result = runner.invoke(main, ["--db", str(path), "compose", "gait", "131_01", "--one-wrist"])
    assert result.exit_code == 0 and "(right wrist)" in result.output
    assert "join 1 L" not in result.output
