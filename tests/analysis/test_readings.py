"""The readings of target density and their control, on paths whose answers are known."""

from __future__ import annotations

import numpy as np
import pytest

from mdb import InvalidInputError
from mdb.analysis import (
    OPTIMAL_ALPHA,
    Settings,
    Uncertainty,
    analyze_track,
    even_targets,
    grid_warning,
    kernel_density,
)
from mdb.analysis.correlation import correlate_rows, log_slope
from mdb.analysis.readings import curvature_form
from mdb.datasets import ellipse

FEW = Uncertainty(resamples=30, seed=1)


def _constant_speed(n: int, *, rate: float = 100.0, v: float = 0.3) -> np.ndarray:
    """A closed-ish planar path traced at constant speed v, curvature 8 (1 + 0.6 sin) 1/m."""
    ds = v / rate
    s = np.arange(n) * ds
    kappa = 8.0 * (1 + 0.6 * np.sin(2 * np.pi * s / (s[-1] / 3)))
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * ds)])
    step = np.column_stack([np.cos(theta), np.sin(theta)])
    return np.vstack([[0.0, 0.0], np.cumsum(0.5 * (step[1:] + step[:-1]) * ds, axis=0)])


def test_alpha_is_two_fifths_where_the_optimal_density_is_known():
    # x(t) = (u t, A exp(c t)): |x''| = A c^2 exp(c t) grows smoothly 12-fold over the track,
    # and the error-optimal spacing of piecewise-linear interpolation is dt ~ |x''|^(-2/5)
    # (chord error ~ |x''|^2 dt^5 / 120 per segment; equalising its derivative in dt). At
    # rho = 0.9 (200 targets, gaps of 6 to 16 samples) the gaps are rounded to whole samples
    # (+-0.5 sample, 3-8 %), which averages out in the fit over ~2000 samples: measured 0.399.
    # The tolerance of 0.02 (5 %) is a quarter of the distance to 1/3 (a curvature-like law).
    n = 2000
    t = np.arange(n) / 100.0
    X = np.column_stack([0.05 * t, 0.05 * np.exp(2.5 * t / t[-1])])
    readings = ("time", "spacing", "at-targets")
    result = analyze_track(
        X, 100.0, rates=(0.9,), settings=Settings(readings=readings), uncertainty=FEW
    )
    for name in readings:
        res = result.rates[0].readings[name]
        assert res.dppla.alpha.value == pytest.approx(OPTIMAL_ALPHA, abs=0.02), name
        # evenly timed targets have a flat density per time: no exponent
        assert abs(res.control.alpha.value) < 0.01, name


def test_the_control_is_near_zero_per_time_on_a_constant_speed_path():
    X = _constant_speed(1200)
    result = analyze_track(X, 100.0, rates=(0.65, 0.85), uncertainty=FEW)
    for rate in result.rates:
        for name in ("time", "length"):
            res = rate.readings[name]
            # at constant speed |x''| = v^2 kappa: DPPLA's density follows curvature ...
            assert res.dppla.curvature["pearson"].value > 0.85
            # ... and evenly timed targets' density does not (per length = per time / v): it
            # is flat but for a ripple of the rounding of the gaps to 6 or 7 samples, which is
            # unrelated to curvature (measured |r| <= 0.01; Spearman ranks the ripple: 0.06)
            assert abs(res.control.curvature["pearson"].value) < 0.05
            assert abs(res.control.curvature["spearman"].value) < 0.1
        # the rounding ripple: gaps of 2 or 3 samples at 65 % (1.5 %), 6 or 7 at 85 %
        time = rate.readings["time"]
        assert time.control.variation < 0.02 and time.dppla.variation > 5 * time.control.variation


def test_on_the_ellipse_per_length_density_follows_curvature_for_both_target_sets():
    # speed follows curvature (two-thirds law), so targets per metre = targets per second /
    # speed follows it too, for DPPLA's targets and the evenly timed ones alike
    _, X = ellipse(600)
    result = analyze_track(X, 100.0, rates=(0.85,), uncertainty=FEW)
    res = result.rates[0].readings["length"]
    assert res.dppla.curvature["spearman"].value > 0.95
    assert res.control.curvature["spearman"].value > 0.95
    time = result.rates[0].readings["time"]
    assert time.dppla.curvature["pearson"].value > 0.85
    assert abs(time.control.curvature["pearson"].value) < 0.3
    assert result.beta.exponent == pytest.approx(1 / 3, abs=1e-3)
    lo, hi = result.beta_interval.ci
    assert lo == pytest.approx(1 / 3, abs=1e-3) and hi == pytest.approx(1 / 3, abs=1e-3)


def test_gamma_of_evenly_timed_segments_per_length_is_one():
    # v_T = chord / dt with dt constant: v_T is proportional to the chord, gamma = 1 exactly
    X = _constant_speed(1201)
    rate = 1 - 121 / 1201  # K = 121: every gap is 10 samples
    result = analyze_track(X, 100.0, rates=(rate,), uncertainty=FEW)
    control = result.rates[0].readings["length"].control
    assert np.ptp(np.diff(control.frames)) == 0
    assert control.gamma.value == pytest.approx(1.0, abs=1e-6)
    # and per time the control has one duration only: no exponent
    assert np.isnan(result.rates[0].readings["time"].control.gamma.value)


def test_even_targets_and_the_grid_warning():
    np.testing.assert_array_equal(even_targets(11, 3), [0, 5, 10])
    np.testing.assert_array_equal(even_targets(10, 4), [0, 3, 6, 9])
    with pytest.raises(InvalidInputError, match="2 <= K <= n"):
        even_targets(5, 6)
    assert "4 samples per segment" in grid_warning(0.75)
    assert "5 samples per segment" in grid_warning(0.8)
    assert grid_warning(0.85) is None and grid_warning(0.65) is None


def test_warning_reaches_the_result():
    _, X = ellipse(300)
    result = analyze_track(X, 100.0, rates=(0.75, 0.85), uncertainty=Uncertainty(resamples=0))
    assert len(result.rates[0].warnings) == 1 and result.rates[1].warnings == ()


def test_kernel_density_allows_targets_at_one_place_and_is_flat_when_even():
    at = np.linspace(0, 10, 201)
    flat = kernel_density(np.linspace(0, 10, 21), at, width=1.0, span=(0.0, 10.0))
    np.testing.assert_allclose(flat, 2.0, rtol=1e-6)
    still = kernel_density([0.0, 5.0, 5.0, 10.0], at, width=1.0, span=(0.0, 10.0))
    assert still[100] > still[0]


def test_correlations_by_row():
    x = np.linspace(1, 2, 50)
    y = np.exp(3 * x)
    assert correlate_rows(x, y, "spearman")[0] == pytest.approx(1.0)
    assert 0.99 < correlate_rows(x, y, "loglog")[0] < 1.0  # log y = 3 x is not linear in log x
    assert log_slope(x, x**0.4)[0] == pytest.approx(0.4)
    assert np.isnan(correlate_rows(x, np.full(50, 3.0), "pearson")[0])
    assert np.isnan(log_slope(np.full(50, 2.0), x)[0])


def test_curvature_forms():
    k = np.array([1.0, 2.0, np.nan, 4.0, 8.0])
    np.testing.assert_allclose(
        curvature_form(k, "log", sigma_samples=1)[[0, 1, 3]], np.log([1, 2, 4])
    )
    smooth = curvature_form(k, "smoothed", sigma_samples=1.0)
    assert np.isnan(smooth[2]) and smooth[0] > 1.0 and smooth[4] < 8.0
    with pytest.raises(InvalidInputError, match="curvature form"):
        curvature_form(k, "median", sigma_samples=1)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"readings": ("time", "area")}, "unknown reading 'area'"),
        ({"correlations": ("kendall",)}, "unknown correlation 'kendall'"),
        ({"readings": ()}, "at least one reading"),
        ({"bandwidth": 0.0}, "bandwidth"),
    ],
)
def test_bad_settings_are_invalid(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        Settings(**kwargs)
