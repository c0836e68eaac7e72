"""The command line: help, version, lazy imports, documentation."""

from __future__ import annotations

import subprocess
import sys

import pytest

from mdb.cli import COMMANDS, main
from tests.conftest import ROOT


def test_version(runner):
    result = runner.invoke(main, ["--version"])
    assert result.exit_code == 0
    assert result.output.startswith("mdb, version ")


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_command_has_help_and_is_documented(runner, name):
    result = runner.invoke(main, [name, "--help"])
    assert result.exit_code == 0, result.output
    assert len(result.output.splitlines()) > 3
    assert f"## `mdb {name}" in (ROOT / "docs" / "cli.md").read_text()


def test_help_lists_every_command(runner):
    result = runner.invoke(main, ["--help"])
    assert result.exit_code == 0
    for name in COMMANDS:
        assert name in result.output


def test_help_imports_no_heavy_module():
    code = (
        "import sys; from click.testing import CliRunner; from mdb.cli import main; "
        "r = CliRunner().invoke(main, ['--help']); assert r.exit_code == 0, r.output; "
        "print(','.join(m for m in ('numba', 'faiss', 'mujoco', 'matplotlib', 'ezc3d', 'scipy',"
        " 'starlette', 'uvicorn')"
        " if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_unknown_command_is_a_usage_error(runner):
    result = runner.invoke(main, ["frobnicate"])
    assert result.exit_code == 2


def test_db_from_environment(runner, tmp_path, monkeypatch):
    db = tmp_path / "env.sqlite"
    monkeypatch.setenv("MDB_DB", str(db))
    result = runner.invoke(main, ["ls"])
    assert result.exit_code == 0, result.output
    assert db.exists()
    assert "no clips" in result.output


def test_unknown_clip_is_one_line_exit_1(runner, tmp_path):
    db = tmp_path / "x.sqlite"
    result = runner.invoke(main, ["--db", str(db), "show", "nope"])
    assert result.exit_code == 1
    assert result.output.strip().splitlines() == [
        f"Error: no clip 'nope': the database {db} is empty"
    ]


def test_the_executable_skips_the_last_collections_after_closing_the_store(tmp_path):
    """``mdb`` (``run``) freezes the garbage collector once the command is done: the store
    is closed by then (its write-ahead log checkpointed away), and an ingest of several
    files, which loads numba's kernels, leaves a database that reads back whole."""
    db = tmp_path / "x.sqlite"
    seen = tmp_path / "seen.txt"
    code = (
        "import atexit, gc, os, sys\n"
        "seen, wal = sys.argv.pop(1), sys.argv.pop(1)\n"
        "def check():\n"
        "    open(seen, 'w').write(f'{gc.get_freeze_count() > 0} {os.path.exists(wal)}')\n"
        "atexit.register(check)\n"
        "from mdb.cli import run\n"
        "run()\n"
    )
    captures = [str(ROOT / "examples" / "captures" / n) for n in ("131_01.bvh", "131_03.bvh")]
    args = [str(seen), f"{db}-wal", "--db", str(db), "ingest", *captures, "--workers", "2"]
    done = subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert seen.read_text() == "True False"  # frozen last, with the store already closed
    listed = subprocess.run(
        [sys.executable, "-m", "mdb", "--db", str(db), "ls"], capture_output=True, text=True
    )
    assert listed.returncode == 0, listed.stderr
    assert "131_01" in listed.stdout and "131_03" in listed.stdout
