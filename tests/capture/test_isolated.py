"""The isolated reader: same result as in-process, crashes and hangs become CaptureErrors.

Each test starts one child process; keep them few.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from mdb.capture import isolated, read_capture, read_capture_isolated
from mdb.errors import CaptureError

TENNIS = "kineticstoolkit/kinematics_tennis_serve_nan.c3d"


def test_same_as_in_process(corpus: Path) -> None:
    path = corpus / TENNIS
    a = read_capture_isolated(path)
    b = read_capture(path)
    assert (a.name, a.labels, a.rate, a.units, a.notes, a.path) == (
        b.name,
        b.labels,
        b.rate,
        b.units,
        b.notes,
        b.path,
    )
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.gaps, b.gaps)


def test_bad_parameter_section(corpus: Path) -> None:
    rel = "BTKData/C3DSamples/c3d.org/sample18/bad_parameter_section.c3d"
    with pytest.raises(CaptureError, match="corrupt parameter section"):
        read_capture_isolated(corpus / rel, lenient=True)


def test_crash_is_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    crash = "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)"
    monkeypatch.setattr(isolated, "worker_command", lambda req: [sys.executable, "-c", crash])
    with pytest.raises(CaptureError) as info:
        read_capture_isolated("c3d.org/sample18/bad_parameter_section.c3d", method="spawn")
    assert str(info.value) == (
        "c3d.org/sample18/bad_parameter_section.c3d: the C3D parser crashed (signal 11, SIGSEGV)"
    )


def test_hang_is_stopped(monkeypatch: pytest.MonkeyPatch) -> None:
    hang = "import time; time.sleep(30)"
    monkeypatch.setattr(isolated, "worker_command", lambda req: [sys.executable, "-c", hang])
    with pytest.raises(CaptureError, match=r"x\.trc: the TRC parser ran past the 0\.5 s timeout"):
        read_capture_isolated("x.trc", timeout=0.5, method="spawn")


def test_crash_in_forked_child_is_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    from mdb.capture import _worker

    monkeypatch.setattr(_worker, "serve", lambda request: os.kill(os.getpid(), signal.SIGSEGV))
    with pytest.raises(CaptureError) as info:
        read_capture_isolated("sample18/bad.c3d", method="fork")
    assert str(info.value) == "sample18/bad.c3d: the C3D parser crashed (signal 11, SIGSEGV)"


def test_hang_in_forked_child_is_stopped(monkeypatch: pytest.MonkeyPatch) -> None:
    from mdb.capture import _worker

    monkeypatch.setattr(_worker, "serve", lambda request: time.sleep(30))
    with pytest.raises(CaptureError, match=r"x\.trc: the TRC parser ran past the 0\.5 s timeout"):
        read_capture_isolated("x.trc", timeout=0.5, method="fork")


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_both_methods_read_the_same(corpus: Path, method: str) -> None:
    a = read_capture_isolated(corpus / TENNIS, method=method)
    b = read_capture(corpus / TENNIS)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert a.labels == b.labels and a.rate == b.rate


def _read_in_pool(path: str) -> int:
    return read_capture_isolated(path).n_frames


def test_works_from_a_pool_worker(corpus: Path) -> None:
    with ProcessPoolExecutor(max_workers=1) as pool:
        assert pool.submit(_read_in_pool, str(corpus / TENNIS)).result(timeout=60) == 1092
