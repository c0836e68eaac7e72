"""The numpy C3D reader against ezc3d, the reference, on every C3D file of the corpus.

Each file is read both ways (:func:`read_c3d_fast`, :func:`read_c3d_ezc3d`): where ezc3d reads
it and the numpy reader does too, labels, rate, units, notes and gaps are equal and positions
equal within float32 rounding; where the numpy reader hands a file over, it is one of the
files listed here (so that a file does not silently leave the fast path).
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from mdb.capture import read_capture, read_capture_isolated
from mdb.capture.c3d import read_c3d_ezc3d, read_c3d_fast
from mdb.capture.c3d_points import dec_to_float
from mdb.errors import CaptureError

C3D = "BTKData/C3DSamples/"

#: read by ezc3d, each with why the numpy reader hands it over
HANDED_OVER = {
    C3D + "c3d.org/sample06/MACsample.c3d": "data start block inside the parameter blocks",
    C3D + "c3d.org/sample10/TYPE-2.C3D": "a parameter of an undeclared group",
    C3D + "c3d.org/sample10/TYPE-4.C3D": "a parameter of an undeclared group",
    C3D + "c3d.org/sample13/Dance.c3d": "POINT:DATA_START 0, the header says 8",
    C3D + "c3d.org/sample13/golfswing.c3d": "POINT:DATA_START 0, the header says 7",
    C3D + "c3d.org/sample18/bad_parameter_section.c3d": "a corrupt parameter chain (refused there)",
    C3D + "c3d.org/sample20/phasespace_sample.c3d": "no parameter blocks",
    C3D + "c3d.org/sample24/MotionMonitorC3D.c3d": "analog count of the header != ANALOG:USED",
    C3D + "c3d.org/sample28/dynamic.C3D": "no POINT:SCALE",
    C3D + "c3d.org/sample28/standing.C3D": "no POINT:SCALE",
    C3D + "c3d.org/sample28/type1.C3D": "ANALOG:USED 6 but no ANALOG:RATE",
    C3D + "others/1123x01EMG.c3d": "no points",
    C3D + "others/561xxa01_anonym.C3D": "no POINT:SCALE",
    C3D + "others/ADemo1_rewrite_c3d_pc_float.c3d": "data start inside the parameter blocks",
    C3D + "others/ADemo1_rewrite_c3d_pc_integer.c3d": "data start inside the parameter blocks",
    C3D + "others/badParameterOffset.c3d": "a label that is not UTF-8",
    "kineticstoolkit/c3d_test_suite/others/many_analogs.c3d": "no ANALOG:RATE",
    "kineticstoolkit/walk.c3d": "a label that is not UTF-8",
}
#: ezc3d refuses these (SGI/MIPS, "not standard"): the numpy reader reads them, checked below
EZC3D_REFUSES = {
    C3D + "c3d.org/sample01/Eb015si.c3d",
    C3D + "c3d.org/sample01/Eb015sr.c3d",
    C3D + "c3d.org/sample02/sgi_int.c3d",
    C3D + "c3d.org/sample02/sgi_real.c3d",
    C3D + "c3d.org/sample22/BKINtechnologies.c3d",  # and takes ezc3d 8-27 s to say so
    C3D + "others/mocap36.c3d",
}
_CORPUS = Path(
    os.environ.get("MDB_CORPUS", Path(__file__).resolve().parents[3] / "shared/data/captures")
)
C3D_FILES = sorted(
    p.relative_to(_CORPUS).as_posix() for p in _CORPUS.rglob("*") if p.suffix.lower() == ".c3d"
)


def _either(read, path: Path, rel: str):
    try:
        return read(path, display=rel)
    except CaptureError as exc:
        return exc


def assert_same(a, b) -> None:
    assert (a.labels, a.rate, a.units, a.notes) == (b.labels, b.rate, b.units, b.notes)
    np.testing.assert_array_equal(a.gaps, b.gaps)
    np.testing.assert_allclose(a.positions, b.positions, rtol=2**-23, atol=0)
    np.testing.assert_array_equal(np.isnan(a.positions), np.isnan(b.positions))


@pytest.mark.parametrize("rel", C3D_FILES)
def test_equal_to_ezc3d(corpus: Path, rel: str) -> None:
    path = corpus / rel
    fast = _either(read_c3d_fast, path, rel)
    if rel in EZC3D_REFUSES:
        assert fast is not None and not isinstance(fast, CaptureError), fast
        return
    ref = _either(read_c3d_ezc3d, path, rel)
    if fast is None:
        assert rel in HANDED_OVER, f"{rel}: handed to ezc3d, and not listed"
        return
    assert rel not in HANDED_OVER, f"{rel}: now read by numpy; take it off HANDED_OVER"
    if isinstance(ref, CaptureError):  # both refuse it, with the same message
        assert str(fast) == str(ref)
    else:
        assert_same(fast, ref)


@pytest.mark.parametrize(
    ("sgi", "pc"),
    [
        ("sample01/Eb015si.c3d", "sample01/Eb015pi.c3d"),
        ("sample01/Eb015sr.c3d", "sample01/Eb015pr.c3d"),
        ("sample02/sgi_int.c3d", "sample02/pc_int.c3d"),
        ("sample02/sgi_real.c3d", "sample02/pc_real.c3d"),
    ],
)
def test_sgi_equals_pc(corpus: Path, sgi: str, pc: str) -> None:
    """The big-endian (MIPS) twins of Intel files, which ezc3d refuses, read identically."""
    a = read_capture(corpus / C3D / "c3d.org" / sgi)
    b = read_capture(corpus / C3D / "c3d.org" / pc)
    assert_same(a, b)


def test_dec_floats() -> None:
    # 1.0, -2.5 and 0 as a VAX F-float: high word (sign, exponent + 128, 7 mantissa bits) first
    raw = bytes([0x80, 0x40, 0, 0, 0x20, 0xC1, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(dec_to_float(raw), np.array([1.0, -2.5, 0.0], np.float32))


#: Writes a C3D with ezc3d in a fresh interpreter: after ``import faiss`` (the index, which an
#: ingest test may have loaded in this process) ezc3d's SWIG bindings refuse to write.
_WRITER = """
import sys
import ezc3d
import numpy as np

path, n_frames, n_points, trial = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
c3d = ezc3d.c3d()
c3d["parameters"]["POINT"]["RATE"]["value"] = [100]
c3d["parameters"]["POINT"]["LABELS"]["value"] = [f"M{i}" for i in range(n_points)]
c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
points = np.ones((4, n_points, n_frames))
points[:3] = np.random.default_rng(0).normal(size=(3, n_points, n_frames)) * 500
c3d["data"]["points"] = points
if trial != "-":
    end = int(trial)
    c3d.add_parameter("TRIAL", "ACTUAL_START_FIELD", [1, 0])
    c3d.add_parameter("TRIAL", "ACTUAL_END_FIELD", [end & 0xFFFF, end >> 16])
c3d.write(path)
"""


def _write_c3d(path: Path, n_frames: int, n_points: int = 54, trial_end: int | None = None) -> None:
    """A C3D written by ezc3d: ``n_points`` x ``n_frames`` random points in mm at 100 Hz,
    with ``TRIAL:ACTUAL_END_FIELD`` = ``trial_end`` when given."""
    args = [str(path), str(n_frames), str(n_points), "-" if trial_end is None else str(trial_end)]
    subprocess.run([sys.executable, "-c", _WRITER, *args], check=True, capture_output=True)


@pytest.fixture
def optotrak(tmp_path: Path) -> Path:
    """A C3D of 29 frames whose header claims 1149 (as an Optotrak export did)."""
    path = tmp_path / "optotrak.c3d"
    _write_c3d(path, 29)
    data = bytearray(path.read_bytes())
    first, last = struct.unpack("<HH", data[6:10])
    assert (first, last) == (1, 29)
    data[8:10] = struct.pack("<H", 1149)
    path.write_bytes(bytes(data))
    return path


def test_header_claims_more_frames_than_present(optotrak: Path) -> None:
    fast = read_c3d_fast(optotrak, display="optotrak.c3d")
    ref = read_c3d_ezc3d(optotrak, display="optotrak.c3d")
    assert fast is not None
    assert fast.n_frames == 29 == ref.n_frames
    note = "the header claims 1149 frames but the file holds 29: read those"
    assert note in fast.notes
    assert_same(fast, ref)
    isolated = read_capture_isolated(optotrak)
    assert isolated.n_frames == 29 and note in isolated.notes


def test_hostile_frame_count_allocates_nothing_big(optotrak: Path) -> None:
    """Claims are checked against the file size before anything is allocated."""
    data = bytearray(optotrak.read_bytes())
    data[8:10] = struct.pack("<H", 65534)  # 54 points x 65534 frames claimed: 28 MB as float32
    optotrak.write_bytes(bytes(data))
    tracemalloc.start()
    capture = read_c3d_fast(optotrak, display="optotrak.c3d")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert capture is not None and capture.n_frames == 29
    assert peak < 2_000_000, peak


def test_frame_counts_that_disagree_go_to_ezc3d(tmp_path: Path) -> None:
    """The header at its 65 535 limit, TRIAL:ACTUAL_END_FIELD saying 70 000 and POINT:FRAMES
    65 535: the numpy reader does not guess, ezc3d (the reference) decides."""
    path = tmp_path / "long.c3d"
    _write_c3d(path, 65535, n_points=2, trial_end=70000)
    data = path.read_bytes()
    start = (struct.unpack("<H", data[16:18])[0] - 1) * 512
    extra = np.ones((70000 - 65535, 2, 4), dtype="<f4")
    path.write_bytes(data[: start + 65535 * 2 * 16] + extra.tobytes())
    assert read_c3d_fast(path, display="long.c3d") is None
    assert read_capture(path).n_frames == 65535  # ezc3d's reading


def test_more_than_65535_frames_from_trial_fields(tmp_path: Path) -> None:
    """70 000 frames: the header at its 65 535 limit, TRIAL:ACTUAL_END_FIELD 70 000 and
    POINT:FRAMES wrapped to 70 000 - 65 536 = 4 464 (a 16-bit count), as c3d.org describes.
    The numpy reader reads all 70 000 frames; ezc3d reads 4 464 (POINT:FRAMES as it stands):
    a difference classified as ezc3d's, and the reason the numpy reader takes such files."""
    path = tmp_path / "long.c3d"
    _write_c3d(path, 65535, n_points=2, trial_end=70000)
    data = bytearray(path.read_bytes())
    at = data.find(b"FRAMES", (data[0] - 1) * 512) + len(b"FRAMES")
    assert struct.unpack_from("<bBh", data, at + 2) == (2, 0, -1)  # int16, scalar, 65 535
    struct.pack_into("<H", data, at + 4, 70000 & 0xFFFF)
    start = (struct.unpack("<H", data[16:18])[0] - 1) * 512
    extra = np.ones((70000 - 65535, 2, 4), dtype="<f4")
    extra[:, :, :3] = 7.0
    path.write_bytes(bytes(data[: start + 65535 * 2 * 16]) + extra.tobytes())
    fast = read_c3d_fast(path, display="long.c3d")
    assert fast is not None and fast.n_frames == 70000 and fast.notes == ()
    np.testing.assert_array_equal(fast.positions[-1], np.full((2, 3), 7e-3))
    assert read_c3d_ezc3d(path, display="long.c3d").n_frames == 4464
