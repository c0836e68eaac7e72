"""Speed and curvature on paths whose answers are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mdb import InvalidInputError
from mdb.analysis import kinematics
from mdb.analysis.kinematics import window_samples

RATE = 100.0
T = np.arange(400) / RATE


def _rotation(seed: int) -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q


def test_circle_2d_curvature_is_one_over_radius_and_speed_r_omega():
    r, w = 0.12, 2.5
    X = np.column_stack([r * np.cos(w * T), r * np.sin(w * T)])
    kin = kinematics(X, RATE)
    np.testing.assert_allclose(kin.curvature, 1 / r, rtol=1e-2)
    # the 0.11 s window spans 0.28 rad of the circle: Savitzky-Golay's bias is about 0.1 %
    np.testing.assert_allclose(kin.curvature[20:-20], 1 / r, rtol=2e-3)
    np.testing.assert_allclose(kin.speed, r * w, rtol=1e-3)
    np.testing.assert_allclose(kin.radius[20:-20], r, rtol=2e-3)
    assert kin.valid.all()


def test_circle_3d_in_a_tilted_plane():
    r, w = 0.3, 1.5
    flat = np.column_stack([r * np.cos(w * T), r * np.sin(w * T), np.zeros_like(T)])
    X = flat @ _rotation(1).T + [0.5, -1.0, 2.0]
    kin = kinematics(X, RATE)
    np.testing.assert_allclose(kin.curvature[20:-20], 1 / r, rtol=1e-3)
    np.testing.assert_allclose(kin.speed[20:-20], r * w, rtol=1e-5)


def test_helix_curvature():
    R, c, w = 0.2, 0.05, 3.0
    X = np.column_stack([R * np.cos(w * T), R * np.sin(w * T), c * w * T])
    kin = kinematics(X, RATE)
    np.testing.assert_allclose(kin.curvature[20:-20], R / (R**2 + c**2), rtol=3e-3)
    np.testing.assert_allclose(kin.speed[20:-20], w * np.hypot(R, c), rtol=1e-3)


def test_more_columns_use_lagrange_identity():
    r, w = 0.1, 2.0
    X = np.column_stack([r * np.cos(w * T), r * np.sin(w * T), np.zeros((T.size, 3))])
    kin = kinematics(X, RATE)
    np.testing.assert_allclose(kin.curvature[20:-20], 1 / r, rtol=2e-3)


def test_straight_line_has_zero_curvature_and_infinite_radius():
    X = np.column_stack([T, 2 * T])
    kin = kinematics(X, RATE)
    np.testing.assert_allclose(kin.curvature, 0.0, atol=1e-6)
    assert (kin.radius[kin.curvature == 0] == np.inf).all()


def test_near_zero_speed_is_masked():
    # a cusp: the path stops at t = 2 s, where curvature is undefined
    X = np.column_stack([(T - 2) ** 3, (T - 2) ** 2])
    kin = kinematics(X, RATE, min_speed=0.05)
    still = kin.speed <= 0.05 * np.median(kin.speed)
    assert still.any()
    assert np.isnan(kin.curvature[still]).all()
    assert np.isnan(kin.radius[still]).all()
    assert np.isfinite(kin.curvature[~still]).all()


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 1000), scale=st.floats(0.1, 10.0))
def test_curvature_is_invariant_under_rigid_motion_and_scales_inversely(seed, scale):
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0.5, 2.0, size=2)
    X = np.column_stack([a * np.cos(T), b * np.sin(2 * T), 0.3 * T])
    Y = scale * X @ _rotation(seed).T + rng.normal(size=3)
    kx, ky = kinematics(X, RATE), kinematics(Y, RATE)
    np.testing.assert_allclose(ky.curvature, kx.curvature / scale, rtol=1e-6)
    np.testing.assert_allclose(ky.speed, kx.speed * scale, rtol=1e-6)


def test_window_is_odd_and_fits_short_tracks():
    assert window_samples(0.1, 100.0, 1000, 3) == 11
    assert window_samples(0.1, 125.0, 1000, 3) == 13
    assert window_samples(0.01, 100.0, 1000, 3) == 5
    assert window_samples(0.1, 100.0, 8, 3) == 7


@pytest.mark.parametrize(
    ("X", "match"),
    [
        (np.zeros((10, 1)), "p >= 2"),
        (np.zeros(10), "p >= 2"),
        (np.full((10, 2), np.nan), "NaN"),
        (np.zeros((3, 2)), "too short"),
    ],
)
def test_bad_samples_are_invalid_input(X, match):
    with pytest.raises(InvalidInputError, match=match):
        kinematics(X, RATE)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"window": 0.0}, "window"),
        ({"polyorder": 1}, "polyorder"),
        ({"min_speed": 1.0}, "min_speed"),
    ],
)
def test_bad_options_are_invalid_input(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        kinematics(np.column_stack([T, T**2]), RATE, **kwargs)


def test_bad_rate_is_invalid_input():
    with pytest.raises(InvalidInputError, match="rate"):
        kinematics(np.column_stack([T, T**2]), 0.0)
