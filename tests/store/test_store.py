"""The SQLite store: schema, round trips, names, removal."""

from __future__ import annotations

import sqlite3
from pathlib import Path, PurePath

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mdb import StoreError, UnknownClipError
from mdb.store import (
    SCHEMA_VERSION,
    CaptureInfo,
    Namer,
    Store,
    TrackRecord,
    assign_names,
    stem_key,
)
from tests.conftest import ROOT


def track(n: int = 50, suffix: str = "", seed: int = 0) -> TrackRecord:
    rng = np.random.default_rng(seed)
    X = np.cumsum(rng.normal(size=(n, 3)), axis=0) * 1e-3
    idx = np.array([0, 10, 30, n - 1])
    return TrackRecord(
        suffix=suffix,
        points=("RWRA", "RWRB"),
        start_frame=5,
        rate=100.0,
        start_time=0.05,
        samples=X,
        filled=np.zeros(n, bool),
        indices=idx,
        compression=0.85,
        tolerance=None,
        band=20,
        sse=1e-4,
        solver="lagrangian",
    )


def info(path: str = "/data/a.c3d", sha: str = "abc") -> CaptureInfo:
    return CaptureInfo(
        path=path,
        sha256=sha,
        size=10,
        format="c3d",
        rate=100.0,
        frames=60,
        points=2,
        units="mm",
        notes=("guessed",),
    )


def test_schema_files_are_the_packaged_ones():
    packaged = sorted((ROOT / "mdb" / "store").glob("store*.sql"))
    assert len(packaged) == SCHEMA_VERSION
    for path in packaged:
        assert path.read_text() == (ROOT / "schemas" / path.name).read_text(), path.name


def test_the_generation_changes_with_every_write_of_descriptors(store):
    """Once per track's descriptors (schema 7), and on every delete."""
    import dataclasses

    from mdb.retrieval.descriptors import track_descriptors

    tr = track(n=600)
    tr = dataclasses.replace(tr, indices=np.arange(0, 600, 6))
    times = tr.start_time + tr.indices / tr.rate
    descriptors = track_descriptors(times, tr.samples[tr.indices])
    described = dataclasses.replace(tr, descriptors=descriptors)
    assert len(described.descriptors) > 1
    seen = [store.generation()]
    store.write_capture(info(path="/d/a.c3d"), "a", [described])
    seen.append(store.generation())
    store.write_capture(info(path="/d/b.c3d"), "b", [described])
    seen.append(store.generation())
    store.remove("a")
    seen.append(store.generation())
    assert len(set(seen)) == len(seen)


def test_new_store_has_current_version_wal_and_foreign_keys(store):
    assert store.conn.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    assert store.conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert store.conn.execute("PRAGMA foreign_keys").fetchone()[0] == 1


def test_newer_schema_is_refused(tmp_path):
    path = tmp_path / "x.sqlite"
    conn = sqlite3.connect(path)
    conn.execute("PRAGMA user_version = 99")
    conn.close()
    with pytest.raises(StoreError, match="schema version 99 is newer"):
        Store(path)


def test_not_a_database_is_a_store_error(tmp_path):
    path = tmp_path / "junk.sqlite"
    path.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(StoreError, match="not a usable mdb database"):
        Store(path)


def test_round_trip(memory_store):
    tr = track()
    memory_store.write_capture(info(), "a", [tr])
    (clip,) = memory_store.clips()
    assert clip.name == "a" and clip.n_targets == 4 and clip.points == ("RWRA", "RWRB")
    data = memory_store.clip_data("a")
    np.testing.assert_allclose(data.samples, tr.samples, rtol=1e-6, atol=1e-9)
    np.testing.assert_array_equal(data.target_frames, tr.indices)
    np.testing.assert_array_equal(data.targets, tr.samples[tr.indices])  # float64 exact
    assert data.times[0] == pytest.approx(0.05)


def test_rewrite_replaces_tracks(memory_store):
    memory_store.write_capture(info(), "a", [track(suffix=".R"), track(suffix=".L")])
    assert memory_store.names() == ["a.L", "a.R"]
    memory_store.write_capture(info(sha="def"), "a", [track()])
    assert memory_store.names() == ["a"]
    assert memory_store.conn.execute("SELECT COUNT(*) FROM targets").fetchone()[0] == 4
    assert memory_store.conn.execute("SELECT COUNT(*) FROM samples").fetchone()[0] == 1


def test_failed_write_leaves_store_unchanged(memory_store):
    memory_store.write_capture(info(), "a", [track()])
    with pytest.raises(StoreError, match="already taken"):
        memory_store.write_capture(info("/data/b.c3d", "x"), "b", [track(), track()])
    assert memory_store.names() == ["a"]
    assert memory_store.capture_hash("/data/b.c3d") is None


def test_unknown_clip_suggests_close_names(memory_store):
    memory_store.write_capture(info(), "clip42", [track()])
    with pytest.raises(UnknownClipError, match=r"no clip 'clip24'; did you mean clip42\?"):
        memory_store.clip("clip24")


def test_remove_last_clip_removes_capture(memory_store):
    memory_store.write_capture(info(), "a", [track(suffix=".R"), track(suffix=".L")])
    memory_store.remove("a.R")
    assert memory_store.capture_hash("/data/a.c3d") == "abc"
    memory_store.remove("a.L")
    assert memory_store.capture_hash("/data/a.c3d") is None
    assert memory_store.conn.execute("SELECT COUNT(*) FROM targets").fetchone()[0] == 0


def test_names_use_stems_and_qualify_clashes_only():
    paths = [
        PurePath(p)
        for p in ["/d/s1/Eb015pr.c3d", "/d/s2/x/walk.c3d", "/d/s3/x/walk.bvh", "/d/run.trc"]
    ]
    names = assign_names(paths, {})
    assert names[paths[0]] == "Eb015pr"
    assert names[paths[3]] == "run"
    assert {names[paths[1]], names[paths[2]]} == {"s2/x/walk", "s3/x/walk"}


def test_names_are_stable_and_independent_of_batches():
    a, b = PurePath("/d/one/walk.c3d"), PurePath("/d/two/walk.c3d")
    whole = assign_names([a, b], {})
    first = assign_names([a], {})
    assert first[a] == "walk"  # alone it keeps its stem ...
    later = assign_names([b], first)
    assert later[b] == "two/walk" and whole[b] == "two/walk"  # ... and the newcomer qualifies


def _names_one_by_one(paths, taken):
    """The naming rule written out per path, as it was before it was counted per depth: the
    reference for :func:`assign_names`."""
    from collections import defaultdict

    from mdb.store.names import qualified

    new = sorted(set(paths) - set(taken))
    by_stem = defaultdict(list)
    for p in [*new, *taken]:
        by_stem[p.stem.casefold()].append(p)

    def shortest(p):
        group = by_stem[p.stem.casefold()]
        for suffix in (False, True):
            for depth in range(len(p.parent.parts) + 1):
                key = qualified(p, depth, suffix=suffix).casefold()
                if sum(qualified(q, depth, suffix=suffix).casefold() == key for q in group) == 1:
                    return qualified(p, depth, suffix=suffix)
        return qualified(p, len(p.parent.parts), suffix=True)

    used = {n.casefold() for n in taken.values()}
    out = {}
    for p in new:
        name = base = shortest(p)
        i = 2
        while name.casefold() in used:
            name, i = f"{base}~{i}", i + 1
        used.add(name.casefold())
        out[p] = name
    return out


_PART = st.sampled_from(["a", "b", "A", "sub", "s1"])


#: lists of (folders, stem, extension) for paths that clash in every way names can
_SPECS = st.lists(
    st.tuples(
        st.lists(_PART, min_size=0, max_size=3),
        st.sampled_from(["walk", "Walk", "run", "w"]),
        st.sampled_from([".c3d", ".csv", ".C3D", ".bvh"]),
    ),
    min_size=1,
    max_size=12,
)


@settings(max_examples=300, deadline=None)
@given(_SPECS, st.integers(0, 12))
def test_names_equal_the_rule_path_by_path(specs, n_taken):
    paths = list(dict.fromkeys(PurePath("/", *d, stem + ext) for d, stem, ext in specs))
    taken = assign_names(paths[:n_taken], {})
    assert assign_names(paths, taken) == _names_one_by_one(paths, taken)


@settings(max_examples=300, deadline=None)
@given(_SPECS, st.integers(0, 12), st.randoms(use_true_random=False))
def test_names_given_stem_by_stem_equal_those_given_at_once(specs, n_taken, rnd):
    """An ingest names each stem's files once it has hashed them all, in any stem order."""
    paths = list(dict.fromkeys(PurePath("/", *d, stem + ext) for d, stem, ext in specs))
    taken = assign_names(paths[:n_taken], {})
    groups: dict[str, list[PurePath]] = {}
    for p in paths:
        groups.setdefault(stem_key(p), []).append(p)
    order = list(groups)
    rnd.shuffle(order)
    namer, by_groups = Namer(taken), {}
    for stem in order:
        by_groups.update(namer.name(groups[stem]))
    assert by_groups == assign_names(paths, taken)


def test_many_same_stem_files_are_named_in_linear_time():
    paths = [PurePath(f"/lab/subject{i:04d}/trial01.c3d") for i in range(3000)]
    names = assign_names(paths, {})  # was 3000 x 3000 comparisons per depth
    assert names[paths[17]] == "subject0017/trial01"
    assert len(set(names.values())) == 3000


def test_quotes_and_sql_in_names_are_stored_verbatim(memory_store):
    name = "it's; DROP TABLE tracks;--"
    memory_store.write_capture(info(path=f"/d/{name}.c3d"), name, [track()])
    assert memory_store.names() == [name]
    assert memory_store.clip(name).path == f"/d/{name}.c3d"


def test_two_connections_see_whole_captures_only(tmp_path: Path):
    path = tmp_path / "db.sqlite"
    with Store(path) as writer, Store(path) as reader:
        with writer.transaction() as conn:
            conn.execute(
                "INSERT INTO captures (path, sha256, size, format, rate, frames, points, units,"
                " ingested_at) VALUES ('p', 's', 1, 'c3d', 1, 1, 1, 'm', 'now')"
            )
            assert reader.conn.execute("SELECT COUNT(*) FROM captures").fetchone()[0] == 0
        assert reader.conn.execute("SELECT COUNT(*) FROM captures").fetchone()[0] == 1


def test_files_differing_by_extension_in_one_folder_keep_it():
    a, b, c = (PurePath(p) for p in ("/d/k/serve.c3d", "/d/k/serve.csv", "/d/other/gait.c3d"))
    names = assign_names([a, b, c], {})
    assert names == {a: "serve.c3d", b: "serve.csv", c: "gait"}
