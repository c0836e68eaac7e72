"""The target density function and its regression on curvature."""

from __future__ import annotations

import numpy as np
import pytest

from mdb import InvalidInputError
from mdb.analysis import curvature_fit, mean_spacing, target_density

TIMES = np.linspace(0.0, 10.0, 1001)


@pytest.mark.parametrize("bandwidth", [0.5, 1.0, 2.0, 3.0])
def test_evenly_spaced_targets_give_a_flat_kde_density(bandwidth):
    targets = np.linspace(0.0, 10.0, 41)  # 0.25 s apart
    d = target_density(targets, TIMES, bandwidth=bandwidth)
    # the ripple of a kernel sum over a lattice is about 2 exp(-2 pi^2 bandwidth^2)
    np.testing.assert_allclose(d, 4.0, rtol=2e-2 if bandwidth == 0.5 else 1e-8)


def test_evenly_spaced_targets_give_a_flat_spacing_density():
    targets = np.linspace(0.0, 10.0, 41)
    np.testing.assert_allclose(target_density(targets, TIMES, method="spacing"), 4.0)


def test_density_integrates_to_one_per_segment():
    rng = np.random.default_rng(3)
    targets = np.concatenate([[0.0], np.sort(rng.uniform(0.5, 9.5, 30)), [10.0]])
    d = target_density(targets, TIMES)
    assert np.trapezoid(d, TIMES) == pytest.approx(targets.size - 1, rel=0.02)


def test_density_is_higher_where_targets_crowd():
    targets = np.concatenate([np.linspace(0, 5, 11), np.linspace(5.1, 10, 50)])
    d = target_density(targets, TIMES)
    assert d[TIMES > 6].min() > 2 * d[TIMES < 4].max()


def test_mean_spacing():
    assert mean_spacing([1.0, 1.5, 3.0]) == pytest.approx(1.0)


def test_curvature_fit_of_proportional_series_is_perfect():
    curvature = 1.0 + np.sin(TIMES) ** 2
    fit = curvature_fit(3.0 * curvature, curvature)
    assert fit.r == pytest.approx(1.0)
    assert fit.slope == pytest.approx(1.0)
    assert fit.intercept == pytest.approx(0.0, abs=1e-12)
    assert fit.p_value < 1e-100
    assert fit.n == TIMES.size


def test_curvature_fit_leaves_masked_samples_out():
    curvature = 1.0 + TIMES
    density = 2.0 + TIMES
    curvature[::2] = np.nan
    fit = curvature_fit(density, curvature)
    assert fit.n == TIMES.size // 2
    assert fit.r == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("targets", "kwargs", "match"),
    [
        ([0.0], {}, "at least 2"),
        ([0.0, 2.0, 1.0], {}, "increasing"),
        ([0.0, np.nan], {}, "finite"),
        ([0.0, 1.0], {"method": "histogram"}, "unknown density method 'histogram'; methods: kde"),
        ([0.0, 1.0], {"bandwidth": 0.0}, "bandwidth"),
    ],
)
def test_bad_input_is_invalid(targets, kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        target_density(targets, TIMES, **kwargs)


def test_curvature_fit_needs_defined_curvature():
    with pytest.raises(InvalidInputError, match="too few samples"):
        curvature_fit(np.ones(5), np.full(5, np.nan))
