"""Descriptors of target sequences: invariances, sizes, segments."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mdb import InvalidInputError
from mdb.retrieval.descriptors import (
    SEGMENT_DURATIONS,
    DescriptorOptions,
    describe,
    segments,
    track_descriptors,
)
from mdb.targets import excerpt


def circle(n: int = 80, duration: float = 2.0, radius: float = 0.2):
    t = np.linspace(0, duration, n)
    w = 2 * np.pi * t / duration
    return t, np.column_stack([radius * np.cos(w), radius * np.sin(w), 0.1 * t])


def rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@pytest.mark.parametrize("resample", ["time", "arc", "both"])
def test_shape_and_translation_invariance(resample):
    t, X = circle()
    opt = DescriptorOptions(resample=resample)
    d = describe(t, X, opt)
    assert d.shape == (opt.dim,) and d.dtype == np.float32
    np.testing.assert_allclose(describe(t + 5.0, X + [1.0, -2.0, 3.0], opt), d, atol=1e-6)


def test_scale_option_makes_size_irrelevant():
    t, X = circle()
    big = circle(radius=0.4)[1]
    plain = DescriptorOptions()
    scaled = DescriptorOptions(scale=True)
    assert np.linalg.norm(describe(t, X, plain) - describe(t, big * 1.0, plain)) > 0.1
    np.testing.assert_allclose(describe(t, X * 2, scaled), describe(t, X, scaled), atol=1e-6)


def test_rotation_option_makes_heading_irrelevant():
    t = np.linspace(0, 2, 60)
    X = np.column_stack([0.3 * t, 0.05 * np.sin(3 * t), 0.02 * t**2])  # a reach with a curl
    opt = DescriptorOptions(rotation=True)
    turned = X @ rot_z(1.1).T
    np.testing.assert_allclose(describe(t, turned, opt), describe(t, X, opt), atol=1e-5)
    assert np.linalg.norm(describe(t, turned) - describe(t, X)) > 0.05


def test_tempo_changes_only_the_duration_element():
    t, X = circle()
    # the same path in half the time: shape and speed profile per normalised time are equal
    fast, slow = describe(t / 2, X), describe(t, X)
    np.testing.assert_allclose(fast[:-1], slow[:-1], atol=1e-6)
    assert slow[-1] - fast[-1] == pytest.approx(0.01 * math.log(2), rel=1e-5)
    no_duration = DescriptorOptions(duration_weight=0.0)
    assert no_duration.dim == DescriptorOptions().dim - 1
    np.testing.assert_allclose(
        describe(t / 2, X, no_duration), describe(t, X, no_duration), atol=1e-6
    )


def test_segments_cover_each_duration_and_step_by_targets():
    t = np.linspace(0, 10, 201)
    segs = segments(t)
    assert {s.duration_class for s in segs} == set(SEGMENT_DURATIONS)
    for s in segs:
        assert s.end - s.start >= s.duration_class - 1e-9
        assert t[s.first] == s.start and t[s.last] == s.end
    assert not segments(np.linspace(0, 0.5, 10))  # shorter than every window


def test_track_descriptors_has_one_clip_descriptor_first():
    t, X = circle(n=200, duration=6.0)
    descs = track_descriptors(t, X)
    assert descs[0].kind == "clip" and descs[0].start == 0 and descs[0].end == 6.0
    assert all(d.kind == "segment" for d in descs[1:]) and len(descs) > 10


def test_excerpt_interpolates_its_ends():
    t, X = circle()
    et, ec = excerpt(t, X, 0.5, 1.5)
    assert et[0] == 0.5 and et[-1] == 1.5
    np.testing.assert_allclose(ec[0], [np.interp(0.5, t, X[:, d]) for d in range(3)])
    with pytest.raises(InvalidInputError, match="outside the clip"):
        excerpt(t, X, 1.0, 9.0)
    with pytest.raises(InvalidInputError, match="empty"):
        excerpt(t, X, 1.0, 1.0)


def test_degenerate_input_is_an_error():
    with pytest.raises(InvalidInputError):
        describe(np.array([0.0]), np.zeros((1, 3)))
    with pytest.raises(InvalidInputError):
        describe(np.array([0.0, 0.0]), np.zeros((2, 3)))


def test_turn_turns_the_canonical_heading_only_with_rotation():
    t, X = circle()
    X = X + np.column_stack([0.1 * t**2, np.zeros_like(t), np.zeros_like(t)])  # a main axis
    rot = DescriptorOptions(rotation=True)
    base = describe(t, X, rot)
    assert np.array_equal(describe(t, X, rot, turn=0.0), base)
    # turning the canonical path by 90 degrees: the shape's (x, y) become (-y, x)
    P = base[:48].reshape(16, 3)
    Pt = describe(t, X, rot, turn=math.pi / 2)[:48].reshape(16, 3)
    np.testing.assert_allclose(Pt[:, 0], -P[:, 1], atol=1e-6)
    np.testing.assert_allclose(Pt[:, 1], P[:, 0], atol=1e-6)
    np.testing.assert_allclose(Pt[:, 2], P[:, 2], atol=1e-6)
    np.testing.assert_array_equal(describe(t, X, rot, turn=1.0)[48:], base[48:])  # speed
    plain = DescriptorOptions()
    assert np.array_equal(describe(t, X, plain, turn=1.0), describe(t, X, plain))


def test_still_ends_are_trimmed_despite_noise():
    from mdb.retrieval.descriptors import still_span

    rng = np.random.default_rng(0)
    t = np.linspace(0, 4, 401)
    X = np.zeros((401, 3))
    move = (t >= 1.0) & (t <= 3.0)
    X[move, 0] = 0.3 * (1 - np.cos(np.pi * (t[move] - 1.0) / 2.0)) / 2
    X[t > 3.0, 0] = 0.3
    X += rng.normal(scale=0.001, size=X.shape)  # a resting wrist's noise
    start, end = still_span(t, X)
    assert 1.0 < start < 1.4 and 2.6 < end < 3.0
    # a clip that barely moves keeps its whole span
    still = rng.normal(scale=0.001, size=X.shape)
    assert still_span(t, still) == (0.0, 4.0)


def test_trimmed_descriptors_ignore_the_length_of_still_ends():
    from mdb.retrieval.descriptors import DescriptorOptions, describe_clip

    t = np.linspace(0, 2, 201)
    X = np.column_stack([np.sin(np.pi * t), np.cos(np.pi * t), 0 * t]) * 0.2

    def pad(before, after):
        """The path with still ends of ``before`` and ``after`` (times after each end)."""
        times = np.concatenate([t[0] - before[::-1], t, t[-1] + after])
        rest = [np.repeat(X[:1], len(before), 0), X, np.repeat(X[-1:], len(after), 0)]
        return times, np.vstack(rest)

    a = pad(np.arange(1, 51) * 0.01, np.arange(1, 11) * 0.01)
    b = pad(np.arange(1, 11) * 0.01, np.arange(1, 81) * 0.01)
    opt = DescriptorOptions(trim=True)
    va, sa, ea = describe_clip(*a, opt)
    vb, sb, eb = describe_clip(*b, opt)
    assert np.linalg.norm(va - vb) < 0.01
    assert ea - sa == pytest.approx(eb - sb, abs=0.02)
    untrimmed = DescriptorOptions()
    assert np.linalg.norm(describe_clip(*a, untrimmed)[0] - describe_clip(*b, untrimmed)[0]) > 0.05
