"""Readers during an ingest see whole captures only; two ingests at once both finish."""

from __future__ import annotations

import multiprocessing
import subprocess
import sys
from pathlib import Path
from typing import Any

from mdb.check import check
from mdb.ingest import IngestOptions, ingest
from mdb.retrieval.query import query
from mdb.store import Store


def start_ingest(db: Path, folder: Path) -> subprocess.Popen[bytes]:
    log = db.with_name(f"{folder.name}.log")
    with log.open("wb") as err:  # the child keeps its own descriptor
        return subprocess.Popen(
            [sys.executable, "-m", "mdb", "--db", str(db), "ingest", str(folder), "--workers", "1"],
            stdout=subprocess.DEVNULL,
            stderr=err,
        )


def log_of(db: Path, folder: Path) -> str:
    return db.with_name(f"{folder.name}.log").read_text()


def test_readers_never_see_half_a_capture(big_folder, tmp_path):
    db = tmp_path / "db.sqlite"
    with Store(db):
        pass  # the schema exists before the reader starts
    proc = start_ingest(db, big_folder)
    seen: set[str] = set()
    queried = 0
    with Store(db) as reader:
        while proc.poll() is None or not seen:
            for clip in reader.clips():  # mdb ls
                data = reader.clip_data(clip.name)
                assert len(data.target_frames) == clip.n_targets
                assert data.samples.shape == (clip.frames, clip.dims)
                reader.clip_vector(clip.name)
                seen.add(clip.name)
            if seen and queried < 5:
                result = query(reader, sorted(seen)[0], k=3)  # the index may be behind
                assert all(m.name in set(reader.names()) for m in result.results)
                queried += 1
    assert proc.returncode == 0, log_of(db, big_folder)
    assert len(seen) == 45 and queried


def test_two_ingests_at_once_both_finish_correctly(big_folder, tmp_path):
    db = tmp_path / "db.sqlite"
    a = start_ingest(db, big_folder)
    b = start_ingest(db, big_folder / "synthetic")
    assert a.wait(timeout=600) == 0, log_of(db, big_folder)
    assert b.wait(timeout=600) == 0, log_of(db, big_folder / "synthetic")
    clean = tmp_path / "clean.sqlite"
    with Store(clean) as s:
        ingest(s, [big_folder], IngestOptions(workers=2))
        expected = [(c.name, c.n_targets) for c in s.clips()]
    with Store(db) as s:
        assert [(c.name, c.n_targets) for c in s.clips()] == expected
        assert check(s).problems == []


def _open_new(path: str, answers: Any) -> None:
    try:
        with Store(path) as s:
            s.clips()
        answers.put("ok")
    except Exception as exc:  # noqa: BLE001 - the answer is what the parent checks
        answers.put(f"{type(exc).__name__}: {exc}")


def test_two_processes_creating_one_database_both_open_it(tmp_path):
    # Two `mdb ingest` started together on a new database: switching the journal to WAL does
    # not wait on SQLite's busy handler, and one of them failed at once with "database is
    # locked" in one race of five to ten before the store retried it.
    ctx = multiprocessing.get_context("fork")
    answers = ctx.Queue()
    for i in range(80):
        path = str(tmp_path / f"db{i}.sqlite")
        procs = [ctx.Process(target=_open_new, args=(path, answers)) for _ in range(2)]
        for p in procs:
            p.start()
        for p in procs:
            p.join(timeout=60)
        assert [answers.get(timeout=5) for _ in procs] == ["ok", "ok"], path
