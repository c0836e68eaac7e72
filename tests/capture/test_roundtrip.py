"""Files written by ezc3d and by mdb's own writers read back identically (#21 item 3).

ezc3d writes float storage only (``POINT:SCALE`` -1) and at most 65 535 frames (its writer
records no ``POINT:LONG_FRAMES``), so integer storage and longer files are covered by the
corpus files of the differential tests instead (c3d.org sample01/02: Intel and DEC integers).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mdb.capture import UNIT_SCALE, read_capture
from mdb.compose.output import write_c3d, write_csv
from mdb.compose.records import Composition, Side
from tests.capture.ezc3d_writer import write_c3d as ezc3d_write

RATES = st.sampled_from([25.0, 50.0, 60.0, 100.0, 120.0, 148.0, 200.0, 240.0, 1000.0])


@st.composite
def captures(draw: st.DrawFn) -> dict[str, object]:
    n_points = draw(st.integers(1, 4))
    n_frames = draw(st.integers(1, 40))
    unit = draw(st.sampled_from(["mm", "m"]))
    prefix = draw(st.sampled_from(["", "Subject:", "P01:"]))
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    spread = 1000.0 if unit == "mm" else 1.0
    coords = rng.normal(0.0, spread, size=(n_frames, n_points, 3))
    nan_gaps = rng.random((n_frames, n_points)) < draw(st.sampled_from([0.0, 0.2]))
    residual_gaps = rng.random((n_frames, n_points)) < draw(st.sampled_from([0.0, 0.2]))
    return {
        "rate": draw(RATES),
        "unit": unit,
        "labels": [f"{prefix}M{i}" for i in range(n_points)],
        "coords": coords,
        "nan_gaps": nan_gaps,
        "residual_gaps": residual_gaps & ~nan_gaps,
    }


def _write_ezc3d(path: Path, spec: dict[str, object]) -> None:
    coords = np.asarray(spec["coords"])
    n_frames, n_points, _ = coords.shape
    points = np.ones((4, n_points, n_frames))
    points[:3] = coords.transpose(2, 1, 0)
    points[:3, np.asarray(spec["nan_gaps"]).T] = np.nan
    residuals = np.zeros((1, n_points, n_frames))
    residuals[0, np.asarray(spec["residual_gaps"]).T] = -1.0
    ezc3d_write(
        path,
        rate=float(spec["rate"]),  # type: ignore[arg-type]
        labels=list(spec["labels"]),  # type: ignore[call-overload]
        units=str(spec["unit"]),
        points=points,
        residuals=residuals,
    )


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(captures())
def test_ezc3d_written_files_read_back(spec: dict[str, object]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "written.c3d"
        _write_ezc3d(path, spec)
        capture = read_capture(path)
    coords = np.asarray(spec["coords"])
    gaps = np.asarray(spec["nan_gaps"]) | np.asarray(spec["residual_gaps"])
    assert capture.labels == tuple(spec["labels"])  # type: ignore[arg-type]
    assert capture.rate == spec["rate"] and capture.units == spec["unit"]
    assert capture.n_frames == coords.shape[0]
    np.testing.assert_array_equal(capture.gaps, gaps)
    # float32 storage, then the unit: exactly what was written
    expected = coords.astype(np.float32).astype(np.float64) * UNIT_SCALE[str(spec["unit"])]
    expected[gaps] = np.nan
    np.testing.assert_array_equal(capture.positions, expected)
    np.testing.assert_allclose(capture.times, np.arange(coords.shape[0]) / capture.rate)


def _composition(times: np.ndarray, coords: np.ndarray, rate: float) -> Composition:
    sides = tuple(
        Side(side=s, clips=("clip",), times=times, coords=coords[:, k])
        for k, s in enumerate("RL"[: coords.shape[1]])
    )
    return Composition(
        items=("clip",), spans=((0.0, float(times[-1])),), sides=sides, rate=rate, up="z"
    )


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rate=RATES, sides=st.integers(1, 2), n=st.integers(2, 30), seed=st.integers(0, 2**16))
def test_mdb_writers_read_back(rate: float, sides: int, n: int, seed: int) -> None:
    """mdb's composer output (CSV and C3D, mm) read by mdb: one target per frame, so the
    written path is the targets themselves."""
    rng = np.random.default_rng(seed)
    times = np.arange(n) / rate
    coords = rng.uniform(-2.0, 2.0, size=(n, sides, 3))
    comp = _composition(times, coords, rate)
    with tempfile.TemporaryDirectory() as tmp:
        c3d_path, csv_path = Path(tmp) / "out.c3d", Path(tmp) / "out.csv"
        write_c3d(comp, c3d_path)
        write_csv(comp, csv_path)
        from_c3d = read_capture(c3d_path)
        from_csv = read_capture(csv_path)
    for capture in (from_c3d, from_csv):
        assert capture.n_frames == n and capture.n_points == sides
        assert capture.rate == rate and capture.units == "mm"
        assert not capture.gaps.any()
    # C3D: float32 millimetres; CSV: 6 decimals of millimetres
    np.testing.assert_allclose(from_c3d.positions, coords, rtol=0, atol=4e-7 * 2.0)
    np.testing.assert_allclose(from_csv.positions, coords, rtol=0, atol=5e-10)
    assert from_c3d.labels == from_csv.labels
