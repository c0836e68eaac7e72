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
from mdb.ingest import IngestOptions, ingest
from mdb.items import Part, parse_clip
from mdb.retrieval import rerank as rerank_module
from mdb.retrieval.descriptors import stored_options
from mdb.retrieval.index import index_path, load
from mdb.retrieval.query import query, search_targets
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
        result = query(s, Part("tennis_serve", 3, 6), k=3)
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
    assert parse_clip("clip42") == "clip42"
    assert parse_clip("a:b:1.5-3") == Part("a:b", 1.5, 3.0)
    with pytest.raises(InvalidInputError, match="must end after"):
        parse_clip("clip:3-1")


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
        assert stored_options(s).scale is True
        assert query(s, "tennis_serve", k=1).results[0].name == "kinematics_tennis_serve"


def test_prefix_bound_is_exact_and_falls_back(monkeypatch):
    import mdb.retrieval.index as mi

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
    from mdb.retrieval.descriptors import DescriptorOptions
    from mdb.retrieval.index import reindex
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


# -- localisation of a part (mdb.retrieval.localise) ------------------------------------------


def cycles(amplitudes=(0.10, 0.14, 0.18, 0.22, 0.26), period: float = 1.0, rate: float = 100.0):
    """A repeated motion whose cycles differ only in size (continuous: every coordinate is
    back at its start at the end of a cycle): ``(times, positions)``."""
    t = np.arange(int(len(amplitudes) * period * rate) + 1) / rate
    amp = np.asarray(amplitudes)[np.minimum((t / period).astype(int), len(amplitudes) - 1)]
    w = 2 * np.pi * t / period
    X = np.column_stack([amp * np.sin(w), 0.5 * amp * np.sin(2 * w), 1.05 - 0.05 * np.cos(w)])
    return t, X


def warped_excerpt(t, X, start, end, *, tempo=1.1, warp=0.15, noise=1e-3, seed=0):
    """``[start, end]`` of the path, played at ``tempo`` with a smooth monotone warp, noised,
    then compressed by DPPLA like an ingested clip: target times (from 0) and positions."""
    from mdb.targets import path_at

    rng = np.random.default_rng(seed)
    m = int(round((end - start) / tempo * 100))
    x = np.linspace(0.0, 1.0, m)
    tau = start + (end - start) * (x + warp * np.sin(2 * np.pi * x) / (2 * np.pi))
    Y = path_at(t, X, tau) + rng.normal(scale=noise, size=(m, 3))
    a = approximate(Y, rate=0.85)
    return a.indices / 100.0, a.points


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_localise_finds_the_right_cycle_translation_invariant():
    from mdb.retrieval.descriptors import DescriptorOptions
    from mdb.retrieval.localise import localise

    t, X = cycles()
    qt, qc = warped_excerpt(t, X, 2.0, 3.0)  # the third cycle, amplitude 0.18
    options = DescriptorOptions()

    def run(coords):
        # the index's candidate: a wrong cycle; the clip is short, so it is searched whole
        return localise(qt, coords, [("c", 0.0, 1.0)], lambda names: {"c": (t, X)}, options)

    best = run(qc)[0]
    assert best.name == "c"
    assert best.start == pytest.approx(2.0, abs=0.05) and best.end == pytest.approx(3.0, abs=0.05)
    # RMS metres: mostly the query's DPPLA polygon (~14 targets a cycle) against the dense path
    assert best.distance < 0.012
    moved = run(qc + [0.7, -1.2, 0.4])[0]
    assert (moved.start, moved.end) == (best.start, best.end)
    assert moved.distance == pytest.approx(best.distance, abs=1e-9)
    # the neighbouring cycles are the next best places, clearly further
    others = [p for p in run(qc)[1:] if p.name == "c"]
    assert others and min(p.distance for p in others) > 3 * best.distance


def test_localise_in_a_long_clip_searches_around_the_candidates():
    from mdb.retrieval.descriptors import DescriptorOptions
    from mdb.retrieval.localise import WHOLE_CLIP_WINDOWS, localise

    amplitudes = 0.1 + 0.2 * np.random.default_rng(3).random(150)
    t, X = cycles(tuple(amplitudes))  # 150 s: too long to search whole for a 1 s part
    assert WHOLE_CLIP_WINDOWS < 150 / 0.1 * 5  # coarse windows of the whole clip
    qt, qc = warped_excerpt(t, X, 97.0, 98.0, tempo=0.9, seed=1)
    options = DescriptorOptions()
    # the index's segments (2 s windows) overlapping the part, and one far away
    spans = [("c", 10.0, 12.0), ("c", 96.5, 98.5)]
    got = localise(qt, qc, spans, lambda names: {"c": (t, X)}, options)
    assert got[0].start == pytest.approx(97.0, abs=0.05)
    assert got[0].end == pytest.approx(98.0, abs=0.05)
    # the far candidate alone: the part is not found there (only a cycle of similar size)
    far = localise(qt, qc, [("c", 10.0, 12.0)], lambda names: {"c": (t, X)}, options)
    assert not 96.5 < far[0].start < 97.5
    assert far[0].distance > got[0].distance


@pytest.mark.parametrize("rotation", [False, True])
def test_localise_respects_the_rotation_option(rotation):
    from mdb.retrieval.descriptors import DescriptorOptions
    from mdb.retrieval.localise import localise

    t, X = cycles()
    qt, qc = warped_excerpt(t, X, 1.0, 2.0, seed=2)
    turned = (qc - qc.mean(axis=0)) @ rot_z(1.9).T + qc.mean(axis=0)
    options = DescriptorOptions(rotation=rotation, vertical="z")
    straight = localise(qt, qc, [("c", 0.0, 1.0)], lambda names: {"c": (t, X)}, options)[0]
    best = localise(qt, turned, [("c", 0.0, 1.0)], lambda names: {"c": (t, X)}, options)[0]
    if rotation:
        assert best.start == pytest.approx(1.0, abs=0.05)
        assert best.end == pytest.approx(2.0, abs=0.05)
        assert best.distance == pytest.approx(straight.distance, abs=2e-4)
    else:  # heading counts: the turned part is far from every window
        assert best.distance > 10 * straight.distance


def test_part_query_places_a_repeated_motion_end_to_end(tmp_path):
    """Through the index: a cycle of a repeated motion among distractor clips."""
    from mdb.datasets import gesture
    from tests.reliability.conftest import write_csv

    folder = tmp_path / "c"
    folder.mkdir()
    t, X = cycles((0.10, 0.13, 0.16, 0.19, 0.22, 0.25, 0.28, 0.31))
    write_csv(folder / "cycles.csv", X)
    for i, kind in enumerate(("circle", "figure8", "zigzag", "reach", "spiral")):
        write_csv(folder / f"{kind}.csv", gesture(kind, n=500, size=0.3, seed=i) + [0, 0, 1])
    with Store(tmp_path / "db.sqlite") as s:
        ingest(s, [folder], IngestOptions(workers=1))
        qt, qc = warped_excerpt(t, X, 4.0, 6.0, tempo=0.85, seed=4)
        matches, _ = search_targets(s, qt, qc + [1.5, 0.2, -0.3], part=True, k=3)
    assert matches[0].name == "cycles"
    assert matches[0].start == pytest.approx(4.0, abs=0.05)
    assert matches[0].end == pytest.approx(6.0, abs=0.05)
    assert [m.rank for m in matches] == [1, 2, 3]
    assert [m.distance for m in matches] == sorted(m.distance for m in matches)


def test_part_query_finds_the_right_serve_of_the_tennis_take(db):
    """Real data: a warped, noised, moved excerpt of one serve of the take lands on that
    serve, not on the next one (the 38-clip evaluation once placed this span on 18.14-19.28;
    in this smaller database the old refinement found it too, so this guards, not proves)."""
    with Store(db) as s:
        t, X = s.targets_of("tennis_serve")
        qt, qc = warped_excerpt(t, X[:, :3], 14.45, 15.62, tempo=1.1, warp=0.2, seed=5)
        matches, _ = search_targets(s, qt, qc + [0.6, -0.8, 0.2], part=True, k=3)
    best = matches[0]
    assert best.name in ("tennis_serve", "kinematics_tennis_serve")
    assert best.start == pytest.approx(14.45, abs=0.1) and best.end == pytest.approx(15.62, abs=0.1)


def test_copies_of_one_capture_come_back_once(db):
    """The serve as C3D and as kineticstoolkit's CSV: the same frames, one result."""
    with Store(db) as s:
        times, coords = s.targets_of("tennis_serve")
        matches, _ = search_targets(s, times, coords, k=3)
        part, _ = search_targets(s, *_part(s, "tennis_serve", 3.0, 6.0), part=True, k=3)
    first = matches[0]
    assert {first.name, *first.copies} == {"tennis_serve", "kinematics_tennis_serve"}
    assert all(m.name not in first.copies for m in matches[1:])
    assert {part[0].name, *part[0].copies} == {"tennis_serve", "kinematics_tennis_serve"}
    # overlapping hits of one clip are merged: no later hit overlaps a better one there
    for i, a in enumerate(part):
        for b in part[i + 1 :]:
            if b.name in (a.name, *a.copies):
                assert b.start >= a.end or b.end <= a.start


def test_copies_are_in_the_json(db):
    with Store(db) as s:
        result = query(s, "131_01", k=5)
    body = result.to_json()
    schema = json.loads((ROOT / "schemas" / "query.schema.json").read_text())
    jsonschema.validate(body, schema)
    pair = [r for r in body["results"] if r["name"] in ("tennis_serve", "kinematics_tennis_serve")]
    assert len(pair) == 1 and len(pair[0]["copies"]) == 1


def _part(s, name, start, end):
    from mdb.targets import excerpt

    return excerpt(*s.targets_of(name), start, end)


def test_cli_lists_copies_after_the_result(db, runner):
    out = runner.invoke(main, ["--db", str(db), "query", "--like", "131_01", "-k", "5"])
    assert out.exit_code == 0, out.output
    line = [ln for ln in out.output.splitlines() if "tennis_serve" in ln]
    assert len(line) == 1 and "(copies: " in line[0]
    none = runner.invoke(main, ["--db", str(db), "query", "--like", "131_01", "--rerank", "none"])
    assert none.exit_code == 0, none.output


def test_rerank_paths_are_stored_and_old_rows_fall_back(db, tmp_path, monkeypatch):
    """Clip descriptors carry their re-rank path (schema 6); a database whose rows lack it
    (stored before) gives the same results by reading targets, `mdb check` says how to add
    the paths, and `mdb reindex` adds them."""
    from mdb.check import check
    from mdb.retrieval.descriptors import span_path
    from mdb.retrieval.index import reindex

    path = fresh(db, tmp_path)
    with Store(path) as s:
        rows = s.conn.execute(
            "SELECT t.name, d.start, d.end, d.path FROM descriptors d "
            "JOIN tracks t ON t.id = d.track_id WHERE d.kind = 'clip'"
        ).fetchall()
        assert rows and all(r[3] is not None for r in rows)
        name, start, end, blob = rows[0]
        times, coords = s.targets_of(name)
        np.testing.assert_allclose(
            np.frombuffer(blob, "<f4").reshape(-1, 3), span_path(times, coords, start, end)
        )
        names = sorted(r[0] for r in rows)[:6]
        reads: list[int] = []
        many = s.targets_many
        monkeypatch.setattr(s, "targets_many", lambda ns: reads.append(len(ns)) or many(ns))
        monkeypatch.setattr(rerank_module, "CACHE", rerank_module.PathCache())
        want = {n: query(s, n, k=4).to_json()["results"] for n in names}
        assert reads == []  # every candidate's path came with its descriptor row
        assert not any("re-rank path" in n for n in check(s).notes)
        s.conn.execute("UPDATE descriptors SET path = NULL")
        assert any("re-rank path" in n and "mdb reindex" in n for n in check(s).notes)
        monkeypatch.setattr(rerank_module, "CACHE", rerank_module.PathCache())
        for n in names:
            got = query(s, n, k=4).to_json()["results"]
            assert [r["name"] for r in got] == [r["name"] for r in want[n]], n
            np.testing.assert_allclose(
                [r["distance"] for r in got], [r["distance"] for r in want[n]], rtol=1e-5
            )
        assert reads and sum(reads) >= len(names)  # read from the targets instead
        reindex(s)
        assert not any("re-rank path" in n for n in check(s).notes)
        # paths of another length (32 points, stored before 2026-12-22) are not used either
        s.conn.execute("UPDATE descriptors SET path = substr(path, 1, 32 * 12) WHERE kind = 'clip'")
        assert any("another length" in n and "mdb reindex" in n for n in check(s).notes)
        reads.clear()
        monkeypatch.setattr(rerank_module, "CACHE", rerank_module.PathCache())
        for n in names:
            got = query(s, n, k=4).to_json()["results"]
            assert [r["name"] for r in got] == [r["name"] for r in want[n]], n
        assert reads  # read from the targets
        reindex(s)
        assert not any("re-rank path" in n for n in check(s).notes)
        blobs = s.conn.execute("SELECT path FROM descriptors WHERE kind = 'clip'").fetchall()
        assert all(b[0] is not None for b in blobs)


def test_a_still_query_keeps_the_index_order(tmp_path):
    """Still probes (noise on a held pose) are told apart by duration in the index; DTW over
    their noise would rank a perfectly constant clip first, so the re-rank leaves them be."""
    from mdb.datasets import gesture
    from mdb.retrieval.rerank import is_still
    from tests.reliability.conftest import write_csv

    rng = np.random.default_rng(7)
    folder = tmp_path / "still"
    folder.mkdir()
    held = np.array([0.2, -0.1, 1.1])
    for i in range(3):  # 2 s probes at 100 Hz, 0.3 mm of noise
        write_csv(folder / f"probe{i}.csv", held + rng.normal(scale=3e-4, size=(200, 3)))
    write_csv(folder / "constant.csv", np.tile(held, (1000, 1)))  # 10 s, exactly still
    write_csv(folder / "circle.csv", gesture("circle", n=300, seed=1))
    with Store(tmp_path / "db.sqlite") as s:
        ingest(s, [folder], IngestOptions(workers=1))
        assert is_still(s.targets_of("probe0").coords)
        assert not is_still(s.targets_of("circle").coords)
        from mdb.retrieval.rerank import rerank_distances

        t, c = s.targets_of("probe0")
        cands = [(n, *s.targets_of(n)[0][[0, -1]]) for n in ("probe1", "probe2", "constant")]
        d = rerank_distances(t, c, cands, s.targets_many, stored_options(s), keep=3)
        assert d[2] < min(d[:2])  # DTW alone: the constant clip is "nearest"
        plain = query(s, "probe0", k=3, rerank=None).results
        again = query(s, "probe0", k=3, rerank="dtw").results
        assert [m.name for m in again] == [m.name for m in plain]
        assert {m.name for m in plain[:2]} == {"probe1", "probe2"}


def test_whole_clip_rerank_scores_more_candidates_than_parts(db, monkeypatch):
    """The whole-clip re-rank takes at least RERANK_CANDIDATES of the index's nearest (its
    order is a coarse filter); part queries fetch what they did before, and without the
    re-rank a whole-clip query fetches only what its results need."""
    from mdb.retrieval import index as mindex
    from mdb.retrieval import query as mquery

    fetched: list[int] = []
    search = mindex.search
    monkeypatch.setattr(
        mindex, "search", lambda loaded, q, k: fetched.append(k) or search(loaded, q, k)
    )
    with Store(db) as s:
        name = s.names()[0]
        query(s, name, k=4)
        assert fetched == [mquery.RERANK_CANDIDATES]
        fetched.clear()
        query(s, name, k=4, rerank=None)
        assert fetched == [2 * 4 + 1]
        fetched.clear()
        times, _ = s.targets_of(name)
        start = float(times[0])
        query(s, Part(name, start, start + min(1.0, float(times[-1]) - start)), k=4)
        assert fetched[0] == mquery.PART_FETCH == 50  # its own search; sub-windows may follow
        assert set(fetched[1:]) <= {mquery.SUB_FETCH}
