"""Every corpus file reads with plausible values, or fails with its own one-line error."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mdb.capture import read_capture
from mdb.capture.base import Capture
from mdb.errors import CaptureError

C3D = "BTKData/C3DSamples/"


def test_corpus_present(corpus: Path, known_bad: dict[str, str]) -> None:
    files = [p.relative_to(corpus).as_posix() for p in corpus.rglob("*") if p.is_file()]
    assert len(files) > 100, f"only {len(files)} files under {corpus}"
    missing = sorted(set(known_bad) - set(files))
    assert not missing, f"known-bad files missing from the corpus: {missing}"


def test_reads_plausibly(good_file: str, read_corpus) -> None:
    rel = good_file
    capture = read_corpus(rel)
    assert isinstance(capture, Capture), f"{rel}: {capture}"
    n, p = capture.n_frames, capture.n_points
    assert n >= 1 and p >= 1
    assert capture.positions.shape == (n, p, 3)
    assert capture.positions.dtype == np.float64
    assert capture.gaps.shape == (n, p)
    assert np.isnan(capture.positions[capture.gaps]).all()
    assert np.isfinite(capture.positions[~capture.gaps]).all()
    assert capture.times.shape == (n,) and capture.times[0] == 0.0
    assert 20.0 <= capture.rate <= 1000.0
    assert capture.units in ("mm", "cm", "m", "in", "cmu", "tablet")
    assert len(capture.labels) == p == len(set(capture.labels))
    valid = capture.positions[~capture.gaps]
    if valid.size:  # a human-scale scene, in metres
        assert np.abs(valid).max() < 20.0
        spread = valid.max(axis=0) - valid.min(axis=0)
        assert spread.max() > 0.005 or n == 1 or p == 1


def test_known_bad_file_error(
    bad_file: str,
    read_corpus,
    known_bad: dict[str, str],
) -> None:
    rel = bad_file
    error = read_corpus(rel)
    assert isinstance(error, CaptureError), f"{rel} was read: {error}"
    message = str(error)
    assert "\n" not in message
    assert message.split(": ", 1)[0].endswith(rel)  # starts with the path as given
    assert known_bad[rel] in message


def test_known_values(read_corpus) -> None:
    tennis = read_corpus("kineticstoolkit/kinematics_tennis_serve.c3d")
    assert (tennis.n_frames, tennis.rate, tennis.units) == (1092, 50.0, "m")
    sprint = read_corpus("kineticstoolkit/kinematics_basket_sprint.c3d")
    assert (sprint.n_frames, sprint.rate) == (3678, 120.0)
    pymo = read_corpus("PyMO/AV_8Walk_Meredith_HVHA_Rep1.bvh")
    assert (pymo.n_frames, pymo.rate) == (1064, 120.0)
    hole = read_corpus(C3D + "PiG/PiG_Calibration-FlatFoot-Hole.c3d")
    assert hole.gaps.any()
    fp = read_corpus(C3D + "c3d.org/sample15/FP1.C3D")
    assert fp.units == "m" and any("'mete'" in n for n in fp.notes)
    gait = read_corpus("BTKData/TRCSamples/Gait.trc")
    assert gait.n_points == 33 and any("66 markers" in n for n in gait.notes)
    svc = read_corpus("BDALab-handwriting/jack_M_0006.svc")
    assert svc.units == "tablet" and 100 < svc.rate < 150
    assert np.all(svc.positions[:, 0, 2] == 0.0)


def test_non_ascii_path(corpus: Path) -> None:
    folder = corpus / "BTKData/C3DSamples/others/Я могу есть стекло"
    capture = read_capture(folder / "оно мне не вредит.c3d")
    twin = read_capture(corpus / "BTKData/C3DSamples/others/shd01.c3d")
    assert capture.name == "оно мне не вредит"
    np.testing.assert_array_equal(capture.positions, twin.positions)


def test_tennis_c3d_equals_csv(read_corpus) -> None:
    c3d = read_corpus("kineticstoolkit/kinematics_tennis_serve.c3d")
    csv = read_corpus("kineticstoolkit/kinematics_tennis_serve.csv")
    assert csv.units == "m" and csv.rate == c3d.rate and csv.n_frames == c3d.n_frames
    bare = [lab.split(":")[-1] for lab in c3d.labels]
    for label in ("RWRA", "RWRB", "RFIN", "C7"):
        a = c3d.positions[:, bare.index(label)]
        b = csv.positions[:, csv.labels.index(label)]
        np.testing.assert_allclose(a, b, atol=1e-6)


@pytest.mark.parametrize("encoding", ["Eb015pi.c3d", "Eb015vr.c3d", "Eb015vi.c3d", "Eb015sr.c3d"])
def test_sample01_encodings_agree(encoding: str, read_corpus) -> None:
    ref = read_corpus(C3D + "c3d.org/sample01/Eb015pr.c3d")
    other = read_corpus(C3D + f"c3d.org/sample01/{encoding}")
    assert other.labels == ref.labels and other.rate == ref.rate
    np.testing.assert_array_equal(other.gaps, ref.gaps)
    # Integer files store round(value / scale): within half a scale step (0.083 mm).
    np.testing.assert_allclose(other.positions, ref.positions, atol=0.5 * 0.0834e-3, equal_nan=True)


def test_cmu_and_scaled_bvh_agree(read_corpus) -> None:
    cmu = read_corpus("bvh11-cmu131/131_01.bvh")
    scaled = read_corpus("bvh11-cmu131/scaled_131_01.bvh")
    assert (cmu.units, scaled.units) == ("cmu", "m")
    assert cmu.labels == scaled.labels and cmu.positions.shape[1:] == scaled.positions.shape[1:]
    # scaled_131_01 holds one frame more (994 vs 995); compare the common frames.
    n = min(cmu.n_frames, scaled.n_frames)
    np.testing.assert_allclose(cmu.positions[:n], scaled.positions[:n], atol=2e-3)
