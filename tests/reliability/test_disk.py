"""A full disk or a read-only database during an ingest: a one-line error, the store whole,
and the same ingest run again completes it.

Always run: a full database simulated with SQLite's ``PRAGMA max_page_count`` (the database
cannot grow past the pages it has plus a few: SQLITE_FULL, as on a full disk) and a
read-only one with ``PRAGMA query_only``. Where the tests run as root and may mount (this
machine; not GitHub's runners), the real thing too: a 600 KiB tmpfs that fills up, and a
read-only bind mount; as another user, a read-only file and folder by their permissions.
"""

from __future__ import annotations

import os
import shutil
import sqlite3
import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from mdb.check import check
from mdb.cli import main
from mdb.errors import StoreError
from mdb.ingest import IngestOptions, ingest
from mdb.retrieval.descriptors import keep_options
from mdb.store import Store

ROOT = os.geteuid() == 0 if hasattr(os, "geteuid") else False


def clips(path: Path) -> list[tuple[str, int, float]]:
    with Store(path) as s:
        return [(c.name, c.n_targets, round(c.rms, 12)) for c in s.clips()]


def assert_whole(path: Path) -> None:
    """Integrity, mdb check, and every stored capture complete."""
    conn = sqlite3.connect(path)
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    conn.close()
    with Store(path) as s:
        assert check(s).problems == []
        for c in s.clips():
            data = s.clip_data(c.name)
            assert len(data.target_frames) == c.n_targets
            assert data.samples.shape[0] == c.frames


@pytest.fixture(scope="module")
def folder(examples: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The example captures (3 C3D, 2 BVH) without their licence texts."""
    out = tmp_path_factory.mktemp("captures")
    for f in examples.iterdir():
        if f.suffix.lower() in (".c3d", ".bvh"):
            shutil.copyfile(f, out / f.name)
    return out


@pytest.fixture(scope="module")
def clean(folder: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[list, int, int]:
    """A clean ingest's clips, and the database's pages before and after it."""
    path = tmp_path_factory.mktemp("clean") / "clean.sqlite"
    with Store(path) as s:
        keep_options(s)
        before = s.conn.execute("PRAGMA page_count").fetchone()[0]
        ingest(s, [folder], IngestOptions(workers=1))
        after = s.conn.execute("PRAGMA page_count").fetchone()[0]
    return clips(path), before, after


def one_line(message: str) -> None:
    assert "\n" not in message.strip() and "Traceback" not in message


def test_database_full_mid_ingest(folder: Path, tmp_path: Path, clean) -> None:
    expected, before, after = clean
    assert after - before > 20, (before, after)
    db = tmp_path / "db.sqlite"
    with Store(db) as s:
        keep_options(s)
        s.conn.execute(f"PRAGMA max_page_count = {before + (after - before) // 2}")
        with pytest.raises(StoreError) as info:
            ingest(s, [folder], IngestOptions(workers=1))
    message = str(info.value)
    one_line(message)
    assert message.startswith(f"{db}: cannot write the database (database or disk is full)")
    assert "run the same ingest again" in message
    partial = clips(db)
    assert 0 < len(partial) < len(expected) and set(partial) <= set(expected)
    assert_whole(db)
    with Store(db) as s:  # space again: the rerun stores the rest
        summary = ingest(s, [folder], IngestOptions(workers=1))
    assert summary.failed == [] and len(summary.unchanged) > 0
    assert clips(db) == expected
    assert_whole(db)


def test_read_only_database(folder: Path, tmp_path: Path, clean) -> None:
    expected, _, _ = clean
    db = tmp_path / "db.sqlite"
    first = sorted(folder.iterdir())[0]
    with Store(db) as s:
        ingest(s, [first], IngestOptions(workers=1))
        stored = clips(db)
        s.conn.execute("PRAGMA query_only = ON")
        with pytest.raises(StoreError) as info:
            ingest(s, [folder], IngestOptions(workers=2))
        s.conn.execute("PRAGMA query_only = OFF")
    message = str(info.value)
    one_line(message)
    assert message.startswith(f"{db}: cannot write the database (attempt to write a readonly")
    assert clips(db) == stored
    assert_whole(db)
    with Store(db) as s:
        ingest(s, [folder], IngestOptions(workers=2))
    assert clips(db) == expected


def _mount(*args: str) -> bool:
    return subprocess.run(["mount", *args], capture_output=True).returncode == 0


@pytest.fixture
def tiny_tmpfs(tmp_path: Path) -> Iterator[Path]:
    """A 600 KiB tmpfs (root only)."""
    where = tmp_path / "tmpfs"
    where.mkdir()
    if not ROOT or not _mount("-t", "tmpfs", "-o", "size=600k", "tmpfs", str(where)):
        pytest.skip("needs root and mount for a real full disk (max_page_count runs anyway)")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def test_full_disk(folder: Path, tiny_tmpfs: Path, runner, clean) -> None:
    expected, _, _ = clean
    db = tiny_tmpfs / "db.sqlite"
    result = runner.invoke(main, ["--db", str(db), "ingest", str(folder)])
    assert result.exit_code == 1, result.output
    one_line(result.output)
    assert "cannot write the database (database or disk is full)" in result.output
    assert "run the same ingest again" in result.output
    assert set(clips(db)) <= set(expected)  # whole captures only (how many: the disk's size)
    assert _mount("-o", "remount,size=64m", str(tiny_tmpfs))  # space freed
    assert_whole(db)
    result = runner.invoke(main, ["--db", str(db), "ingest", str(folder)])
    assert result.exit_code == 0, result.output
    assert clips(db) == expected
    assert_whole(db)


def test_check_on_a_full_disk(folder: Path, tiny_tmpfs: Path, runner) -> None:
    """Opening needs a few bytes (the WAL): a full disk is said as such, not as corruption."""
    db = tiny_tmpfs / "db.sqlite"
    with Store(db) as s:
        ingest(s, [sorted(folder.iterdir())[0]], IngestOptions(workers=1))
    before = db.read_bytes()
    filler = tiny_tmpfs / "filler"
    with pytest.raises(OSError), filler.open("wb", buffering=0) as f:
        while True:
            f.write(b"\0" * 4096)
    result = runner.invoke(main, ["--db", str(db), "check"])
    assert result.exit_code == 1, result.output
    one_line(result.output)
    assert f"{db}: cannot open the database" in result.output
    assert db.read_bytes() == before
    filler.unlink()
    assert_whole(db)


def test_a_database_in_a_missing_folder(tmp_path: Path) -> None:
    with pytest.raises(StoreError, match="cannot open the database"):
        Store(tmp_path / "no such folder" / "db.sqlite")


@pytest.fixture
def read_only_db(
    tmp_path: Path, folder: Path
) -> Iterator[tuple[Path, Callable[[], Path], list[tuple[str, int, float]]]]:
    """A database of one capture, then made read-only: a read-only bind mount of its folder
    as root, else the file's and the folder's permissions. Yields the read-only path and a
    function that makes it writable again and returns the writable path, and its clips."""
    home = tmp_path / "home"
    home.mkdir()
    db = home / "db.sqlite"
    with Store(db) as s:
        ingest(s, [sorted(folder.iterdir())[0]], IngestOptions(workers=1))
    before = clips(db)
    view = tmp_path / "view"
    if ROOT:
        view.mkdir()
        if not _mount("--bind", str(home), str(view)):
            pytest.skip("mount --bind not allowed")
        if not _mount("-o", "remount,ro,bind", str(view)):
            subprocess.run(["umount", "-l", str(view)], check=False)
            pytest.skip("read-only remount not allowed")

        def writable() -> Path:
            subprocess.run(["umount", "-l", str(view)], check=False)
            return db

        try:
            yield view / "db.sqlite", writable, before
        finally:
            subprocess.run(["umount", "-l", str(view)], capture_output=True, check=False)
    else:
        db.chmod(0o444)
        home.chmod(0o555)

        def restore() -> Path:
            home.chmod(0o755)
            db.chmod(0o644)
            return db

        try:
            yield db, restore, before
        finally:
            restore()


def test_read_only_file(folder: Path, read_only_db, runner, clean) -> None:
    expected, _, _ = clean
    db, make_writable, before = read_only_db
    result = runner.invoke(main, ["--db", str(db), "ingest", str(folder)])
    assert result.exit_code == 1, result.output
    one_line(result.output)
    assert str(db) in result.output
    writable = make_writable()
    assert clips(writable) == before
    assert_whole(writable)
    result = runner.invoke(main, ["--db", str(writable), "ingest", str(folder)])
    assert result.exit_code == 0, result.output
    assert clips(writable) == expected
