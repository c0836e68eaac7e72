"""The moving-block bootstrap: its block length and its coverage on series with a known answer."""

from __future__ import annotations

import numpy as np
import pytest

from mdb import InvalidInputError
from mdb.analysis import Uncertainty, block_length, bootstrap_interval, politis_white_block
from mdb.analysis.bootstrap import block_indices


def _ar1(n: int, phi: float, rng: np.random.Generator) -> np.ndarray:
    e = rng.normal(size=n + 100)
    x = np.empty_like(e)
    x[0] = e[0] / np.sqrt(1 - phi**2)
    for i in range(1, e.size):
        x[i] = phi * x[i - 1] + e[i]
    return x[100:]


def _mean_rows(x: np.ndarray) -> np.ndarray:
    return x.mean(axis=1)


def test_ar1_intervals_cover_the_mean_and_are_wider_than_the_naive_ones():
    # AR(1), phi = 0.7, n = 400: Var(mean) = var_x / n (1 + 2 sum_k (1 - k/n) phi^k), exactly.
    n, phi, series = 400, 0.7, 120
    rng = np.random.default_rng(11)
    k = np.arange(1, n)
    var_mean = (1 / (1 - phi**2)) / n * (1 + 2 * np.sum((1 - k / n) * phi**k))
    true_width = 2 * 1.959964 * np.sqrt(var_mean)
    u = Uncertainty(resamples=200, seed=5)
    covered = naive_covered = 0
    widths, naive_widths = [], []
    for i in range(series):
        x = _ar1(n, phi, rng)
        iv = bootstrap_interval(_mean_rows, (x,), uncertainty=u, stream=i)
        covered += iv.low <= 0.0 <= iv.high
        widths.append(iv.high - iv.low)
        half = 1.959964 * x.std(ddof=1) / np.sqrt(n)
        naive_covered += abs(x.mean()) <= half
        naive_widths.append(2 * half)
    # The block bootstrap's variance is low by about G / (b g0) = 15.6 / (13 * 5.7) = 21 % for
    # this series (Politis-White block b ~ 13), so the interval is ~11 % narrow and covers
    # ~0.90 rather than 0.95; with 120 series the coverage's standard error is 0.027. The
    # naive interval ignores sum_k phi^k and is sqrt((1 - phi) / (1 + phi)) = 0.42 as wide.
    assert covered / series >= 0.82
    assert 0.75 <= np.mean(widths) / true_width <= 1.1
    assert naive_covered / series <= 0.7
    assert np.mean(naive_widths) / true_width == pytest.approx(0.42, abs=0.05)
    assert np.mean(widths) > 1.8 * np.mean(naive_widths)


def test_block_length_follows_the_dependence():
    rng = np.random.default_rng(2)
    white = rng.normal(size=2000)
    assert politis_white_block(white) <= 3
    # theory for AR(1): b = (2 G^2 / (4/3 g0^2))^(1/3) n^(1/3) = 3.09 n^(1/3) = 39 at phi = 0.8
    strong = _ar1(2000, 0.8, rng)
    assert 25 <= politis_white_block(strong) <= 55
    assert block_length(white, strong) == politis_white_block(strong)
    assert politis_white_block(np.ones(100)) == 1


def test_a_series_whose_autocorrelation_never_settles_gets_the_longest_block():
    walk = np.cumsum(np.random.default_rng(4).normal(size=1000))
    assert politis_white_block(walk) == 1000 // 3
    slow = np.sin(np.arange(1200) * 2 * np.pi / 600)
    assert politis_white_block(slow) == 400


def test_resamples_are_seeded_and_blocks_are_consecutive():
    a = block_indices(50, 7, 3, np.random.default_rng(1))
    b = block_indices(50, 7, 3, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    assert a.shape == (3, 50)
    assert (np.diff(a[:, :7], axis=1) == 1).all()
    x = np.random.default_rng(0).normal(size=300)
    u = Uncertainty(resamples=50, seed=3)
    assert bootstrap_interval(_mean_rows, (x,), uncertainty=u) == bootstrap_interval(
        _mean_rows, (x,), uncertainty=u
    )


def test_no_resamples_means_no_interval():
    x = np.arange(20.0)
    iv = bootstrap_interval(_mean_rows, (x,), uncertainty=Uncertainty(resamples=0))
    assert np.isnan(iv.low) and np.isnan(iv.high)


@pytest.mark.parametrize(
    ("kwargs", "match"), [({"resamples": -1}, "resamples"), ({"confidence": 1.0}, "confidence")]
)
def test_bad_uncertainty_is_invalid(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        Uncertainty(**kwargs)


def test_block_length_needs_a_series():
    with pytest.raises(InvalidInputError, match="block length"):
        politis_white_block([1.0, 2.0])
