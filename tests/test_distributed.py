"""Ingest on a Dask cluster: the same database as a local ingest, with shipping and deaths.

One LocalCluster of 2 worker processes serves the whole module.
"""

from __future__ import annotations

import json
import shutil
import sqlite3
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip(
    "distributed", reason="the Dask tests need dask[distributed]: pip install 'mdb[dask]'"
)

from mdb.cli import main  # noqa: E402
from mdb.ingest import IngestOptions, IngestSummary, ingest  # noqa: E402
from mdb.ingest.distributed import CrashHook, DaskRunner, DistributedError, connect  # noqa: E402
from mdb.store import Store  # noqa: E402

BAD = (
    "BTKData/C3DSamples/others/Empty.c3d",
    "BTKData/TRCSamples/Truncated.trc",
    "BTKData/C3DSamples/c3d.org/sample18/bad_parameter_section.c3d",
)

TABLES = {
    "captures": "SELECT path, sha256, size, format, rate, frames, points, units, notes, status "
    "FROM captures ORDER BY path",
    "tracks": "SELECT c.path, t.name, t.suffix, t.points, t.dims, t.start_frame, t.frames, "
    "t.rate, t.start_time, t.compression, t.tolerance, t.band, t.n_targets, t.sse, t.rms, "
    "t.solver, t.filled FROM tracks t JOIN captures c ON c.id = t.capture_id ORDER BY t.name",
    "targets": "SELECT t.name, g.ord, g.frame, g.time, g.coords "
    "FROM targets g JOIN tracks t ON t.id = g.track_id ORDER BY t.name, g.ord",
    "samples": "SELECT t.name, s.data, s.filled "
    "FROM samples s JOIN tracks t ON t.id = s.track_id ORDER BY t.name",
    "descriptors": "SELECT t.name, d.kind, d.duration, d.start, d.end, d.vector "
    "FROM descriptors d JOIN tracks t ON t.id = d.track_id "
    "ORDER BY t.name, d.kind, d.duration, d.start",
}


def dump(db: Path) -> dict[str, list[tuple[Any, ...]]]:
    """Every stored row that an ingest decides, keyed by content rather than row ids."""
    conn = sqlite3.connect(db)
    try:
        return {table: conn.execute(sql).fetchall() for table, sql in TABLES.items()}
    finally:
        conn.close()


def failures(summary: IngestSummary) -> list[tuple[str, str]]:
    return [(f.path, f.error) for f in summary.failed]


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory, examples: Path, corpus: Path) -> Path:
    """The sample captures and three corpus files that fail (one crashes its parser)."""
    folder = tmp_path_factory.mktemp("captures")
    for f in examples.iterdir():
        if f.suffix in (".c3d", ".bvh"):
            shutil.copy(f, folder / f.name)
    for rel in BAD:
        shutil.copy(corpus / rel, folder / Path(rel).name)
    return folder


@pytest.fixture(scope="module")
def local(folder: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, IngestSummary]:
    """The database and summary of a local ingest of ``folder``."""
    db = tmp_path_factory.mktemp("local") / "local.sqlite"
    with Store(db) as s:
        summary = ingest(s, [folder], IngestOptions(workers=1))
    assert len(summary.ingested) == 5 and len(summary.failed) == 3
    return db, summary


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    with connect("local", workers=2) as c:
        yield c


def dask_ingest(db: Path, folder: Path, runner: DaskRunner) -> IngestSummary:
    with Store(db) as s:
        return ingest(s, [folder], IngestOptions(), runner=runner)


def test_dask_ingest_equals_local_and_reruns_as_unchanged(tmp_path, folder, local, client):
    db = tmp_path / "dask.sqlite"
    summary = dask_ingest(db, folder, DaskRunner(client, batch=3))
    assert dump(db) == dump(local[0])
    assert failures(summary) == failures(local[1])
    assert summary.clips == local[1].clips and summary.frames == local[1].frames
    again = dask_ingest(db, folder, DaskRunner(client, batch=3))
    assert again.ingested == [] and again.unchanged == sorted(summary.ingested)
    assert failures(again) == failures(local[1])  # failed files are tried again


def test_shipped_files_give_the_same_database_and_errors(tmp_path, folder, local, client):
    db = tmp_path / "ship.sqlite"
    summary = dask_ingest(db, folder, DaskRunner(client, batch=2, ship=True))
    assert dump(db) == dump(local[0])
    assert failures(summary) == failures(local[1])  # the client's paths, not temporary ones
    for _, error in failures(summary):
        assert str(folder) in error and "mdb-ship-" not in error


def test_cli_on_a_running_scheduler(runner, tmp_path, folder, local, client):
    db = tmp_path / "cli.sqlite"
    args = ["--db", str(db), "ingest", str(folder), "--json"]
    result = runner.invoke(main, [*args, "--scheduler", client.scheduler.address, "--batch", "4"])
    assert result.exit_code == 1, result.output  # the broken files
    summary = json.loads(result.output)
    assert [(f["path"], f["error"]) for f in summary["failed"]] == failures(local[1])
    assert dump(db) == dump(local[0])


@pytest.fixture(scope="module")
def small(folder: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Four files of ``folder``, in two batches of 2, largest first (the ingest's order):
    [131_01 (716 kB), tennis_serve (685 kB)] [gait (407 kB), Truncated (88 B)]."""
    small = tmp_path_factory.mktemp("small")
    for name in ("131_01.bvh", "Truncated.trc", "gait.c3d", "tennis_serve.c3d"):
        shutil.copy(folder / name, small / name)
    return small


def subset(rows: dict[str, list[tuple[Any, ...]]], src: Path, dst: Path, stems: set[str]):
    """``rows`` of the clips of ``stems`` only, with paths moved from ``src`` to ``dst``."""
    out = {}
    for table, got in rows.items():
        if table == "captures":
            got = [(str(dst / Path(r[0]).name), *r[1:]) for r in got if Path(r[0]).stem in stems]
        elif table == "tracks":
            got = [(str(dst / Path(r[0]).name), *r[1:]) for r in got if r[1] in stems]
        else:
            got = [r for r in got if r[0] in stems]
        out[table] = got
    return out


def test_a_worker_killed_mid_batch_loses_nothing(tmp_path, folder, small, local, client):
    counter = tmp_path / "attempts"
    hook = CrashHook(path=str(small / "tennis_serve.c3d"), times=1, counter=str(counter))
    db = tmp_path / "killed.sqlite"
    summary = dask_ingest(db, small, DaskRunner(client, batch=2, crash_hook=hook))
    assert counter.stat().st_size == 2  # it died once, and the retry went through
    stems = {"131_01", "gait", "tennis_serve"}
    assert dump(db) == subset(dump(local[0]), folder, small, stems)
    trc = str(small / "Truncated.trc")
    assert failures(summary) == [
        (trc, e.replace(str(folder), str(small))) for p, e in failures(local[1]) if "trc" in p
    ]


def test_a_batch_whose_worker_dies_twice_fails_alone(tmp_path, folder, small, local, client):
    hook = CrashHook(path=str(small / "tennis_serve.c3d"), times=2, counter=str(tmp_path / "n"))
    db = tmp_path / "dead.sqlite"
    summary = dask_ingest(db, small, DaskRunner(client, batch=2, crash_hook=hook))
    lost = [str(small / "131_01.bvh"), str(small / "tennis_serve.c3d")]
    assert [f for f in failures(summary) if "Truncated" not in f[0]] == [
        (p, f"{p}: the worker died while processing its batch (twice)") for p in lost
    ]
    assert summary.ingested == [str(small / "gait.c3d")]
    assert dump(db) == subset(dump(local[0]), folder, small, {"gait"})


def test_unreachable_scheduler_is_one_line_error():
    expected = r"^cannot reach the Dask scheduler at tcp://127.0.0.1:9: "
    with pytest.raises(DistributedError, match=expected), connect("tcp://127.0.0.1:9", timeout=1):
        pass


def test_cli_without_dask_says_how_to_install(runner, tmp_path, folder, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    result = runner.invoke(
        main, ["--db", str(tmp_path / "db.sqlite"), "ingest", str(folder), "--scheduler", "local"]
    )
    assert result.exit_code == 1
    assert result.output == "Error: --scheduler needs dask: pip install 'mdb[dask]'\n"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--ship"], "--batch and --ship need --scheduler"),
        (["--batch", "5"], "--batch and --ship need --scheduler"),
        (["--scheduler", "tcp://h:8786", "--workers", "2"], "--workers applies to --scheduler"),
    ],
)
def test_cli_usage_errors(runner, tmp_path, folder, args, message):
    result = runner.invoke(main, ["--db", str(tmp_path / "db"), "ingest", str(folder), *args])
    assert result.exit_code == 2 and message in result.output
