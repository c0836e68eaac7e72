"""Readers on small inline files: BVH forward kinematics, CSV column names, TRC quirks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mdb.capture import SUFFIXES, read_capture
from mdb.errors import CaptureError

BVH = """HIERARCHY
ROOT Hips
{{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition {order}
\tJOINT Arm
\t{{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{{
\t\t\tOFFSET 10 0 0
\t\t}}
\t}}
}}
MOTION
Frames:\t2
Frame Time: .0083333
1 2 3 {root0} 0 0 0
0 0 0 {root1} 0 0 0
"""


def _bvh(tmp_path: Path, order: str, root0: str, root1: str) -> Path:
    path = tmp_path / "tiny.bvh"
    path.write_text(BVH.format(order=order, root0=root0, root1=root1))
    return path


def test_bvh_forward_kinematics_orders(tmp_path: Path) -> None:
    # Root rotated Z=90 then X=90: ZXY applies Rz @ Rx @ Ry, ZYX applies Rz @ Ry @ Rx.
    path = _bvh(tmp_path, "Zrotation Xrotation Yrotation", "90 90 0", "0 0 0")
    cap = read_capture(path, units="m")
    assert cap.rate == 120.0 and cap.labels == ("Hips", "Arm", "Arm_End")
    np.testing.assert_allclose(cap.positions[0, 0], [1, 2, 3])
    # Rz(90) @ Rx(90) maps y -> z, x -> y: Arm at (1,2,3) + (0,0,10); End at + (0,10,0).
    np.testing.assert_allclose(cap.positions[0, 1], [1, 2, 13], atol=1e-12)
    np.testing.assert_allclose(cap.positions[0, 2], [1, 12, 13], atol=1e-12)
    np.testing.assert_allclose(cap.positions[1], [[0, 0, 0], [0, 10, 0], [10, 10, 0]], atol=1e-12)

    path = _bvh(tmp_path, "Zrotation Yrotation Xrotation", "0 90 90", "0 0 0")
    zyx = read_capture(path, units="m").positions[0]
    path = _bvh(tmp_path, "Zrotation Xrotation Yrotation", "0 90 90", "0 0 0")
    zxy = read_capture(path, units="m").positions[0]
    # ZYX "0 90 90" is Ry(90) @ Rx(90): the Arm offset (0, 10, 0) goes to z, then to +x.
    np.testing.assert_allclose(zyx[1], [11, 2, 3], atol=1e-12)
    # ZXY "0 90 90" is Rx(90) @ Ry(90): Ry keeps the offset, Rx sends it to +z.
    np.testing.assert_allclose(zxy[1], [1, 2, 13], atol=1e-12)


def test_bvh_units_guess_and_errors(tmp_path: Path) -> None:
    path = _bvh(tmp_path, "Zrotation Xrotation Yrotation", "0 0 0", "0 0 0")
    cap = read_capture(path)  # rest extent 10 units: cmu (0.56 m) or in (0.25 m)
    assert cap.units in ("cmu", "in") and any("rest-pose" in n for n in cap.notes)
    bad = tmp_path / "bad.bvh"
    bad.write_text(BVH.format(order="Zrotation Qrotation Yrotation", root0="0 0 0", root1="0 0 0"))
    with pytest.raises(CaptureError, match=r"bad\.bvh: malformed BVH hierarchy: unknown channel"):
        read_capture(bad)
    huge = tmp_path / "huge.bvh"
    huge.write_text(
        BVH.format(order="Zrotation Xrotation Yrotation", root0="0 0 0", root1="0 0 0").replace(
            "Frames:\t2", "Frames: 99999999"
        )
    )
    # 'Frames:' larger than the rows present: the frames present are read (#21).
    cap = read_capture(huge)
    assert cap.n_frames == 2
    assert "'Frames: 99999999' but 2 frames found: read the frames present" in cap.notes


@pytest.mark.parametrize(
    "header",
    [
        "time,RWRA_x,RWRA_y,RWRA_z",
        "Time,rwra.X,rwra.Y,rwra.Z",
        "t,RWRA X,RWRA Y,RWRA Z",
        "time_s,RWRA[0],RWRA[1],RWRA[2]",
    ],
)
def test_csv_column_variants(tmp_path: Path, header: str) -> None:
    path = tmp_path / "clip.CSV"
    path.write_text(header + "\n0,1,2,3\n0.01,4,,6\n0.02,7,8,9\n")
    cap = read_capture(path)
    assert cap.units == "mm" and cap.rate == 100.0 and cap.n_points == 1
    assert cap.labels[0].lower() == "rwra"
    np.testing.assert_allclose(cap.positions[0, 0], [0.001, 0.002, 0.003])
    assert cap.gaps[:, 0].tolist() == [False, True, False]


def test_csv_kineticstoolkit_metres_and_rate(tmp_path: Path) -> None:
    path = tmp_path / "k.csv"
    path.write_text("RWRA[0],RWRA[1],RWRA[2],RWRA[3]\n0.1,0.2,0.3,1\n0.4,0.5,0.6,1\n")
    with pytest.raises(CaptureError, match=r"k\.csv: no time column"):
        read_capture(path)
    cap = read_capture(path, rate=50.0)
    assert cap.units == "m" and cap.rate == 50.0
    np.testing.assert_allclose(cap.positions[1, 0], [0.4, 0.5, 0.6])


def test_csv_errors(tmp_path: Path) -> None:
    path = tmp_path / "x.csv"
    path.write_text("time,a,b\n0,1,2\n")
    with pytest.raises(CaptureError, match=r"x\.csv: no point columns"):
        read_capture(path)
    path.write_text("time,p_x,p_y,p_z\n0,1,oops,3\n")
    with pytest.raises(CaptureError, match=r"x\.csv: line 2: 'oops' is not a number"):
        read_capture(path)


TRC = (
    "PathFileType\t4\t(X/Y/Z)\tx.trc\n"
    "DataRate\t\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
    "100\t\t100\t{frames}\t5\tmm\n"
    "Frame#\tTime\tRWRA\t\t\tRWRB\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
    "\n"
    "23\t0.22\t1\t2\t3\t4\t5\t6\t99\n"
    "24\t0.23\t1\t2\t3\t\t\t\n"
)


def test_trc_tolerant(tmp_path: Path) -> None:
    path = tmp_path / "x.trc"
    path.write_text(TRC.format(frames=2))
    cap = read_capture(path)
    assert cap.labels == ("RWRA", "RWRB") and cap.n_frames == 2 and cap.rate == 100.0
    assert cap.gaps.tolist() == [[False, False], [False, True]]
    np.testing.assert_allclose(cap.times, [0.0, 0.01])
    assert any("5 markers" in n for n in cap.notes)
    assert any("first frame is 23" in n for n in cap.notes)
    # A header claiming more frames than the rows present: the rows present are read (#21).
    path.write_text(TRC.format(frames=10**9))
    cap = read_capture(path)
    assert cap.n_frames == 2
    assert "header says 1000000000 frames, 2 rows found: read the rows present" in cap.notes


def test_max_frames_and_suffix(tmp_path: Path) -> None:
    path = tmp_path / "x.trc"
    path.write_text(TRC.format(frames=2))
    with pytest.raises(CaptureError, match="more than the limit of 1"):
        read_capture(path, max_frames=1)
    other = tmp_path / "x.xyz"
    other.write_text("1")
    with pytest.raises(CaptureError, match=r"x\.xyz: unsupported file type '\.xyz'"):
        read_capture(other)
    with pytest.raises(CaptureError, match="no such file"):
        read_capture(tmp_path / "missing.c3d")
    assert SUFFIXES == (".amc", ".bvh", ".c3d", ".csv", ".mvnx", ".svc", ".trc", ".tsv")


def test_units_override_and_unknown(tmp_path: Path) -> None:
    path = tmp_path / "x.trc"
    path.write_text(TRC.format(frames=2))
    cap = read_capture(path, units="cm")
    np.testing.assert_allclose(cap.positions[0, 0], [0.01, 0.02, 0.03])
    with pytest.raises(CaptureError, match="unknown units 'furlong'"):
        read_capture(path, units="furlong")


@pytest.mark.parametrize("suffix", [".trc", ".csv", ".bvh"])
def test_binary_text_file_is_one_line_error(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"bin{suffix}"
    path.write_bytes(b"time,a_x,a_y,a_z\n0,1\x00,2,3\n")
    with pytest.raises(CaptureError, match=r"bin\.\w+: is a binary file, not text$"):
        read_capture(path)


def test_text_file_read_as_it_is_when_its_size_changed(tmp_path: Path, monkeypatch) -> None:
    """A file that grew or shrank after its size was taken is read as it is then."""
    from mdb.capture import _common

    path = tmp_path / "grew.csv"
    path.write_text("time,a_x,a_y,a_z\n0,1,2,3\n0.01,4,5,6\n")
    size = path.stat().st_size
    for told in (size - 7, size + 7):
        monkeypatch.setattr(_common, "file_size", lambda p, d, told=told: told)
        buf = _common.read_buffer(path, "grew.csv")
        assert buf.tobytes() == path.read_bytes()


def test_csv_quoted_cells_read_as_unquoted(tmp_path: Path) -> None:
    """Quoted numbers (some spreadsheets quote every cell) read as the bare numbers do."""
    rows = ["time,a_x,a_y,a_z", "0,1,2,3", "0.01,4,5,6", "0.02,7,8,9"]
    bare, quoted = tmp_path / "bare.csv", tmp_path / "quoted.csv"
    bare.write_text("\n".join(rows) + "\n")
    quoted.write_text("\n".join(",".join(f'"{c}"' for c in r.split(",")) for r in rows) + "\n")
    a, b = read_capture(bare), read_capture(quoted)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert a.rate == b.rate == 100.0
