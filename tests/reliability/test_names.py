"""Names with quotes, semicolons, SQL and non-UTF-8 bytes are stored and shown verbatim."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

NAMES = [
    b"it's; DROP TABLE tracks;--",
    b'say "hello" %s ?',
    b"bad\xff\xfename",  # not UTF-8: a POSIX file name may hold any bytes
    "Я могу есть стекло".encode(),
]


def mdb(db: Path, *args: str | bytes) -> subprocess.CompletedProcess[bytes]:
    return subprocess.run(
        [sys.executable, "-m", "mdb", "--db", str(db), *args], capture_output=True, check=False
    )


@pytest.fixture(scope="module")
def store_with_odd_names(tmp_path_factory, examples) -> Path:
    folder = tmp_path_factory.mktemp("names")
    for i, name in enumerate(NAMES):
        source = examples / ("gait.c3d" if i % 2 else "131_03.bvh")
        target = os.fsencode(folder) + b"/" + name + (b".c3d" if i % 2 else b".bvh")
        shutil.copy(source, target)
        # distinct bytes, so that none is skipped as a copy of another
        with open(target, "ab") as f:
            f.write(b"\n" * (i + 1))
    db = folder / "db.sqlite"
    result = mdb(db, "ingest", str(folder), "--workers", "1")
    assert result.returncode == 0, result.stderr
    return db


def test_ls_shows_names_verbatim(store_with_odd_names):
    out = mdb(store_with_odd_names, "ls").stdout
    for name in NAMES:
        assert name in out


def test_json_round_trips_the_exact_bytes(store_with_odd_names):
    listing = json.loads(mdb(store_with_odd_names, "ls", "--json").stdout)
    assert sorted(os.fsencode(c["name"]) for c in listing) == sorted(NAMES)
    for c in listing:
        assert os.path.exists(os.fsencode(c["path"]))


@pytest.mark.parametrize("name", NAMES)
def test_each_name_can_be_shown_and_queried(store_with_odd_names, name):
    shown = mdb(store_with_odd_names, "show", name)
    assert shown.returncode == 0, shown.stderr
    assert shown.stdout.startswith(name + b": ")
    found = mdb(store_with_odd_names, "query", "--like", name, "-k", "1")
    assert found.returncode == 0, found.stderr
