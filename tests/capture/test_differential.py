"""mdb's readers against independent readers on every corpus file (#21 item 1).

C3D: against ezc3d, and against the ``c3d`` package where ezc3d refuses the file. BVH: against
a plain per-joint forward kinematics on scipy rotations. TRC and CSV: against
``np.genfromtxt`` of the same columns. Every difference is classified in the tables below; a
difference that is not in them fails, and so does an entry that no longer holds.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from mdb.capture import UNIT_SCALE, read_capture
from mdb.errors import CaptureError
from tests.capture.conftest import KNOWN_BAD, corpus_files
from tests.capture.ezc3d_writer import write_c3d
from tests.capture.reference import (
    bvh_reference,
    c3d_reference,
    classify,
    compare,
    csv_reference,
    ezc3d_reference,
    tolerance,
    trc_reference,
)

C3D = "BTKData/C3DSamples/"
PIG = C3D + "PiG/"
DROPPED = ("model outputs dropped",)
ZEROS = ("0 0 0 read as gaps",)

#: C3D files that mdb reads differently from ezc3d, each for a documented reason:
#: "model outputs dropped": Plug-in-Gait angles, forces, moments, powers listed in POINT:ANGLES...
#: are not positions (docs/capture.md); "0 0 0 read as gaps": the C3D convention that a point
#: exactly at the origin is missing (ezc3d gives the zeros as they are stored).
C3D_DIFFERENCES: dict[str, tuple[str, ...]] = {
    PIG + "PiG_Calibration-FlatFoot-Full.c3d": DROPPED,
    PIG + "PiG_Calibration-FlatFoot-Hole.c3d": DROPPED,
    PIG + "PiG_Calibration-FlatFoot-One.c3d": DROPPED,
    PIG + "PiG_Calibration2-NoOption.c3d": DROPPED,
    PIG + "PiG_Calibration3_FF.c3d": DROPPED,
    PIG + "PiG_Calibration3_FF_N18.c3d": DROPPED,
    PIG + "PiG_Calibration3_noFF.c3d": DROPPED,
    PIG + "PiG_Motion-FlatFoot-Full.c3d": DROPPED,
    PIG + "PiG_Motion-FlatFoot-Hole.c3d": DROPPED,
    PIG + "PiG_Motion-FlatFoot-One.c3d": DROPPED,
    PIG + "PiG_Motion3_FF.c3d": DROPPED,
    PIG + "PiG_Motion3_FF_N18.c3d": DROPPED,
    PIG + "PiG_Motion3_noFF.c3d": DROPPED,
    C3D + "c3d.org/sample04/sub_labels.c3d": DROPPED,
    C3D + "c3d.org/sample09/PlugInC3D.c3d": DROPPED,
    C3D + "c3d.org/sample28/dynamic.C3D": ZEROS,
    C3D + "c3d.org/sample28/type1.C3D": ZEROS,
    C3D + "others/561xxa01_anonym.C3D": ZEROS,
    C3D + "others/FunctionalLHip.c3d": ZEROS,
    C3D + "others/FunctionalStatic.c3d": DROPPED + ZEROS,
    C3D + "others/FunctionalWalk.c3d": DROPPED,
    C3D + "others/parameterOverflow.c3d": DROPPED + ZEROS,
    "kineticstoolkit/walk.c3d": DROPPED,
}

SGI = "MIPS processor type not supported"
#: C3D files mdb refuses: (fragment of mdb's message, what ezc3d does with the file).
C3D_REFUSED: dict[str, tuple[str, str]] = {
    C3D + "c3d.org/sample06/MACsample.c3d": (SGI, "refuses: SGI/MIPS"),
    C3D + "c3d.org/sample13/Dance.c3d": ("OFFSET parameter is not an INT", "refuses"),
    C3D + "c3d.org/sample13/golfswing.c3d": ("OFFSET parameter is not an INT", "refuses"),
    C3D + "c3d.org/sample18/bad_parameter_section.c3d": (
        "corrupt parameter section",
        "refuses (crashes when told to ignore bad formatting)",
    ),
    C3D + "c3d.org/sample20/phasespace_sample.c3d": ("holds no 3D points", "no points"),
    C3D + "others/1123x01EMG.c3d": ("holds no 3D points", "no points (analog only)"),
    C3D + "others/Analysis.c3d": (
        "holds only model outputs",
        "reads 24 points, all model outputs (POINT:ANGLES...)",
    ),
    C3D + "others/Empty.c3d": ("the file is empty", "refuses: empty"),
    C3D + "others/badParameterOffset.c3d": ("not standard", "refuses"),
}


#: C3D files mdb reads (its numpy points reader) that neither ezc3d nor the ``c3d`` package
#: reads, so nothing independent to compare with: why each has no reference.
C3D_UNREFERENCED: dict[str, str] = {
    C3D + "others/mocap36.c3d": "ezc3d: 'not standard'; c3d package: a truncated parameter",
}


#: C3D files ezc3d refuses only after a long parse: the ``c3d`` package is their reference at
#: once (ezc3d 1.7.2 spends about 27 s on this one before "The format is not standard", a
#: tenth of the whole suite).
EZC3D_SLOW_REFUSAL: dict[str, str] = {
    C3D + "c3d.org/sample22/BKINtechnologies.c3d": "ezc3d: 'not standard' after ~27 s",
}


def _files(suffix: str) -> list[str]:
    return [f for f in corpus_files() if f.lower().endswith(suffix)]


@pytest.mark.parametrize("rel", _files(".c3d"))
def test_c3d_against_ezc3d(rel: str, corpus: Path, read_corpus) -> None:
    path = corpus / rel
    capture = read_corpus(rel)  # shared with test_corpus: each file is parsed once a session
    if isinstance(capture, CaptureError):
        assert rel in C3D_REFUSED, f"{rel}: mdb refuses it, unexplained: {capture}"
        assert C3D_REFUSED[rel][0] in str(capture)
        return
    assert rel not in C3D_REFUSED, f"{rel}: now read; remove it from C3D_REFUSED"
    try:
        if rel in EZC3D_SLOW_REFUSAL:
            raise RuntimeError(EZC3D_SLOW_REFUSAL[rel])
        ref = ezc3d_reference(path)
    except (RuntimeError, OSError, ValueError) as exc:  # ezc3d refuses: the c3d package decides
        if rel in C3D_UNREFERENCED:
            assert capture.n_frames > 0 and capture.n_points > 0
            return
        ref = c3d_reference(path)
        assert classify(capture, ref) == C3D_DIFFERENCES.get(rel, ()), f"{rel} ({exc})"
        return
    tags = classify(capture, ref)
    assert tags == C3D_DIFFERENCES.get(rel, ()), f"{rel}: {compare(capture, ref)}"
    assert capture.rate == pytest.approx(ref.rate)
    if "model outputs dropped" in tags:
        assert any("dropped" in n and "model outputs" in n for n in capture.notes)


@pytest.mark.parametrize(
    "rel",
    [
        C3D + "c3d.org/sample01/Eb015pi.c3d",  # integer storage, Intel
        C3D + "c3d.org/sample02/DEC_INT.C3D",  # integer storage, DEC
        C3D + "c3d.org/sample02/Dec_real.c3d",  # float storage, DEC
        C3D + "others/Gait.c3d",
        "kineticstoolkit/kinematics_tennis_serve_nan.c3d",  # gaps as NaN, metres
        "kineticstoolkit/c3d_test_suite/others/duplicate_labels.c3d",
    ],
)
def test_c3d_against_the_c3d_package(rel: str, corpus: Path) -> None:
    """A second independent reader where ezc3d is the one in question (processor formats,
    integer scaling, NaN gaps, duplicate labels)."""
    path = corpus / rel
    capture = read_capture(path)
    try:
        ref = c3d_reference(path)
    except ValueError:  # c3d 0.6 miscounts points where POINT:USED < LABELS
        ref = None
    if ref is not None:
        cmp = compare(capture, ref)
        assert not cmp.only_mdb and cmp.frames[0] == cmp.frames[1]
        assert cmp.max_error_m <= max(tolerance(ref), 2e-7), cmp
    ez = ezc3d_reference(path)
    assert classify(capture, ez) == ()


def _optotrak_like(path: Path, claimed: int, present: int) -> None:
    """A float C3D with ``present`` frames whose header claims ``claimed`` (as Optotrak
    exports do: the header counts the whole trial, the file holds what was kept)."""
    points = np.ones((4, 2, present))
    points[:3] = np.arange(present)[None, None, :] + 10.0
    write_c3d(path, rate=100.0, labels=["RWR", "LWR"], units="mm", points=points)
    data = bytearray(path.read_bytes())
    data[8:10] = struct.pack("<H", claimed)  # last frame, 1-based
    path.write_bytes(bytes(data))


def test_c3d_header_claims_more_frames_than_present(tmp_path: Path) -> None:
    path = tmp_path / "optotrak.c3d"
    _optotrak_like(path, claimed=1149, present=29)
    capture = read_capture(path)
    assert capture.n_frames == 29
    np.testing.assert_allclose(capture.positions[:, 0, 0], (np.arange(29) + 10.0) / 1000.0)
    assert any("1149" in n for n in capture.notes)


@pytest.mark.parametrize("rel", _files(".bvh"))
def test_bvh_against_scipy_fk(rel: str, corpus: Path) -> None:
    path = corpus / rel
    capture = read_capture(path)
    ref = bvh_reference(path, UNIT_SCALE[capture.units])
    assert list(capture.labels) == ref.labels
    assert capture.rate == pytest.approx(ref.rate, rel=1e-4)
    dropped = ref.positions.shape[0] - capture.n_frames
    assert dropped == (1 if any("frame 0 dropped" in n for n in capture.notes) else 0)
    np.testing.assert_allclose(capture.positions, ref.positions[dropped:], rtol=0, atol=1e-9)


@pytest.mark.parametrize("rel", [f for f in _files(".trc") if f not in KNOWN_BAD])
def test_trc_against_genfromtxt(rel: str, corpus: Path) -> None:
    """The TRC files mdb reads (the refused ones are checked by test_corpus)."""
    path = corpus / rel
    capture = read_capture(path)
    ref = trc_reference(path, UNIT_SCALE[capture.units])
    assert list(capture.labels) == ref.labels
    assert capture.rate == ref.rate
    np.testing.assert_array_equal(capture.positions, ref.positions)


@pytest.mark.parametrize("rel", _files(".csv"))
def test_csv_against_genfromtxt(rel: str, corpus: Path) -> None:
    path = corpus / rel
    capture = read_capture(path)
    ref = csv_reference(path, UNIT_SCALE[capture.units])
    assert [lab.lower() for lab in capture.labels] == [lab.lower() for lab in ref.labels]
    assert capture.rate == pytest.approx(ref.rate)
    np.testing.assert_array_equal(capture.positions, ref.positions)
