"""Ingest never silent (skipped files), options part of what was ingested, names that never move,
and the new formats through the whole pipeline."""

from __future__ import annotations

import json
import shutil
import sqlite3
from pathlib import Path

import jsonschema

from mdb.cli import main
from mdb.ingest import IngestOptions, ingest, ingest_suffixes, scan
from mdb.store import Store
from mdb.store.migrations import MIGRATIONS
from tests.conftest import ROOT

DATA = ROOT / "tests" / "data"
SCHEMA = json.loads((ROOT / "schemas" / "ingest.schema.json").read_text())


def run(runner, db: Path, *args: str):
    return runner.invoke(main, ["--db", str(db), *args], catch_exceptions=False)


def test_ingest_suffixes_come_from_the_registry() -> None:
    for suffix in (".svc", ".amc", ".tsv", ".mvnx", ".c3d", ".csv"):
        assert suffix in ingest_suffixes()


def test_skipped_files_are_listed_and_nothing_stored_is_an_error(runner, tmp_path) -> None:
    folder = tmp_path / "lab"
    folder.mkdir()
    (folder / "take.fbx").write_bytes(b"Kaydara FBX Binary  \x00")
    (folder / "notes.txt").write_text("subject 3")
    (folder / "07.asf").write_bytes((DATA / "asf" / "02.asf").read_bytes())
    (folder / ".hidden").write_text("x")
    files, skipped = scan([folder])
    assert files == []
    reasons = {Path(k.path).name: k.reason for k in skipped}
    assert reasons == {
        "07.asf": "ASF skeleton without an AMC motion beside it",
        "notes.txt": "unknown file type '.txt'",
        "take.fbx": "FBX needs Autodesk's proprietary FBX SDK: export BVH or C3D",
    }
    db = tmp_path / "db.sqlite"
    result = run(runner, db, "ingest", str(folder), "--json")
    assert result.exit_code == 1
    summary = json.loads(result.stdout)
    jsonschema.validate(summary, SCHEMA)
    assert len(summary["skipped"]) == 3 and summary["ingested"] == []
    plain = run(runner, db, "ingest", str(folder))
    assert plain.exit_code == 1
    lines = plain.output.strip().splitlines()
    assert lines[0].startswith("skipped: ") and "07.asf" in lines[0]
    assert "0 ingested, 0 unchanged, 0 failed, 3 skipped; 0 clips" in plain.output
    assert (
        lines[-1] == f"error: nothing ingested from {folder}: 3 files, none in a format mdb reads"
    )
    empty = tmp_path / "empty"
    empty.mkdir()
    result = run(runner, db, "ingest", str(empty))
    assert result.exit_code == 1 and result.output.strip().endswith(": no files")


def test_asf_beside_its_amc_is_read_with_it(runner, tmp_path) -> None:
    folder = tmp_path / "cmu"
    shutil.copytree(DATA / "asf", folder)
    result = run(runner, tmp_path / "db.sqlite", "ingest", str(folder), "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    jsonschema.validate(summary, SCHEMA)
    assert summary["clips"] == ["02_01"]
    assert [{k: t[k] for k in ("clip", "points", "found")} for t in summary["tracks"]] == [
        {"clip": "02_01", "points": ["rwrist"], "found": "convention: rwrist"}
    ]
    assert summary["skipped"] == []  # the ASF is read with its AMC, not listed
    shown = json.loads(run(runner, tmp_path / "db.sqlite", "show", "02_01", "--json").stdout)
    assert shown["found"] == "convention: rwrist" and shown["format"] == "asf"
    text = run(runner, tmp_path / "db.sqlite", "show", "02_01").output
    assert "  found    convention: rwrist" in text


def test_other_options_reprocess_and_same_options_do_not(tmp_path, examples) -> None:
    folder = tmp_path / "c"
    folder.mkdir()
    shutil.copy(examples / "tennis_serve.c3d", folder)
    shutil.copy(examples / "gait.c3d", folder)
    with Store(tmp_path / "db.sqlite") as store:
        first = ingest(store, [folder], IngestOptions(workers=1))
        assert sorted(store.names()) == ["gait", "tennis_serve"]
        both = IngestOptions(effector="both", workers=1)
        second = ingest(store, [folder], both)
        assert len(second.ingested) == 2 and second.unchanged == []
        assert sorted(second.reprocessed) == sorted(first.ingested)
        assert sorted(store.names()) == ["gait.L", "gait.R", "tennis_serve.L", "tennis_serve.R"]
        third = ingest(store, [folder], both)
        assert third.ingested == [] and len(third.unchanged) == 2
        for changed in (
            IngestOptions(effector="both", rate=0.9, workers=1),
            IngestOptions(effector="both", rate=0.9, band=40, workers=1),
            IngestOptions(effector="both", tolerance=0.003, workers=1),
            IngestOptions(markers=("RWRI",), workers=1),
        ):
            assert len(ingest(store, [folder / "gait.c3d"], changed).ingested) == 1
        assert IngestOptions(workers=4).fingerprint() == IngestOptions(workers=1).fingerprint()
        assert store.clip("gait").points == ("RWRI",) and store.clip("gait").found == "markers="


def test_names_never_move(tmp_path, examples) -> None:
    a, b = tmp_path / "captures", tmp_path / "other"
    a.mkdir()
    b.mkdir()
    shutil.copy(examples / "gait.c3d", a / "gait.c3d")
    with Store(tmp_path / "db.sqlite") as store:
        ingest(store, [a], IngestOptions(workers=1))
        assert store.names() == ["gait"]
        shutil.copy(examples / "pig_motion.c3d", b / "Gait.c3d")
        ingest(store, [a, b], IngestOptions(workers=1))
        assert sorted(store.names()) == ["gait", "other/Gait"]
        # the first file changes and both are made again with other options: names stay
        shutil.copy(examples / "tennis_serve.c3d", a / "gait.c3d")
        summary = ingest(store, [a, b], IngestOptions(rate=0.9, workers=1))
        assert len(summary.ingested) == 2
        assert sorted(store.names()) == ["gait", "other/Gait"]
        assert store.clip("gait").path == str(a / "gait.c3d")


def test_old_database_is_migrated_and_reprocessed_once(tmp_path, examples) -> None:
    db = tmp_path / "old.sqlite"
    conn = sqlite3.connect(db, isolation_level=None)
    for version in (1, 2):
        MIGRATIONS[version](conn)
    conn.execute("PRAGMA user_version = 2")
    conn.close()
    folder = tmp_path / "c"
    folder.mkdir()
    shutil.copy(examples / "gait.c3d", folder)
    with Store(db) as store:
        ingest(store, [folder], IngestOptions(workers=1))
        # a capture stored before version 4 has no options: it is made again once
        store.conn.execute("UPDATE captures SET options = ''")
        again = ingest(store, [folder], IngestOptions(workers=1))
        assert again.reprocessed == [str(folder / "gait.c3d")]
        assert ingest(store, [folder], IngestOptions(workers=1)).ingested == []
        assert store.conn.execute("PRAGMA user_version").fetchone()[0] >= 4


def test_new_formats_ingest(tmp_path) -> None:
    folder = tmp_path / "lab"
    folder.mkdir()
    shutil.copy(DATA / "vicon" / "pyomeca_markers.csv", folder / "irsst.csv")
    with Store(tmp_path / "db.sqlite") as store:
        summary = ingest(store, [folder], IngestOptions(workers=1))
        assert summary.failed == [] and summary.clips == ["irsst"]
        assert summary.tracks[0].found.startswith("convention: Daphnee:STYLr+Daphnee:STYLu")
