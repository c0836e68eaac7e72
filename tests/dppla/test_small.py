"""The numpy path for small problems (``mdb.dppla.small``) finds the compiled solver's optimum."""

from __future__ import annotations

import math
import subprocess
import sys
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mdb import InfeasibleError
from mdb.dppla import _kernels as kr
from mdb.dppla import approximate, layered_reference, small, solve
from mdb.dppla.approximation import Approximation
from tests.dppla.paths import forced

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def both(X: np.ndarray, **kwargs: object) -> tuple[Approximation, Approximation]:
    with forced("small"):
        s = approximate(X, **kwargs)  # type: ignore[arg-type]
    with forced("compiled"):
        c = approximate(X, **kwargs)  # type: ignore[arg-type]
    return s, c


@st.composite
def trajectories(draw, max_n: int = 60) -> np.ndarray:
    """Random walks, smooth curves, noise, constant and duplicated samples, p = 1 to 6."""
    n = draw(st.integers(2, max_n))
    p = draw(st.integers(1, 6))
    kind = draw(st.sampled_from(["walk", "smooth", "noise", "constant", "duplicates", "rounded"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    scale = draw(st.sampled_from([1e-3, 1.0, 1e3]))
    X: np.ndarray
    if kind == "walk":
        X = np.cumsum(rng.normal(size=(n, p)), axis=0)
    elif kind == "smooth":
        t = np.linspace(0, rng.uniform(1, 12), n)[:, None]
        X = np.sin(t * rng.uniform(0.5, 2, p) + rng.uniform(0, 6, p))
    elif kind == "noise":
        X = rng.normal(size=(n, p))
    elif kind == "constant":
        X = np.repeat(rng.normal(size=(1, p)), n, axis=0)
    elif kind == "duplicates":
        X = np.repeat(np.cumsum(rng.normal(size=(n, p)), axis=0), rng.integers(1, 4, n), axis=0)
        X = X[:n]
    else:
        X = np.round(np.cumsum(rng.normal(size=(n, p)), axis=0))
    return X * scale + rng.normal(size=p) * scale * 10


@st.composite
def problems(draw) -> tuple[np.ndarray, int, int]:
    """A trajectory, K and a band, sometimes one sample short of feasible."""
    X = draw(trajectories())
    n = len(X)
    K = draw(st.integers(2, n))
    smallest = math.ceil((n - 1) / (K - 1))
    band = draw(st.integers(max(1, smallest - 1), max(smallest, n - 1)))
    return X, K, band


def _spread(X: np.ndarray) -> float:
    """The SSE of the mean: the scale of a tolerance."""
    return float(np.sum((X - X.mean(axis=0)) ** 2))


def _tiny(X: np.ndarray) -> float:
    """An SSE at the rounding of the interpolation: eps-level relative to the values."""
    return 1e-12 * float(np.abs(X).max()) ** 2 * len(X) + 1e-300


@SETTINGS
@given(problems())
def test_same_optimum_as_the_compiled_solver_and_the_reference(problem):
    X, K, band = problem
    n = len(X)
    if math.ceil((n - 1) / (K - 1)) > band:
        for path in ("small", "compiled"):
            with forced(path), pytest.raises(InfeasibleError, match="smallest feasible band"):
                approximate(X, n_targets=K, band=band)
        with pytest.raises(InfeasibleError, match="smallest feasible band"):
            layered_reference(X, n_targets=K, band=band)
        return
    s, c = both(X, n_targets=K, band=band)
    r = layered_reference(X, n_targets=K, band=band)
    assert s.solver == "small"
    assert c.solver != "small"
    assert s.n_targets == K and s.band == c.band == band
    assert s.indices[0] == 0 and s.indices[-1] == n - 1
    assert np.all(np.diff(s.indices) >= 1) and np.diff(s.indices).max() <= band
    np.testing.assert_array_equal(s.points, X[s.indices])
    tiny = _tiny(X)
    assert s.sse == pytest.approx(c.sse, rel=1e-9, abs=tiny)
    assert s.sse == pytest.approx(r.sse, rel=1e-9, abs=tiny)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    trajectories(),
    st.sampled_from([0.0, 0.3, 0.5, 0.65, 0.85, 0.95]),
    st.sampled_from([None, "auto"]),
)
def test_rate_mode_with_the_paper_and_auto_band(X, rate, band):
    s, c = both(X, rate=rate, band=band)
    assert s.solver == "small"
    assert (s.n_targets, s.band) == (c.n_targets, c.band)
    assert s.sse == pytest.approx(c.sse, rel=1e-9, abs=_tiny(X))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    trajectories(),
    st.sampled_from([0.0, 1e-3, 1e-2, 0.1, 0.3, 1.0]),
    st.sampled_from([None, "auto", 3, 10]),
)
def test_tolerance_mode_gives_the_same_fewest_targets(X, relative, band):
    tol = relative * math.sqrt(_spread(X) / len(X))
    s, c = both(X, tolerance=tol, band=band)
    assert s.solver == "small"
    assert (s.n_targets, s.band) == (c.n_targets, c.band)
    assert s.sse == pytest.approx(c.sse, rel=1e-9, abs=_tiny(X))


@pytest.mark.parametrize("p", [1, 3, 6, 9])
@pytest.mark.parametrize("band", [1, 4, 14, 64, 199])
def test_cost_table_and_sse_match_the_kernels(p, band):
    rng = np.random.default_rng(p * 1000 + band)
    X = np.cumsum(rng.normal(size=(200, p)), axis=0) * 1e-2
    Xc = X - X.mean(axis=0)
    C, ref = small.cost_table(Xc, band), kr.cost_table(Xc, band)
    np.testing.assert_array_equal(np.isinf(C), np.isinf(ref))
    np.testing.assert_allclose(C, ref, rtol=1e-12, atol=1e-15)
    idx = np.unique(np.concatenate([[0, 199], rng.integers(0, 200, 30)]))
    assert small.direct_sse(X, idx) == pytest.approx(kr.direct_sse(X, idx), rel=1e-12)
    assert small.direct_sse(X, np.arange(200)) == 0.0


def test_approximate_takes_the_numpy_path_only_for_small_input_before_numba():
    X = np.cumsum(np.random.default_rng(0).normal(size=(3000, 3)), axis=0)
    with mock.patch.object(solve, "_KERNELS", "mdb.dppla.not-a-module"):  # as if not loaded
        assert approximate(X[:94], rate=0.85).solver == "small"
        assert approximate(X[:94], tolerance=0.5).solver == "small"
        assert approximate(X, rate=0.85).solver != "small"
        assert approximate(X[:500], tolerance=0.5).solver != "small"
        assert approximate(X[:94], rate=0.85, window=30).solver == "windowed"
    # Once the kernels are loaded (this module imported them), the compiled solver answers.
    assert approximate(X[:94], rate=0.85).solver != "small"


def test_a_small_solve_does_not_import_numba():
    code = (
        "import sys, numpy as np; from mdb.dppla import approximate; "
        "X = np.cumsum(np.random.default_rng(0).normal(size=(94, 3)), axis=0); "
        "a = approximate(X, rate=0.85); b = approximate(X, tolerance=0.5); "
        "assert (a.solver, b.solver) == ('small', 'small'), (a.solver, b.solver); "
        "assert 'numba' not in sys.modules and 'mdb.dppla._kernels' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
