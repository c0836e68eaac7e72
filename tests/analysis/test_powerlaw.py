"""The one-third power law on the samples and the target law on the segments."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mdb import InvalidInputError
from mdb.analysis import (
    Uncertainty,
    analyze_track,
    fit_line,
    fit_power_law,
    kinematics,
    speed_curvature_law,
    target_law,
    target_velocity,
)
from mdb.datasets import ellipse

#: gamma per time (1/D_s = segment duration) on the ellipse below at rho = 0.85
#: (docs/paper-results.md); the paper reports about 1.2.
ELLIPSE_GAMMA = 1.81


def test_ellipse_at_constant_phase_speed_has_beta_one_third():
    _, X = ellipse(600)
    law = speed_curvature_law(kinematics(X, 100.0))
    assert law.exponent == pytest.approx(1 / 3, abs=1e-3)
    assert law.fit.r > 0.9999
    assert law.fit.n == 600
    # v = w (ab)**(1/3) r**(1/3) for x = a cos wt, y = b sin wt
    w = 2 * math.pi / 1.5
    assert law.gain == pytest.approx(w * (0.15 * 0.08) ** (1 / 3), rel=2e-3)


@pytest.mark.parametrize("beta", [0.0, 0.2, 0.5])
def test_other_exponents_are_recovered(beta):
    _, X = ellipse(1500, rate=200.0, beta=beta)
    law = speed_curvature_law(kinematics(X, 200.0))
    assert law.exponent == pytest.approx(beta, abs=0.01)


def test_inflections_and_pauses_are_left_out():
    t = np.arange(1000) / 100.0
    X = np.column_stack([t, 0.1 * np.sin(t)])  # inflections at every multiple of pi
    kin = kinematics(X, 100.0)
    law = speed_curvature_law(kin, min_curvature=0.1)
    assert law.fit.n < np.isfinite(kin.curvature).sum()
    assert np.isfinite(law.exponent)


def test_fit_power_law_recovers_exponent_and_gain():
    x = np.geomspace(0.01, 10, 50)
    law = fit_power_law(x, 3.0 * x**1.5)
    assert law.exponent == pytest.approx(1.5)
    assert law.gain == pytest.approx(3.0)
    with pytest.raises(InvalidInputError, match="positive"):
        fit_power_law([1.0, 0.0], [1.0, 2.0])


def test_fit_line_interval_covers_the_slope():
    rng = np.random.default_rng(0)
    x = np.linspace(0, 1, 200)
    fit = fit_line(x, 2.0 * x + 1.0 + rng.normal(0, 0.1, x.size))
    assert fit.ci[0] < 2.0 < fit.ci[1]
    assert fit.ci[1] - fit.ci[0] == pytest.approx(2 * 1.972 * fit.stderr, rel=1e-3)
    with pytest.raises(InvalidInputError, match="constant"):
        fit_line([1.0, 1.0, 1.0], [1.0, 2.0, 3.0])


def test_target_velocity_is_chord_over_duration():
    v, mid = target_velocity([0.0, 1.0, 3.0], [[0.0, 0.0], [3.0, 4.0], [3.0, 0.0]])
    np.testing.assert_allclose(v, [5.0, 2.0])
    np.testing.assert_allclose(mid, [0.5, 2.0])


def test_target_law_drops_still_segments():
    s = np.geomspace(0.01, 0.1, 20)
    v = 2.0 * s**1.2
    v[3] = 0.0
    law = target_law(v, s)
    assert law.exponent == pytest.approx(1.2)
    assert law.fit.n == 19


def test_gamma_on_the_ellipse():
    _, X = ellipse(600)
    result = analyze_track(X, 100.0, rates=(0.85,), uncertainty=Uncertainty(resamples=40))
    res = result.rates[0].readings["time"]
    gamma = res.dppla.gamma
    assert gamma.value == pytest.approx(ELLIPSE_GAMMA, abs=0.05)
    assert gamma.interval.low < gamma.value < gamma.interval.high
    # DPPLA shortens the segments where the ellipse is slow (high |x''| at the ends of the
    # major axis): v_T grows with the duration. Evenly timed segments have no such trend.
    assert abs(res.control.gamma.value) < 0.2
