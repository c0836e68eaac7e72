"""The public contract of ``approximate``: options, properties, and errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mdb import InfeasibleError, InvalidInputError, MdbError
from mdb.dppla import approximate, paper_band
from mdb.dppla.solve import TOLERANCE_BAND_CAP
from tests.dppla.oracle import exhaustive


def smooth(n: int, p: int = 3, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 4 * np.pi, n)[:, None]
    return np.sin(t * rng.uniform(0.5, 2, p) + rng.uniform(0, 6, p)) * 0.3


def test_record_fields_and_reconstruction():
    X = smooth(200)
    a = approximate(X, rate=0.85)
    assert a.indices.dtype == np.int64
    assert a.n_targets == round(0.15 * 200)
    assert a.points.shape == (a.n_targets, 3)
    rec = a.reconstruct()
    assert rec.shape == X.shape
    np.testing.assert_allclose(rec[a.indices], X[a.indices])
    assert a.sse == pytest.approx(np.sum((X - rec) ** 2), rel=1e-12)
    assert a.rms == pytest.approx(math.sqrt(a.sse / 200))
    assert a.rate == pytest.approx(1 - a.n_targets / 200)
    assert a.band == paper_band(200, a.n_targets) == math.ceil(2 * 199 / (a.n_targets - 1))


def test_rate_gives_at_least_two_targets():
    assert approximate(smooth(10), rate=0.99).n_targets == 2
    assert approximate(smooth(10), rate=0.0).n_targets == 10


def test_k_equals_n_and_k_equals_two():
    X = smooth(30)
    assert approximate(X, n_targets=30).sse == 0.0
    a = approximate(X, n_targets=2, band=29)
    np.testing.assert_array_equal(a.indices, [0, 29])


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(2, 6),
    st.sampled_from([1, 2, 3, 9]),
)
def test_recovers_piecewise_linear_input_exactly(seed, n_pieces, p):
    rng = np.random.default_rng(seed)
    lengths = rng.integers(2, 12, n_pieces)
    knots = np.concatenate([[0], np.cumsum(lengths)])
    values = rng.normal(size=(n_pieces + 1, p))
    t = np.arange(knots[-1] + 1)
    X = np.column_stack([np.interp(t, knots, values[:, d]) for d in range(p)])
    a = approximate(X, n_targets=len(knots), band=int(lengths.max()))
    assert a.sse == pytest.approx(0.0, abs=1e-20)
    b = approximate(X, tolerance=0.0, band=len(X) - 1)
    assert b.n_targets <= len(knots)  # collinear knots may be dropped
    assert b.rms == pytest.approx(0.0, abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0, 2 * np.pi))
def test_invariant_under_rotation_and_translation(seed, angle):
    rng = np.random.default_rng(seed)
    X = np.cumsum(rng.normal(size=(60, 3)), axis=0)
    c, s = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    Y = X @ R.T + rng.normal(size=3) * 1000
    a, b = approximate(X, rate=0.8), approximate(Y, rate=0.8)
    assert b.sse == pytest.approx(a.sse, rel=1e-7)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 10), st.floats(0.01, 1.0))
def test_tolerance_gives_the_fewest_targets(seed, n, tol):
    rng = np.random.default_rng(seed)
    X = np.cumsum(rng.normal(size=(n, 2)), axis=0)
    band = n - 1
    a = approximate(X, tolerance=tol, band=band)
    assert a.rms <= tol * (1 + 1e-9)
    # brute force: every smaller K has an optimum above the tolerance
    for K in range(2, a.n_targets):
        assert math.sqrt(exhaustive(X, K, band) / n) > tol


def test_tolerance_with_paper_band_is_a_fixed_point():
    X = smooth(2000) + np.random.default_rng(0).normal(size=(2000, 3)) * 1e-3
    a = approximate(X, tolerance=5e-4)
    assert a.rms <= 5e-4
    assert a.band == paper_band(2000, a.n_targets)
    fewer = approximate(X, n_targets=a.n_targets - 1, band=a.band)
    assert fewer.rms > 5e-4
    # beyond about 97 % compression the band search stops at its cap
    loose = approximate(X, tolerance=2e-3)
    assert loose.rms <= 2e-3
    assert loose.band == min(paper_band(2000, loose.n_targets), TOLERANCE_BAND_CAP)


def test_auto_band_is_wider_and_never_worse():
    X = smooth(3000) + np.random.default_rng(1).normal(size=(3000, 3)) * 1e-3
    X[1000:1500] = X[1000]
    a = approximate(X, rate=0.85)
    b = approximate(X, rate=0.85, band="auto")
    assert b.band > a.band
    assert b.sse <= a.sse


def test_windowed_variant_shares_boundaries():
    X = smooth(1000)
    a = approximate(X, rate=0.85, window=250)
    assert a.solver == "windowed"
    for boundary in (0, 249, 498, 747, 999):
        assert boundary in a.indices
    whole = approximate(X, n_targets=a.n_targets, band=a.band)
    assert whole.sse <= a.sse * (1 + 1e-12)
    b = approximate(X, n_targets=100, window=300)
    assert b.n_targets == 100
    # 1000 samples in windows of 333 leave a 1-sample sliver, folded into the last window
    c = approximate(X, rate=0.8, window=333)
    assert {0, 332, 664, 999} <= set(c.indices.tolist())
    assert np.diff(c.indices).max() <= c.band


@pytest.mark.parametrize(
    ("X", "kwargs", "message"),
    [
        (np.zeros(5), {"rate": 0.5}, "2-D array"),
        (np.zeros((1, 3)), {"rate": 0.5}, "at least 2 samples"),
        (np.array([[0.0], [np.nan], [1.0]]), {"rate": 0.5}, "NaN or inf (first at sample 1)"),
        (np.array([[0.0], [np.inf], [1.0]]), {"rate": 0.5}, "NaN or inf"),
        (np.zeros((5, 2)), {"rate": 1.0}, "rate must be in [0, 1)"),
        (np.zeros((5, 2)), {"rate": -0.1}, "rate must be in [0, 1)"),
        (np.zeros((5, 2)), {"n_targets": 1}, "between 2 and n=5"),
        (np.zeros((5, 2)), {"n_targets": 6}, "between 2 and n=5"),
        (np.zeros((5, 2)), {"tolerance": -1.0}, "tolerance must be"),
        (np.zeros((5, 2)), {}, "exactly one of"),
        (np.zeros((5, 2)), {"rate": 0.5, "n_targets": 3}, "exactly one of"),
        (np.zeros((5, 2)), {"rate": 0.5, "band": 0}, "band must be"),
        (np.zeros((5, 2)), {"rate": 0.5, "window": 1}, "window must be"),
        ([["a", "b"]], {"rate": 0.5}, "numeric"),
    ],
)
def test_bad_input_is_a_value_error_and_an_mdb_error(X, kwargs, message):
    with pytest.raises(InvalidInputError) as info:
        approximate(X, **kwargs)
    assert isinstance(info.value, ValueError) and isinstance(info.value, MdbError)
    assert message in str(info.value)


def test_infeasible_band_names_the_smallest_feasible_band():
    with pytest.raises(InfeasibleError, match="smallest feasible band is 9"):
        approximate(smooth(100), n_targets=12, band=5)
