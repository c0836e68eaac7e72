"""The composer: continuity at the joins, identity on one clip, files, the store, the CLI."""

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
from mdb.cli import main
from mdb.compose import Piece, compose, compose_pieces, frame_derivatives
from mdb.compose.output import on_grid, save, write
from mdb.errors import InvalidInputError, UnknownClipError
from mdb.ingest import IngestOptions, ingest
from mdb.store import Store

ROOT = Path(__file__).resolve().parents[2]
SCHEMA = json.loads((ROOT / "schemas" / "compose.schema.json").read_text())


def _wave(rate: float, seconds: float, phase: float, step: int) -> Piece:
    """Targets every ``step`` frames of a smooth 3-D curve."""
    t = np.arange(0.0, seconds, 1.0 / rate)[::step]
    x = np.column_stack([0.3 * np.sin(2 * t + phase), 0.2 * np.cos(3 * t), 0.1 * t])
    return Piece(f"w{phase}", f"w{phase}", t, x + [1.0, 2.0, phase], rate)


@pytest.fixture(scope="module")
def db(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    folder = tmp_path_factory.mktemp("captures")
    for name in ("131_01.bvh", "131_03.bvh", "gait.c3d", "tennis_serve.c3d"):
        shutil.copy(ROOT / "examples" / "captures" / name, folder / name)
    path = folder / "mdb.sqlite"
    with Store(path) as s:
        ingest(s, [folder], IngestOptions(workers=1))
    yield path


def test_one_clip_gives_the_clip_back() -> None:
    piece = _wave(100.0, 3.0, 0.5, 7)
    comp = compose_pieces([piece])
    np.testing.assert_array_equal(comp.coords, piece.coords)
    np.testing.assert_allclose(comp.times, piece.times - piece.times[0], atol=1e-12)
    assert comp.joins == ()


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
    for j, jn in zip(comp.joins, naive.joins, strict=True):
        assert j.gap_after < 1e-12 and j.gap_before > 0.5
        # the finite-difference velocity changes around the join are the clips' own size
        assert d.dv_within(j.window[0], j.window[1]) <= own
        assert j.velocity_jump_after <= j.clip_dv_p99
        assert j.velocity_jump_after < jn.velocity_jump_before
        # and the position is continuous: no step larger than the speed allows
        p = on_grid(comp)[1]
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


def test_store_items_like_and_parts(db: Path) -> None:
    from mdb.query import query

    with Store(db) as s:
        nearest = query(s, "131_01", k=1).results[0].name
        comp = compose(s, ["131_01", "like:131_01", "tennis_serve:1-3"])
        assert comp.clips == ("131_01", nearest, "tennis_serve")
        assert comp.spans[2][1] - comp.spans[2][0] == pytest.approx(2.0)
        with pytest.raises(UnknownClipError, match="did you mean"):
            compose(s, ["131_0"])


def test_files_round_trip(db: Path, tmp_path: Path) -> None:
    with Store(db) as s:
        comp = compose(s, ["gait", "like:131_03", "gait"])
    _, samples, _ = on_grid(comp)
    for suffix in (".c3d", ".csv"):
        write(comp, tmp_path / f"out{suffix}")
        back = read_capture(tmp_path / f"out{suffix}")
        assert back.rate == pytest.approx(comp.rate)
        np.testing.assert_allclose(back.positions[:, 0, :], samples, atol=2e-6)  # float32 mm
    write(comp, tmp_path / "out.json")
    data = json.loads((tmp_path / "out.json").read_text())
    jsonschema.validate(data, SCHEMA)
    np.testing.assert_allclose(data["target_coords"], comp.coords)
    with pytest.raises(InvalidInputError, match="unknown output format"):
        write(comp, tmp_path / "out.txt")


def test_save_stores_a_queryable_clip(db: Path, tmp_path: Path) -> None:
    path = tmp_path / "copy.sqlite"
    shutil.copy(db, path)
    with Store(path) as s:
        comp = compose(s, ["131_01", "131_03"])
        clip = save(s, comp, "walk2")
        assert clip.path == "composed:walk2"
        data = s.clip_data("walk2")
        t, targets = s.targets_of("walk2")
        assert len(targets) >= len(comp.coords) - 2
        np.testing.assert_allclose(data.samples[data.target_frames], targets, atol=1e-6)
        from mdb.query import query

        assert query(s, "walk2", k=1).results


def test_cli(db: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    result = runner.invoke(main, ["--db", str(db), "compose", "131_01", "131_03", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    jsonschema.validate(report, SCHEMA)
    assert {"duration", "targets", "joins"} <= set(report)
    result = runner.invoke(main, ["--db", str(db), "compose", "131_01", "gaitt"])
    assert result.exit_code == 1
    assert result.output.strip().splitlines() == ["Error: no clip 'gaitt'; did you mean gait?"]
    plot = tmp_path / "c.png"
    result = runner.invoke(main, ["--db", str(db), "compose", "gait", "gait", "--plot", str(plot)])
    assert result.exit_code == 0, result.output
    assert plot.stat().st_size > 0 and "join 1" in result.output
