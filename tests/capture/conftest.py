"""Fixtures for the capture tests: the real corpus (env MDB_CORPUS) and a read cache."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from mdb.capture import SUFFIXES, read_capture
from mdb.capture.base import Capture
from mdb.errors import CaptureError

REPO = Path(__file__).resolve().parents[2]
DEFAULT_CORPUS = REPO.parent / "shared" / "data" / "captures"


def corpus_root() -> Path:
    """The corpus folder: ``$MDB_CORPUS`` or ``../shared/data/captures`` beside the repo."""
    return Path(os.environ.get("MDB_CORPUS", DEFAULT_CORPUS))


def corpus_files() -> list[str]:
    """Corpus capture files, relative to the corpus root (empty when the corpus is missing)."""
    root = corpus_root()
    if not root.is_dir():
        return []
    return sorted(
        p.relative_to(root).as_posix()
        for p in root.rglob("*")
        if p.is_file() and p.suffix.lower() in SUFFIXES
    )


@pytest.fixture(scope="session")
def corpus() -> Path:
    """The corpus root; fails (never skips) when it is missing, since CI must have it."""
    root = corpus_root()
    if not root.is_dir():
        pytest.fail(
            f"capture corpus not found at {root}; set MDB_CORPUS to the folder shared/data/captures"
        )
    return root


C3D = "BTKData/C3DSamples/"
SGI = "ezc3d cannot read it: MIPS processor type not supported"
NOT_STANDARD = "ezc3d cannot read it: The format is not standard"

#: Files that must fail, with a fragment of their message. (The SGI/MIPS files of sample01 and
#: sample02, BKINtechnologies.c3d and mocap36.c3d, which ezc3d refuses, are read by mdb's numpy
#: C3D reader: tests/capture/test_c3d_points.py checks them.)
KNOWN_BAD = {
    C3D + "c3d.org/sample06/MACsample.c3d": SGI,
    C3D + "c3d.org/sample13/Dance.c3d": "OFFSET parameter is not an INT",
    C3D + "c3d.org/sample13/golfswing.c3d": "OFFSET parameter is not an INT",
    C3D + "c3d.org/sample18/bad_parameter_section.c3d": "corrupt parameter section: entry 41",
    C3D + "c3d.org/sample20/phasespace_sample.c3d": "holds no 3D points (0 points, 0 frames)",
    C3D + "others/1123x01EMG.c3d": "holds no 3D points (0 points, 4564 frames)",
    C3D + "others/Analysis.c3d": "holds only model outputs",
    C3D + "others/Empty.c3d": "the file is empty",
    C3D + "others/badParameterOffset.c3d": NOT_STANDARD,
    "BTKData/TRCSamples/10002-20130626160334-Unnamed.trc": "no marker names",
    "BTKData/TRCSamples/10002-20130731010438-Unnamed.trc": "no marker names",
    "BTKData/TRCSamples/Empty.trc": "the file is empty",
    "BTKData/TRCSamples/Truncated.trc": "truncated TRC header",
}


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    """Parametrize ``good_file`` and ``bad_file`` arguments over the corpus."""
    if "good_file" in metafunc.fixturenames:
        good = [f for f in corpus_files() if f not in KNOWN_BAD]
        metafunc.parametrize("good_file", good)
    if "bad_file" in metafunc.fixturenames:
        metafunc.parametrize("bad_file", sorted(KNOWN_BAD))


@pytest.fixture(scope="session")
def known_bad() -> dict[str, str]:
    """Corpus files that must fail, with a fragment of their error message."""
    return KNOWN_BAD


_CACHE: dict[str, Capture | CaptureError] = {}


@pytest.fixture(scope="session")
def read_corpus(corpus: Path):
    """``read(rel)`` reads a corpus file once per session: a Capture or the CaptureError."""

    def read(rel: str) -> Capture | CaptureError:
        if rel not in _CACHE:
            try:
                _CACHE[rel] = read_capture(corpus / rel)
            except CaptureError as exc:
                _CACHE[rel] = exc
        return _CACHE[rel]

    return read
