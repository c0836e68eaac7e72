"""The faiss index's configuration above EXACT_LIMIT, its recall, and its sidecar check."""

from __future__ import annotations

import json
from pathlib import Path

import faiss
import numpy as np
import pytest

import mdb.retrieval.index as mi
from mdb.ingest import IngestOptions, ingest
from mdb.store import Store

DIM = 65


def clustered(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` vectors shaped like real segment descriptors, and 300 queries off their manifold.

    Low intrinsic dimension (a smooth 6-d latent walk mapped linearly into 65-d with decaying
    scales), tight clusters of near-duplicates (overlapping windows) and exact duplicates; the
    queries are data points pushed off the manifold by full-dimensional noise much larger than
    the spacing of the data, as time-warped, noisy excerpts are (the case HNSW handled badly).
    """
    rng = np.random.default_rng(seed)
    walks = np.cumsum(rng.normal(scale=0.15, size=(n // 20 + 1, 20, 6)), axis=1)
    walks += rng.normal(scale=2.0, size=(n // 20 + 1, 1, 6))
    latent = walks.reshape(-1, 6)
    mix = rng.normal(size=(6, DIM)) * np.geomspace(1.0, 0.02, DIM)
    X = latent @ mix
    X += rng.normal(scale=0.002, size=X.shape)  # near-duplicates along each walk
    dup = rng.choice(len(X), len(X) // 10, replace=False)
    X[dup] = X[rng.choice(len(X), len(dup))]  # exact duplicates
    X = X[:n].astype(np.float32)
    q = X[rng.choice(n, 300, replace=False)] + rng.normal(scale=0.08, size=(300, DIM))
    return X, q.astype(np.float32)


def test_above_the_limit_the_chosen_ivf_is_built():
    assert mi.factory_for(mi.EXACT_LIMIT) == "Flat"
    n = mi.EXACT_LIMIT + 1
    nlist = mi.ivf_lists(n)
    assert nlist == round(mi.IVF_LISTS_PER_ROOT * np.sqrt(n))
    assert mi.factory_for(n).startswith(f"IVF{nlist},Flat,nprobe=4k[32,256],")
    X, _ = clustered(n, seed=3)
    index, factory = mi.build(X, np.arange(n, dtype=np.int64) * 3)
    assert factory == mi.factory_for(n)
    inner = faiss.downcast_index(index.index)
    assert isinstance(inner, faiss.IndexIVFFlat)
    assert (inner.nlist, index.ntotal) == (nlist, n)
    loaded = mi.LoadedIndex("segment", index, 0, n, factory, None)
    assert loaded.prefix is None and loaded.nlist == nlist  # no PCA-prefix bound for IVF
    _, ids = mi.search(loaded, X[:5], 1)
    assert np.all(ids % 3 == 0)  # the stored ids come back, not row numbers
    # the probes grow with k (4 per neighbour, 32 to 256): counted by faiss's IVF statistics
    for k, want in ((1, 32), (10, 40), (40, 160), (100, 256)):
        assert mi.probes(nlist, k) == want
        faiss.cvar.indexIVF_stats.reset()
        mi.search(loaded, X[7], k)
        assert faiss.cvar.indexIVF_stats.nlist == want
    assert mi.probes(20, 40) == 20  # never more than the lists there are


def test_recall_on_clustered_duplicated_vectors():
    """The shipped index just above EXACT_LIMIT finds >= 99 % of the exact 40 nearest (the
    part query's candidates) and >= 95 % of the exact 10 nearest (the issue #4 goal)."""
    n = mi.EXACT_LIMIT + 10_000
    X, queries = clustered(n, seed=11)
    index, factory = mi.build(X, np.arange(n, dtype=np.int64))
    assert factory.startswith("IVF")
    loaded = mi.LoadedIndex("segment", index, 0, n, factory, None)
    exact = faiss.IndexFlatL2(DIM)
    exact.add(X)
    for k, bound in ((40, 0.99), (10, 0.95)):
        d_true, _ = exact.search(queries, k)
        found = 0
        for q, dt in zip(queries, d_true, strict=True):
            d, _ = mi.search(loaded, q, k)
            # by distance: duplicates make the ids of ties arbitrary
            found += int(np.sum(d[0] <= dt[-1] * (1 + 1e-5) + 1e-7).clip(max=k))
        assert found / (k * len(queries)) >= bound, k


@pytest.fixture
def ivf_db(tmp_path: Path, examples: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The sample captures, with EXACT_LIMIT lowered so that the segment index is IVF."""
    monkeypatch.setattr(mi, "EXACT_LIMIT", 100)
    monkeypatch.setattr(mi, "IVF_LISTS_PER_ROOT", 1)  # few lists for a few hundred vectors
    path = tmp_path / "db.sqlite"
    with Store(path) as s:
        ingest(s, [examples], IngestOptions(workers=1))
        assert mi.load(s, "segment").factory.startswith("IVF")
    mi._LOADED.clear()
    return path


@pytest.mark.parametrize("change", ["hnsw-sidecar", "nprobe", "lists"])
def test_sidecar_with_other_parameters_is_rebuilt(ivf_db, monkeypatch, change):
    side = mi.index_path(ivf_db, "segment").with_suffix(".faiss.json")
    with Store(ivf_db) as s:
        assert mi.load(s, "segment").rebuilt is None  # the file is current
        mi._LOADED.clear()
        if change == "hnsw-sidecar":  # a file written by the mdb that shipped HNSW
            meta = json.loads(side.read_text())
            old = "HNSW32,efConstruction=80,efSearch=128"
            side.write_text(json.dumps({**meta, "factory": old}))
        elif change == "nprobe":
            monkeypatch.setattr(mi, "IVF_PROBES_PER_K", 2)
        else:
            monkeypatch.setattr(mi, "IVF_LISTS_PER_ROOT", 2)
        loaded = mi.load(s, "segment")
        assert loaded.rebuilt is not None and loaded.rebuilt.startswith("index built as ")
        assert loaded.factory == mi.factory_for(loaded.count)
        assert loaded.nlist == faiss.downcast_index(loaded.index.index).nlist
        mi._LOADED.clear()
        assert mi.load(s, "segment").rebuilt is None  # the rebuilt file is trusted again
