"""Hostile and broken files: mutated real captures give a clear error or a correct result,
in bounded time and memory, and never take the ingest down."""

from __future__ import annotations

import re
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mdb.ingest import IngestOptions, file_hash, ingest, safe_process
from mdb.store import Store

SOURCES = {
    ".c3d": "BTKData/C3DSamples/others/Gait.c3d",
    ".trc": "BTKData/TRCSamples/MOTEK/ballet_reduced.trc",
    ".bvh": "bvh-python/test_freebvh.bvh",
    ".csv": "kineticstoolkit/kinematics_tennis_serve.csv",
}
#: Seconds one hostile file may take (the C3D child process included).
TIME_BOUND = 30.0


def outcome(path: Path) -> str:
    """Process one file as ingest does; check the result is an error line or sound data."""
    sha, size = file_hash(path)
    t0 = time.perf_counter()
    result = safe_process(str(path), sha, size, IngestOptions(workers=1, max_frames=100_000))
    assert time.perf_counter() - t0 < TIME_BOUND
    if isinstance(result, str):
        assert "\n" not in result and path.name in result, result  # names the file
        # "unexpected KeyError: ..." is how ingest reports a reader bug, not a clear error
        assert not re.search(r": unexpected [A-Z]\w*:", result), result
        return "error"
    info, tracks = result
    assert info.frames >= 1 and info.rate > 0
    for tr in tracks:
        assert np.isfinite(tr.samples).all() and len(tr.indices) >= 2
        assert np.isfinite(tr.sse) and tr.sse >= 0
    return "read"


def mutate(data: bytes, kind: str, draw: st.DataObject) -> bytes:
    n = len(data)
    if kind == "truncate":
        return data[: draw.draw(st.integers(0, n - 1))]
    if kind == "flip":
        out = bytearray(data)
        for _ in range(draw.draw(st.integers(1, 20))):
            i = draw.draw(st.integers(0, n - 1))
            out[i] ^= 1 << draw.draw(st.integers(0, 7))
        return bytes(out)
    if kind == "splice":  # a run of random bytes over the header or the data
        i = draw.draw(st.integers(0, n - 1))
        junk = draw.draw(st.binary(min_size=1, max_size=64))
        return data[:i] + junk + data[i + len(junk) :]
    raise AssertionError(kind)


def run_mutation(suffix: str, corpus: Path, kind: str, data: st.DataObject) -> None:
    original = (corpus / SOURCES[suffix]).read_bytes()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"fuzzed{suffix}"
        path.write_bytes(mutate(original, kind, data))
        outcome(path)


@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(
    st.sampled_from([".trc", ".bvh", ".csv"]),
    st.sampled_from(["truncate", "flip", "splice"]),
    st.data(),
)
def test_mutated_text_captures(corpus, suffix, kind, data):
    run_mutation(suffix, corpus, kind, data)


@settings(
    max_examples=12,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(st.sampled_from(["truncate", "flip", "splice"]), st.data())
def test_mutated_c3d_captures(corpus, kind, data):
    run_mutation(".c3d", corpus, kind, data)


def edit_text(corpus: Path, suffix: str, pattern: str, repl: str) -> bytes:
    text = (corpus / SOURCES[suffix]).read_text(errors="replace")
    new, n = re.subn(pattern, repl, text, count=1, flags=re.MULTILINE)
    assert n == 1, pattern
    return new.encode()


def c3d_header(
    corpus: Path, *, frames: int | None = None, points: int | None = None, rate: float | None = None
) -> bytes:
    """Gait.c3d with its header (words 2-5, 11-12: points, first/last frame, rate) edited."""
    data = bytearray((corpus / SOURCES[".c3d"]).read_bytes())
    if points is not None:
        data[2:4] = np.uint16(min(points, 65535)).tobytes()
    if frames is not None:
        data[8:10] = np.uint16(min(frames, 65535)).tobytes()
    if rate is not None:
        data[20:24] = np.float32(rate).tobytes()
    return bytes(data)


TRC_RATES = r"^30\.00\t30\.00"  # DataRate and CameraRate of ballet_reduced.trc
CASES = {
    "trc huge frame count": lambda c: edit_text(c, ".trc", TRC_RATES + r"\t100", "30\t30\t9" * 3),
    "trc 10^6 markers claimed": lambda c: edit_text(
        c, ".trc", TRC_RATES + r"\t100\t41", "30\t30\t100\t1000000"
    ),
    "trc absurd rate": lambda c: edit_text(c, ".trc", TRC_RATES, "1e300\t1e300"),
    "trc zero rate": lambda c: edit_text(c, ".trc", TRC_RATES, "0\t0"),
    "trc nan values": lambda c: edit_text(c, ".trc", r"^(3\t[0-9.]+\t)[-0-9.]+", r"\g<1>nan"),
    "trc inf values": lambda c: edit_text(c, ".trc", r"^(3\t[0-9.]+\t)[-0-9.]+", r"\g<1>inf"),
    "bvh huge frame count": lambda c: edit_text(c, ".bvh", r"^Frames:\s*69", "Frames: 10000000"),
    "bvh zero frames": lambda c: edit_text(c, ".bvh", r"^Frames:\s*69", "Frames: 0"),
    "bvh absurd frame time": lambda c: edit_text(
        c, ".bvh", r"^Frame Time:.*$", "Frame Time: 1e-300"
    ),
    "bvh negative frame time": lambda c: edit_text(c, ".bvh", r"^Frame Time:.*$", "Frame Time: -1"),
    "csv one frame": lambda c: b"\n".join((c / SOURCES[".csv"]).read_bytes().splitlines()[:2]),
    "csv zero frames": lambda c: (c / SOURCES[".csv"]).read_bytes().splitlines()[0],
    "csv inf values": lambda c: (c / SOURCES[".csv"]).read_bytes().replace(b"0.", b"inf", 50),
    "c3d 10^6 markers claimed": lambda c: c3d_header(c, points=1_000_000),
    "c3d huge frame count": lambda c: c3d_header(c, frames=65535),
    "c3d absurd rate": lambda c: c3d_header(c, rate=1e30),
    "empty file": lambda c: b"",
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_hostile_headers_and_values(corpus, tmp_path, case):
    suffix = next((s for s in SOURCES if case.startswith(s[1:])), ".c3d")
    path = tmp_path / f"hostile{suffix}"
    path.write_bytes(CASES[case](corpus))
    outcome(path)


def test_frame_ceiling_is_enforced(corpus, tmp_path):
    with Store(tmp_path / "db.sqlite") as s:
        summary = ingest(s, [corpus / SOURCES[".trc"]], IngestOptions(workers=1, max_frames=50))
        assert len(summary.failed) == 1 and "50" in summary.failed[0].error


def test_a_hostile_file_never_costs_the_stored_ones(corpus, tmp_path, examples):
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "gait.c3d").write_bytes((examples / "gait.c3d").read_bytes())
    with Store(tmp_path / "db.sqlite") as s:
        ingest(s, [folder], IngestOptions(workers=1))
        (folder / "gait.c3d").write_bytes(c3d_header(corpus, points=1_000_000))  # changed, bad
        (folder / "more.trc").write_bytes(CASES["trc 10^6 markers claimed"](corpus))
        summary = ingest(s, [folder], IngestOptions(workers=2))
        assert {Path(f.path).name for f in summary.failed} <= {"gait.c3d", "more.trc"}
        assert "gait" in s.names()  # the stored clip survives its file's corruption
