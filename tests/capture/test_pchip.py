"""The numpy PCHIP of gap filling against scipy's PchipInterpolator (the reference)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import PchipInterpolator

from mdb.capture.pchip import pchip


@settings(max_examples=300, deadline=None)
@given(
    st.integers(2, 40),
    st.integers(1, 4),
    st.integers(0, 2**31 - 1),
    st.sampled_from(["smooth", "noise", "steps", "flat"]),
)
def test_equals_scipy(n: int, p: int, seed: int, kind: str) -> None:
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.uniform(0.01, 1.0, n))
    if kind == "smooth":
        y = np.sin(x[:, None] * rng.uniform(0.5, 3, p)) + x[:, None] ** 2 * 0.1
    elif kind == "noise":
        y = rng.normal(size=(n, p))
    elif kind == "steps":  # plateaus and sign changes: the zero-slope cases
        y = np.round(rng.normal(size=(n, p)))
    else:
        y = np.full((n, p), 1.5)
    at = np.concatenate([rng.uniform(x[0] - 0.5, x[-1] + 0.5, 50), x])  # knots, outside
    want = PchipInterpolator(x, y, axis=0)(at)
    got = pchip(x, y, at)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(y).max()))
    np.testing.assert_allclose(pchip(x, y[:, 0], at), want[:, 0], rtol=1e-12, atol=1e-12 * 10)


def test_no_overshoot_across_a_gap() -> None:
    x = np.array([0.0, 1.0, 2.0, 10.0, 11.0, 12.0])
    y = np.array([0.0, 0.0, 1.0, 1.0, 1.0, 0.0])
    got = pchip(x, y, np.linspace(0, 12, 241))
    assert got.min() >= -1e-15 and got.max() <= 1.0 + 1e-15


@pytest.mark.parametrize("module", ["mdb.capture.effectors", "mdb.capture.body"])
def test_gap_filling_does_not_import_scipy_interpolate(module: str) -> None:
    code = (
        f"import sys, {module}\n"
        "from mdb.capture.effectors import split_and_fill\n"
        "import numpy as np\n"
        "X = np.random.default_rng(0).normal(size=(100, 3)); X[40:45] = np.nan\n"
        "split_and_fill(X, np.arange(100) / 100.0, 100.0, 0.1)\n"
        "assert 'scipy.interpolate' not in sys.modules, 'imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
