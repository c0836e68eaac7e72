"""Shared fixtures: stores, a CLI runner, the real corpus."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from click.testing import CliRunner

from mdb.store import Store

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def store(tmp_path: Path) -> Iterator[Store]:
    """A fresh store in a temporary file."""
    with Store(tmp_path / "mdb.sqlite") as s:
        yield s


@pytest.fixture
def memory_store() -> Iterator[Store]:
    """A fresh in-memory store."""
    with Store(":memory:") as s:
        yield s


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


@pytest.fixture(scope="session")
def corpus() -> Path:
    """The real captures (``$MDB_CORPUS``, default ``../shared/data/captures``)."""
    path = Path(os.environ.get("MDB_CORPUS", ROOT.parent / "shared" / "data" / "captures"))
    if not path.is_dir():
        pytest.fail(f"the capture corpus is missing: {path} (set MDB_CORPUS)")
    return path


@pytest.fixture(scope="session")
def examples() -> Path:
    return ROOT / "examples" / "captures"
