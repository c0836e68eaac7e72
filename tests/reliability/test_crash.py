"""A killed ingest loses nothing: SIGKILL at random moments, then check and rerun."""

from __future__ import annotations

import contextlib
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mdb.check import check
from mdb.ingest import IngestOptions, ingest
from mdb.retrieval.query import query
from mdb.store import Store


def clips(path: Path) -> list[tuple[str, int, float]]:
    with Store(path) as s:
        return [(c.name, c.n_targets, round(c.rms, 12)) for c in s.clips()]


@pytest.fixture(scope="module")
def clean(big_folder, tmp_path_factory) -> list[tuple[str, int, float]]:
    path = tmp_path_factory.mktemp("clean") / "clean.sqlite"
    with Store(path) as s:
        ingest(s, [big_folder], IngestOptions(workers=2))
    return clips(path)


def assert_whole(path: Path) -> None:
    """Integrity, mdb check, and every stored capture complete."""
    conn = sqlite3.connect(path)
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    conn.close()
    with Store(path) as s:
        report = check(s)
        assert report.problems == [], report.problems
        for c in s.clips():
            data = s.clip_data(c.name)
            assert len(data.target_frames) == c.n_targets
            assert data.samples.shape[0] == c.frames
            s.clip_vector(c.name)  # the descriptor is there


def stored(db: Path) -> int:
    """Clips committed so far, read as a concurrent reader would (0 before the schema)."""
    try:
        conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=0.1)
        try:
            return int(conn.execute("SELECT COUNT(*) FROM tracks").fetchone()[0])
        finally:
            conn.close()
    except sqlite3.Error:
        return 0


def start_ingest(code: str, db: Path, folder: Path) -> subprocess.Popen[bytes]:
    """``python -c code`` as ``mdb --db DB ingest FOLDER --workers 2``, in its own process
    group, once it has stored a clip (stderr piped)."""
    cmd = [sys.executable, "-c", code, "--db", str(db), "ingest", str(folder), "--workers", "2"]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    deadline = time.monotonic() + 300
    while stored(db) < 1 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    return proc


def group_empties(pgid: int, seconds: float = 30) -> bool:
    """Whether every process of the group ``pgid`` has exited within ``seconds``."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("seed", range(4))
def test_sigkill_during_ingest_loses_nothing(big_folder, tmp_path, clean, seed):
    """Kill once a random number of clips is committed, plus a random extra delay, so the
    kill lands anywhere: between captures, inside a transaction, in the workers."""
    db = tmp_path / "db.sqlite"
    rng = np.random.default_rng(seed)
    wait_for = int(rng.integers(1, len(clean) // 2))  # leaves work for the kill to interrupt
    extra = float(rng.uniform(0.0, 0.05))
    proc = subprocess.Popen(
        [sys.executable, "-m", "mdb", "--db", str(db), "ingest", str(big_folder), "--workers", "2"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 300
    while stored(db) < wait_for and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(extra)
    os.killpg(proc.pid, signal.SIGKILL)  # the ingest and its workers, mid-flight
    proc.wait()
    partial = len(clips(db))
    assert 0 < partial < len(clean), f"the kill missed the ingest ({partial} clips stored)"
    assert_whole(db)
    with Store(db) as s:
        rerun = ingest(s, [big_folder], IngestOptions(workers=2))
        assert not rerun.failed
        assert len(rerun.unchanged) == partial  # what was stored is not read again
    assert clips(db) == clean
    assert_whole(db)


def test_kill_between_commit_and_index_write(big_folder, tmp_path, monkeypatch):
    """The database committed, the index file never written: queries rebuild and say so."""
    import mdb.retrieval.index

    db = tmp_path / "db.sqlite"
    with Store(db) as s:
        ingest(s, [big_folder / "real"], IngestOptions(workers=1))

        def crash(store):  # the process "dies" right after the commits
            raise KeyboardInterrupt

        monkeypatch.setattr(mdb.retrieval.index, "refresh", crash)
        with pytest.raises(KeyboardInterrupt):
            ingest(s, [big_folder / "synthetic" / "take_00.csv"], IngestOptions(workers=1))
        monkeypatch.undo()
        assert "take_00" in s.names()
        report = check(s)
        assert report.problems == [] and any("generation" in n for n in report.notes)
        result = query(s, "take_00", k=3)
        assert result.rebuilt and "generation" in result.rebuilt[0]
        assert len(result.results) == 3


def slow_in(stuck: Path, seconds: float, started: Path | None = None, setup: str = "") -> str:
    """``python -c`` code for ``mdb`` (SIGINT as in a terminal) whose workers take
    ``seconds`` over the file ``stuck`` and note each file they start in ``started``."""
    note = (
        f"    with open({str(started)!r}, 'a') as f:\n        f.write(path + '\\n')\n"
        if started
        else ""
    )
    return (
        "import signal, time\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        f"{setup}"
        "import mdb.ingest.work as w\n"
        "real = w.process_file\n"
        "def process_file(path, *args, **kwargs):\n"
        f"{note}"
        f"    if path == {str(stuck)!r}:\n"
        f"        time.sleep({seconds})\n"
        "    return real(path, *args, **kwargs)\n"
        "w.process_file = process_file\n"
        "from mdb.cli import run\n"
        "run()\n"
    )


def test_ctrl_c_during_ingest_stops_it_cleanly(big_folder, tmp_path, clean):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) while a worker is
    inside a slow file (the second largest, handed out second: the first is stored) and the
    other works through the rest: the files not started are cancelled, at most those
    already queued to a worker start after it, and those under way end; click's one line
    and no traceback; no process of the ingest left (the hashing helper, the workers); the
    store whole, and a rerun completing it."""
    from mdb.ingest import walk

    db = tmp_path / "db.sqlite"
    started = tmp_path / "started.txt"
    stuck = sorted(walk([big_folder]), key=lambda p: (-p.stat().st_size, str(p)))[1]
    code = slow_in(
        stuck,
        2,
        started,
        "import mdb.ingest.hashing as h\n"
        "h.HELPER_HASH_BYTES = 0  # the hashing helper too, whatever the size\n"
        "h._HASH_BATCH_FILES = 4\n",
    )
    proc = start_ingest(code, db, big_folder)
    try:
        before = len(started.read_text().splitlines())
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    after = len(started.read_text().splitlines())
    lines = err.decode().strip().splitlines()
    assert proc.returncode == 1 and lines[-1] == "Aborted!", lines
    assert "Traceback" not in err.decode(), err.decode()
    # the 3 queued to a worker (max_workers + 1), and one that may start before the signal
    assert after - before <= 4, f"{after - before} files started after Ctrl-C"
    assert before + 4 < len(clean), "the ingest was nearly done: nothing left to cancel"
    assert group_empties(proc.pid), "a process of the ingest outlived it"
    partial = len(clips(db))
    assert 0 < partial < len(clean), f"Ctrl-C missed the ingest ({partial} clips stored)"
    assert_whole(db)
    with Store(db) as s:
        rerun = ingest(s, [big_folder], IngestOptions(workers=2))
        assert not rerun.failed and len(rerun.unchanged) == partial
    assert clips(db) == clean


def test_a_second_ctrl_c_abandons_a_file_that_never_ends(big_folder, tmp_path, clean):
    """The first Ctrl-C waits for the files under way; where one never ends (a worker stuck
    in it), a second Ctrl-C kills the workers: click's one line, no traceback, no process
    left, the store whole and a rerun completing it (before 2026-12-22 the ingest waited for
    the file whatever was pressed)."""
    from mdb.ingest import walk

    db = tmp_path / "db.sqlite"
    stuck = sorted(walk([big_folder]), key=lambda p: (-p.stat().st_size, str(p)))[1]
    code = slow_in(stuck, 600)
    proc = start_ingest(code, db, big_folder)
    try:
        os.killpg(proc.pid, signal.SIGINT)
        time.sleep(1.0)
        assert proc.poll() is None, "the first Ctrl-C did not wait for the file under way"
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        waited = time.monotonic() - t0
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    lines = err.decode().strip().splitlines()
    assert proc.returncode == 1 and lines[-1] == "Aborted!", lines
    assert "Traceback" not in err.decode(), err.decode()
    assert waited < 30, f"{waited:.1f} s after the second Ctrl-C"
    assert group_empties(proc.pid), "a process of the ingest outlived it"
    assert_whole(db)
    with Store(db) as s:
        rerun = ingest(s, [big_folder], IngestOptions(workers=2))
        assert not rerun.failed
    assert clips(db) == clean


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_an_ingest_killed_alone_takes_its_children_with_it(big_folder, tmp_path):
    """SIGKILL of the ingest's process only (the OOM killer's way), with the hashing helper
    and both workers running: they die with it instead of waiting forever (they did, before
    2026-12-22)."""
    db = tmp_path / "db.sqlite"
    code = (
        "import mdb.ingest.hashing as h; h.HELPER_HASH_BYTES = 0; h._HASH_BATCH_FILES = 1; "
        "from mdb.cli import run; run()"
    )
    proc = start_ingest(code, db, big_folder)
    try:
        assert proc.poll() is None, "the ingest ended before the kill"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        assert group_empties(proc.pid), "a child of the killed ingest lives on"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        if proc.stderr:
            proc.stderr.close()
    assert_whole(db)
