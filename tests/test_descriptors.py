"""Descriptors of target sequences: invariances, sizes, segments."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mdb import InvalidInputError
from mdb.datasets import pause_and_noise, smooth_3d
from mdb.dppla import approximate
from mdb.retrieval.descriptors import (
    SEGMENT_DURATIONS,
    DescriptorOptions,
    Resample,
    describe,
    describe_clip,
    describe_windows,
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


# -- describe_windows: the batched segment descriptors against describe, window by window --

RESAMPLES: list[Resample] = ["time", "arc", "both"]
#: every combination of the options that change what a window computes (trim only changes
#: the clip's), and sizes at the edges
OPTION_VARIANTS = [
    DescriptorOptions(
        resample=resample,
        scale=scale,
        rotation=rotation,
        vertical=vertical,
        duration_weight=duration_weight,
        size_weight=size_weight,
        trim=trim,
    )
    for resample, scale, rotation, vertical, duration_weight, size_weight, trim in (
        itertools.product(
            RESAMPLES,
            [False, True],
            [False, True],
            ["z", "y"],
            [0.0, 0.01],
            [0.0, 0.1],
            [False, True],
        )
    )
] + [
    DescriptorOptions(points=1, speed_points=1),
    DescriptorOptions(points=1, speed_points=1, resample="arc", scale=True, rotation=True),
    DescriptorOptions(points=2, speed_points=2, resample="both", rotation=True),
    DescriptorOptions(points=3, speed_points=5, resample="both", scale=True, size_weight=0.5),
    DescriptorOptions(points=40, speed_points=32, speed_weight=0.0),
]


def reference_windows(times, coords, first, last, options=None):
    """Each window through describe, one call each (what track_descriptors did)."""
    rows = [
        describe(times[i : j + 1], coords[i : j + 1], options)
        for i, j in zip(first, last, strict=True)
    ]
    return np.stack(rows) if rows else np.zeros((0, (options or DescriptorOptions()).dim))


def assert_same(got, want):
    """Equal as stored descriptors are (float32): bit for bit on this machine's numpy, but
    another BLAS may round a stacked product otherwise than one window's, so the test
    allows float32 rounding (a wrong window, or a heading turned the other way, is far
    beyond it)."""
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-7)


def reference_track(times, coords, options):
    """track_descriptors as a per-window loop over describe."""
    vec, start, end = describe_clip(times, coords, options)
    out = [("clip", None, start, end, vec)]
    for s in segments(times):
        sl = slice(s.first, s.last + 1)
        out.append(
            ("segment", s.duration_class, s.start, s.end, describe(times[sl], coords[sl], options))
        )
    return out


def assert_same_track(times, coords, options):
    got = track_descriptors(times, coords, options)
    want = reference_track(times, coords, options)
    assert len(got) == len(want)
    for d, (kind, duration, start, end, vec) in zip(got, want, strict=True):
        assert (d.kind, d.duration, d.start, d.end) == (kind, duration, start, end)
        assert d.vector.dtype == np.float32 and d.vector.shape == vec.shape
        assert_same(d.vector, vec)


def random_track(seed, n=160):
    """Targets with uneven steps, gaps in time, still stretches and repeated positions."""
    rng = np.random.default_rng(seed)
    dt = rng.uniform(0.02, 0.12, n - 1)
    dt[rng.random(n - 1) < 0.05] = rng.uniform(0.5, 2.5)  # gaps
    t = 3.0 + np.concatenate([[0.0], np.cumsum(dt)])
    X = np.cumsum(rng.normal(scale=0.02, size=(n, 3)), axis=0)
    X[40:55] = X[40]  # a still stretch longer than a 1 s window
    X[90:93] = X[90]  # a few repeated positions
    return t, X


def dppla_track(X, rate=100.0, targets=None):
    a = approximate(X, n_targets=targets or max(4, len(X) // 6))
    return a.indices / rate, a.points


@pytest.mark.parametrize("options", OPTION_VARIANTS, ids=repr)
def test_segment_descriptors_equal_describe_for_every_option(options):
    for seed in range(3):
        assert_same_track(*random_track(seed), options)
    assert_same_track(*dppla_track(smooth_3d(900, seed=3)), options)
    assert_same_track(*dppla_track(pause_and_noise(1200, seed=4)), options)


@pytest.mark.parametrize("options", [DescriptorOptions(), *OPTION_VARIANTS[::7]], ids=repr)
def test_describe_windows_edge_cases_equal_describe(options):
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.05, 0.3, 30))
    X = rng.normal(scale=0.1, size=(30, 5))  # more columns than the point's 3
    windows = [
        (0, 1),  # two targets
        (3, 4),
        (0, 29),  # the whole track
        (5, 7),  # three targets
        (10, 20),
        (10, 20),  # the same window twice
        (28, 29),
    ]
    first, last = (np.array(v) for v in zip(*windows, strict=True))
    assert_same(
        describe_windows(t, X, first, last, options), reference_windows(t, X, first, last, options)
    )
    still = np.repeat(X[:1], 30, axis=0)  # no arc length in any window
    assert_same(
        describe_windows(t, still, first, last, options),
        reference_windows(t, still, first, last, options),
    )
    half = X.copy()
    half[:15] = X[0]  # windows still at the start, moving at the end, and across
    assert_same(
        describe_windows(t, half, first, last, options),
        reference_windows(t, half, first, last, options),
    )
    tiny = X[:2] + [[0, 0, 0, 0, 0], [1e-300, 0, 0, 0, 0]]  # an arc length of 1e-300 m
    assert_same(
        describe_windows(t[:2], tiny, [0], [1], options),
        reference_windows(t[:2], tiny, [0], [1], options),
    )
    same_time = t.copy()
    same_time[[5, 13, 20]] = same_time[[4, 12, 19]]  # repeated times, inside and at the ends
    assert_same(
        describe_windows(same_time, X, first, last, options),
        reference_windows(same_time, X, first, last, options),
    )
    assert describe_windows(t, X, [], [], options).shape == (0, options.dim)


def test_describe_windows_falls_back_to_describe_on_input_it_does_not_batch():
    t, X = random_track(11, n=100)
    first, last = np.array([0, 5, 20]), np.array([10, 15, 99])
    nan = X.copy()
    nan[7] = np.nan
    assert_same(describe_windows(t, nan, first, last), reference_windows(t, nan, first, last))
    with pytest.raises(InvalidInputError, match="at least 2 targets"):
        describe_windows(t, X, [3], [3])  # one target
    flat = t.copy()
    flat[5:9] = flat[5]
    with pytest.raises(InvalidInputError, match="positive time"):
        describe_windows(flat, X, [5], [8])
    with pytest.raises(InvalidInputError, match="3-D"):
        describe_windows(t, X[:, :2], first, last)


def test_short_tracks_equal_describe():
    for n, duration in [(2, 1.0), (3, 1.0), (4, 2.5), (6, 4.0), (12, 4.2)]:
        t = np.linspace(0.0, duration, n)
        X = smooth_3d(n, seed=n)
        for options in (DescriptorOptions(), DescriptorOptions(rotation=True, scale=True)):
            assert_same_track(t, X, options)
    assert not track_descriptors(np.array([0.0, 0.5]), np.zeros((2, 3)))[1:]  # no window


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 150),
    gap=st.floats(0.0, 3.0),
    still=st.floats(0.0, 1.0),
    options=st.sampled_from(OPTION_VARIANTS),
)
def test_track_descriptors_equal_the_per_window_loop(seed, n, gap, still, options):
    rng = np.random.default_rng(seed)
    dt = rng.uniform(0.01, 0.2, n - 1)
    if n > 2:
        dt[rng.integers(n - 1)] += gap
    t = np.concatenate([[0.0], np.cumsum(dt)]) + rng.uniform(-10, 10)
    X = np.cumsum(rng.normal(scale=rng.uniform(1e-4, 0.1), size=(n, 3)), axis=0)
    X[rng.random(n) < still] = X[0]
    assert_same_track(t, X, options)
