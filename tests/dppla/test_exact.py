"""The solver returns the exact optimum: against brute force, the layered recursion, ruptures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mdb.dppla import approximate, layered_reference, squared_error
from tests.dppla.oracle import exhaustive, layered_python
from tests.dppla.paths import PATHS, forced

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def problems(draw, max_n: int = 11, max_p: int = 9):
    """Random small problems, with awkward ones: repeated points, collinear runs, rounding."""
    n = draw(st.integers(2, max_n))
    p = draw(st.sampled_from([1, 2, 3, max_p]))
    kind = draw(st.sampled_from(["noise", "walk", "rounded", "repeated", "collinear"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    X = rng.normal(size=(n, p))
    if kind == "walk":
        X = np.cumsum(X, axis=0)
    elif kind == "rounded":
        X = np.round(X)
    elif kind == "repeated":
        X = np.repeat(X[: max(1, n // 3)], 3, axis=0)[:n]
        X = np.vstack([X, np.repeat(X[-1:], n - len(X), axis=0)])
    elif kind == "collinear":
        t = np.arange(n)[:, None]
        X = t * rng.normal(size=(1, p)) + (rng.random((n, 1)) < 0.3) * rng.normal(size=(n, p))
    K = draw(st.integers(2, n))
    smallest = math.ceil((n - 1) / (K - 1))
    band = draw(st.integers(smallest, max(smallest, n - 1)))
    return X, K, band


@pytest.mark.parametrize("path", PATHS)
@SETTINGS
@given(problems())
def test_matches_exhaustive_search(path, problem):
    X, K, band = problem
    with forced(path):
        a = approximate(X, n_targets=K, band=band)
    assert a.n_targets == K
    assert a.indices[0] == 0 and a.indices[-1] == len(X) - 1
    assert np.all(np.diff(a.indices) >= 1) and np.diff(a.indices).max() <= band
    best = exhaustive(X, K, band)
    assert a.sse == pytest.approx(best, rel=1e-9, abs=1e-9)
    assert a.sse == pytest.approx(squared_error(X, a.indices), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("path", PATHS)
@settings(max_examples=40, deadline=None)
@given(problems(max_n=40, max_p=3))
def test_matches_python_layered_recursion(path, problem):
    X, K, band = problem
    with forced(path):
        a = approximate(X, n_targets=K, band=band)
    assert a.sse == pytest.approx(layered_python(X, K, band), rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("rate", [0.65, 0.85])
def test_matches_compiled_layered_reference(seed, rate):
    rng = np.random.default_rng(seed)
    n = 1500
    X = np.cumsum(np.cumsum(rng.normal(size=(n, 3)), axis=0), axis=0) * 1e-3
    X[400:700] = X[400]  # a pause
    X += rng.normal(size=X.shape) * 1e-3
    a = approximate(X, rate=rate)
    r = layered_reference(X, rate=rate)
    assert a.n_targets == r.n_targets
    assert a.sse == pytest.approx(r.sse, rel=1e-9)


def _ruptures_sse(X: np.ndarray, K: int, band: int) -> float:
    """ruptures' Dynp with its continuous-linear cost, allowing 1-sample segments and a band."""
    rpt = pytest.importorskip("ruptures")
    from ruptures.costs import CostCLinear

    class Banded(CostCLinear):
        def __init__(self) -> None:
            super().__init__()
            self.min_size = 1

        def error(self, start: int, end: int) -> float:
            # ruptures' segment [start, end) is our chord (start - 1) -> (end - 1)
            first = max(start - 1, 0)
            if end - 1 - first > band or end - 1 == first:
                return np.inf
            return super().error(start, end)

    algo = rpt.Dynp(custom_cost=Banded(), min_size=1, jump=1).fit(X)
    bkps = algo.predict(n_bkps=K - 2)
    idx = np.array([0] + [b - 1 for b in bkps])
    return squared_error(X, idx)


@pytest.mark.parametrize("seed", range(8))
def test_matches_ruptures_dynp(seed):
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(12, 30))
    X = np.cumsum(rng.normal(size=(n, 2)), axis=0)
    K = int(rng.integers(3, n // 2))
    band = n - 1
    a = approximate(X, n_targets=K, band=band)
    assert a.sse == pytest.approx(_ruptures_sse(X, K, band), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_large_problem_matches_reference_whatever_the_solver(seed):
    """The restricted fallback and the Lagrangian path agree with the reference at scale."""
    rng = np.random.default_rng(seed)
    X = np.round(np.cumsum(rng.normal(size=(3000, 2)), axis=0))  # many ties
    for K in (400, 401, 402, 1000):
        a = approximate(X, n_targets=K)
        r = layered_reference(X, n_targets=K)
        assert a.sse == pytest.approx(r.sse, rel=1e-9, abs=1e-9)
