"""The index beside the database and the retrieval built on it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from mdb import InvalidInputError, UnknownClipError
from mdb.cli import main
from mdb.dppla import approximate
from mdb.index import index_path, load
from mdb.ingest import IngestOptions, ingest
from mdb.query import parse_item, query, search_targets
from mdb.store import Store
from tests.conftest import ROOT


@pytest.fixture(scope="module")
def db(tmp_path_factory, examples, corpus) -> Path:
    """The sample captures plus a byte-different copy of one (a near-duplicate)."""
    folder = tmp_path_factory.mktemp("q")
    captures = folder / "captures"
    shutil.copytree(examples, captures, ignore=shutil.ignore_patterns("*.txt", "*.md"))
    # the serve again, as the CSV kineticstoolkit also ships: distinct bytes, same motion
    shutil.copy(corpus / "kineticstoolkit" / "kinematics_tennis_serve.csv", captures)
    path = folder / "db.sqlite"
    with Store(path) as s:
        ingest(s, [captures], IngestOptions(workers=1))
    return path


def fresh(db: Path, tmp_path: Path) -> Path:
    """A private copy of the module's database (tests that damage the index files)."""
    for f in db.parent.glob(db.name + "*"):
        shutil.copy(f, tmp_path / f.name)
    return tmp_path / db.name


def test_near_duplicate_ranks_first_and_query_clip_is_left_out(db):
    with Store(db) as s:
        result = query(s, "tennis_serve", k=3)
    assert [m.rank for m in result.results] == [1, 2, 3]
    assert result.results[0].name == "kinematics_tennis_serve"
    assert result.results[0].distance < 1e-3
    assert all(m.name != "tennis_serve" for m in result.results)
    assert result.rebuilt == []  # ingest left the index current


def test_part_query_finds_the_same_span_in_the_copy(db):
    with Store(db) as s:
        result = query(s, "tennis_serve:3-6", k=3)
    best = result.results[0]
    assert best.name == "kinematics_tennis_serve"
    assert best.start == pytest.approx(3.0, abs=0.05) and best.end == pytest.approx(6.0, abs=0.05)


def test_excerpt_not_in_the_database_finds_source_and_place(db):
    with Store(db) as s:
        data = s.clip_data("131_03")
        rng = np.random.default_rng(0)
        sl = slice(240, 480)  # 2 s at 120 Hz
        X = data.samples[sl] + [0.5, -0.2, 0.1] + rng.normal(scale=1e-3, size=(240, 3))
        a = approximate(X, rate=0.85)
        times = data.times[sl][0] + a.indices / 120.0
        matches, _ = search_targets(s, times, a.points, part=True, k=3)
    assert matches[0].name == "131_03"
    assert matches[0].start == pytest.approx(data.times[240], abs=0.1)


def test_dtw_rerank_keeps_the_duplicate_first(db):
    with Store(db) as s:
        result = query(s, "tennis_serve", k=3, rerank="dtw")
    assert result.results[0].name == "kinematics_tennis_serve"
    assert result.results[0].distance < 1e-3
    assert [m.distance for m in result.results] == sorted(m.distance for m in result.results)


@pytest.mark.parametrize(
    "damage", ["delete", "truncate", "garbage", "stale-sidecar", "delete-sidecar"]
)
def test_damaged_index_is_rebuilt_and_says_so(db, tmp_path, damage):
    path = fresh(db, tmp_path)
    idx = index_path(path, "clip")
    side = idx.with_suffix(".faiss.json")
    if damage == "delete":
        idx.unlink()
    elif damage == "truncate":
        idx.write_bytes(idx.read_bytes()[:100])
    elif damage == "garbage":
        idx.write_bytes(b"\x00" * 4096)
    elif damage == "stale-sidecar":
        meta = json.loads(side.read_text())
        side.write_text(json.dumps({**meta, "generation": meta["generation"] - 1}))
    else:
        side.unlink()
    with Store(path) as s:
        result = query(s, "tennis_serve", k=1)
        assert result.results[0].name == "kinematics_tennis_serve"
        assert len(result.rebuilt) == 1 and result.rebuilt[0].startswith("clip index: ")
        again = query(s, "tennis_serve", k=1)
        assert again.rebuilt == []  # the rebuilt file is current


def test_removal_changes_the_generation_and_the_index_follows(db, tmp_path, runner):
    path = fresh(db, tmp_path)
    with Store(path) as s:
        before = s.generation()
    assert runner.invoke(main, ["--db", str(path), "rm", "kinematics_tennis_serve"]).exit_code == 0
    with Store(path) as s:
        assert s.generation() != before
        assert load(s, "clip").rebuilt is None  # rm refreshed the file
        result = query(s, "tennis_serve", k=10)
        assert "kinematics_tennis_serve" not in [m.name for m in result.results]


def test_unknown_clip_suggests_names(db):
    with Store(db) as s, pytest.raises(UnknownClipError, match="did you mean tennis_serve"):
        query(s, "tennis_serv")


def test_parse_item():
    assert parse_item("clip42") == ("clip42", None, None)
    assert parse_item("a:b:1.5-3") == ("a:b", 1.5, 3.0)
    with pytest.raises(InvalidInputError, match="must end after"):
        parse_item("clip:3-1")


def test_cli_query_json_matches_schema(db, runner):
    result = runner.invoke(main, ["--db", str(db), "query", "--like", "gait", "-k", "2", "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.output)
    jsonschema.validate(out, json.loads((ROOT / "schemas" / "query.schema.json").read_text()))
    assert out["query"] == "gait" and len(out["results"]) == 2


def test_cli_query_file_and_usage_errors(db, runner, examples):
    result = runner.invoke(
        main, ["--db", str(db), "query", "--file", str(examples / "gait.c3d"), "-k", "1"]
    )
    assert result.exit_code == 0, result.output
    assert result.output.splitlines()[1].split()[-1] == "gait"  # the stored copy itself
    assert runner.invoke(main, ["--db", str(db), "query"]).exit_code == 2
    bad = runner.invoke(main, ["--db", str(db), "query", "--like", "nope"])
    assert bad.exit_code == 1 and bad.output.startswith("Error: no clip 'nope'")


def test_reindex_with_new_options(db, tmp_path, runner):
    path = fresh(db, tmp_path)
    result = runner.invoke(main, ["--db", str(path), "reindex", "--scale"])
    assert result.exit_code == 0, result.output
    assert "clip index: 6 vectors (Flat)" in result.output
    with Store(path) as s:
        assert s.descriptor_options().scale is True
        assert query(s, "tennis_serve", k=1).results[0].name == "kinematics_tennis_serve"


def test_prefix_bound_is_exact_and_falls_back(monkeypatch):
    import mdb.index as mi

    rng = np.random.default_rng(1)
    base = rng.normal(size=(300, 64)).astype(np.float32) * np.linspace(2, 0.05, 64).astype(
        np.float32
    )
    X = base[rng.integers(0, 300, 30_000)] + rng.normal(scale=0.05, size=(30_000, 64)).astype(
        np.float32
    )
    ids = np.arange(30_000, dtype=np.int64) * 7 + 3
    index, factory = mi.build(X, ids)
    loaded = mi.LoadedIndex("clip", index, 0, index.ntotal, factory, None)
    assert loaded.prefix is not None  # above PREFIX_MIN a flat index gets the bound
    queries = base[:40] + rng.normal(scale=0.05, size=(40, 64)).astype(np.float32)
    for k in (1, 10, 50):
        for q in queries:
            d, i = mi.search(loaded, q, k)
            d_flat, i_flat = index.search(q[None], k)
            np.testing.assert_array_equal(np.sort(i[0]), np.sort(i_flat[0]))
            np.testing.assert_allclose(d[0], d_flat[0], rtol=1e-4, atol=1e-5)
    # too few candidates to prove some answers: the full scan answers those, still exact
    monkeypatch.setattr(mi, "PREFIX_CANDIDATES", 1)
    unproven = sum(loaded.prefix.search(q, 1) is None for q in queries)
    assert unproven > 0
    for q in queries:
        assert mi.search(loaded, q, 1)[1][0, 0] == index.search(q[None], 1)[1][0, 0]


def test_dtw_rerank_normalises_as_the_descriptors_do(tmp_path):
    """With rotation-invariant descriptors, re-ranking must not undo the invariance."""
    from mdb.datasets import gesture
    from mdb.descriptors import DescriptorOptions
    from mdb.index import reindex
    from tests.reliability.conftest import write_csv

    folder = tmp_path / "g"
    folder.mkdir()
    for kind in ("circle", "figure8", "zigzag", "reach", "spiral"):
        write_csv(folder / f"{kind}.csv", gesture(kind, n=300, seed=1))
    with Store(tmp_path / "db.sqlite") as s:
        ingest(s, [folder], IngestOptions(workers=1))
        reindex(s, DescriptorOptions(rotation=True, vertical="z"))
        X = gesture("zigzag", n=300, seed=1)
        c, si = np.cos(2.0), np.sin(2.0)
        turned = X @ np.array([[c, -si, 0], [si, c, 0], [0, 0, 1]]).T
        a = approximate(turned, rate=0.85)
        times = a.indices / 100.0
        for rerank in (None, "dtw"):
            matches, _ = search_targets(s, times, a.points, k=2, rerank=rerank)
            assert matches[0].name == "zigzag", rerank
            assert matches[0].distance < 1e-3


def test_index_of_another_database_is_not_trusted(db, tmp_path):
    """A fresh database beside an old index file of the same name rebuilds, never trusts it."""
    path = fresh(db, tmp_path)
    path.unlink()  # the database goes; its index files stay
    for suffix in ("-wal", "-shm"):
        Path(str(path) + suffix).unlink(missing_ok=True)
    with Store(path) as s:
        loaded = load(s, "clip")
        assert loaded.rebuilt == "index file belongs to another database"
        assert loaded.count == 0
