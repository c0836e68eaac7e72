"""The whole-clip re-rank: warping-penalised DTW, LB_Keogh pruning, the path cache."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mdb.retrieval import rerank
from mdb.retrieval.descriptors import DescriptorOptions
from mdb.retrieval.dtw import dtw


def reference(A, B, w, penalty):
    """The penalised DTW recursion in plain Python."""
    n, m = len(A), len(B)
    D = np.full((n + 1, m + 1), np.inf)
    D[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(max(1, i - w), min(m, i + w) + 1):
            d = float(np.sum((A[i - 1] - B[j - 1]) ** 2))
            D[i, j] = d + min(D[i - 1, j - 1], D[i - 1, j] + penalty, D[i, j - 1] + penalty)
    return D[n, m]


def kernel(Q, P, *, w=3, penalty=0.0, keep=None, rotate=False, scale=False):
    from mdb.retrieval._dtw_kernel import rerank_kernel

    upper, lower = rerank.envelope(Q, w)
    extra = np.zeros(len(P))
    return rerank_kernel(
        Q,
        upper,
        lower,
        np.ascontiguousarray(P),
        extra,
        w,
        penalty,
        2,
        rotate,
        scale,
        keep or len(P),
    )


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 0.5))
def test_kernel_is_the_penalised_recursion(seed, penalty):
    rng = np.random.default_rng(seed)
    Q = rng.normal(size=(12, 3))
    P = rng.normal(size=(5, 12, 3))
    P -= P.mean(axis=1, keepdims=True)  # the kernel's paths are centred
    got = kernel(Q, P, w=3, penalty=penalty)
    want = [reference(Q, p, 3, penalty) for p in P]
    np.testing.assert_allclose(got, want, rtol=1e-9)


def test_no_penalty_is_plain_dtw():
    rng = np.random.default_rng(1)
    Q = rng.normal(size=(16, 3))
    P = rng.normal(size=(3, 16, 3))
    P -= P.mean(axis=1, keepdims=True)
    got = np.sqrt(kernel(Q, P, w=2))
    np.testing.assert_allclose(got, [dtw(Q, p, window=2 / 16) for p in P], rtol=1e-9)


def test_penalty_separates_a_time_shifted_copy():
    """Unpenalised warping makes a shifted bump as good as the original; a penalty does not."""
    t = np.linspace(0, 1, 32)

    def bump(c):
        return np.column_stack([np.exp(-(((t - c) / 0.08) ** 2)), 0 * t, 0 * t])

    Q = bump(0.5) - bump(0.5).mean(axis=0)
    P = np.stack([bump(0.5), bump(0.56)])
    P -= P.mean(axis=1, keepdims=True)
    free = kernel(Q, P, w=4)
    paid = kernel(Q, P, w=4, penalty=0.05)
    assert paid[1] > free[1] and paid[0] == pytest.approx(0.0, abs=1e-12)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 6))
def test_pruning_keeps_the_exact_best(seed, keep):
    rng = np.random.default_rng(seed)
    Q = rng.normal(size=(16, 3))
    P = rng.normal(size=(30, 16, 3)) * rng.uniform(0.2, 3.0, size=(30, 1, 1))
    P -= P.mean(axis=1, keepdims=True)
    full = kernel(Q, P, penalty=0.1)
    pruned = kernel(Q, P, penalty=0.1, keep=keep)
    best = np.argsort(full)[:keep]
    np.testing.assert_allclose(pruned[best], full[best])
    assert np.all((pruned == full) | np.isinf(pruned))
    assert np.all(np.sort(pruned)[:keep] == np.sort(full)[:keep])


def test_heading_is_fitted_per_candidate():
    rng = np.random.default_rng(3)
    Q = rng.normal(size=(32, 3))
    Q -= Q.mean(axis=0)
    a = 1.1
    R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    P = (Q @ R.T)[None]
    assert kernel(Q, P, rotate=True)[0] == pytest.approx(0.0, abs=1e-9)
    assert kernel(Q, P)[0] > 1.0


def test_distances_read_every_candidate_once(monkeypatch):
    t = np.linspace(0, 2, 21)
    X = np.column_stack([np.sin(t), np.cos(t), t]) * 0.1
    clips = {"a": (t, X), "b": (t, X * 1.5)}
    reads = []

    def read(names):
        reads.append(list(names))
        return {n: clips[n] for n in names}

    monkeypatch.setattr(rerank, "CACHE", rerank.PathCache())
    opts = DescriptorOptions()
    cands = [("a", 0.0, 2.0), ("b", 0.0, 2.0)]
    d1 = rerank.rerank_distances(t, X, cands, read, opts, keep=2, key=("db", 1))
    d2 = rerank.rerank_distances(t, X, cands, read, opts, keep=2, key=("db", 1))
    assert reads == [["a", "b"]]  # one read; the second query is served from memory
    np.testing.assert_array_equal(d1, d2)
    assert d1[0] == pytest.approx(0.0, abs=1e-6) and d1[1] > 0.01  # float32 paths
    rerank.rerank_distances(t, X, cands, read, opts, keep=2, key=("db", 2))
    assert len(reads) == 2  # a new generation reads afresh


@pytest.mark.parametrize("seed", range(5))
def test_stored_span_path_is_the_kernels(seed):
    """The path kept with a clip descriptor (numpy, at ingest) is the one the re-rank
    resamples from the targets (the compiled kernel, the reference)."""
    from mdb.retrieval._dtw_kernel import span_paths_kernel
    from mdb.retrieval.descriptors import span_path

    rng = np.random.default_rng(seed)
    K = int(rng.integers(2, 40))
    t = np.cumsum(rng.uniform(0.01, 0.2, size=K))
    X = rng.normal(size=(K, 3 + seed % 3))  # extra columns (stacked markers) are ignored
    start = float(t[0] + rng.uniform(0, 0.3) * (t[-1] - t[0]))
    end = float(t[-1] - rng.uniform(0, 0.3) * (t[-1] - start))
    want = span_paths_kernel(
        t, np.ascontiguousarray(X[:, :3]), np.array([0, K]), np.array([start]),
        np.array([end - start]), rerank.POINTS,
    )[0]  # fmt: skip
    got = span_path(t, X, start, end)
    assert got.dtype == np.float32 and got.shape == (rerank.POINTS, 3)
    np.testing.assert_allclose(got, want, atol=1e-6 * max(1.0, float(np.abs(X).max())))


def test_known_paths_are_not_read(monkeypatch):
    """Candidates whose paths come with their descriptor rows are not read from targets;
    the distances are those of reading them."""
    from mdb.retrieval.descriptors import span_path

    t = np.linspace(0, 2, 21)
    X = np.column_stack([np.sin(t), np.cos(t), t]) * 0.1
    clips = {"a": (t, X), "b": (t, X * 1.5), "c": (t, X[::-1].copy())}
    reads: list[list[str]] = []

    def read(names):
        reads.append(list(names))
        return {n: clips[n] for n in names}

    opts = DescriptorOptions()
    cands = [("a", 0.0, 2.0), ("b", 0.0, 2.0), ("c", 0.5, 2.0)]
    monkeypatch.setattr(rerank, "CACHE", rerank.PathCache())
    want = rerank.rerank_distances(t, X, cands, read, opts, keep=3, key=("db", 1))
    assert reads == [["a", "b", "c"]]
    monkeypatch.setattr(rerank, "CACHE", rerank.PathCache())
    known = {(n, s, e): span_path(*clips[n], s, e) for n, s, e in cands[:2]}
    known[("c", 0.0, 2.0)] = span_path(*clips["c"], 0.0, 2.0)  # another span: not c's
    got = rerank.rerank_distances(t, X, cands, read, opts, keep=3, key=("db", 1), known=known)
    assert reads[1:] == [["c"]]  # only the candidate without its path is read
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-7)
    bad = {("c", 0.5, 2.0): np.zeros((rerank.POINTS + 1, 3), np.float32)}  # other POINTS
    monkeypatch.setattr(rerank, "CACHE", rerank.PathCache())
    rerank.rerank_distances(t, X, cands, read, opts, keep=3, key=("db", 1), known=bad)
    assert reads[2:] == [["a", "b", "c"]]  # a path of another length is not used


@pytest.mark.parametrize("w", [1, 3, 5])
def test_envelope_is_the_band_max_and_min(w):
    Q = np.random.default_rng(w).normal(size=(32, 3))
    upper, lower = rerank.envelope(Q, w)
    for j in range(32):
        seg = Q[max(0, j - w) : j + w + 1]
        np.testing.assert_array_equal(upper[j], seg.max(axis=0))
        np.testing.assert_array_equal(lower[j], seg.min(axis=0))
