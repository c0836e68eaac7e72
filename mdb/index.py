"""The faiss index beside the database: build, load-or-rebuild, search.

The database is the source of truth; an index file is a cache. Each file
(``<db>.clip.faiss``, ``<db>.segment.faiss``) has a JSON sidecar recording the descriptor
generation it holds; a missing, stale or unreadable file is rebuilt from the database, never
trusted. Only this module imports faiss.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import tempfile
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mdb.descriptors import Descriptor, DescriptorOptions, track_descriptors
from mdb.store import Store

log = logging.getLogger(__name__)

KINDS = ("clip", "segment")
#: Up to this many vectors the index is exact (a flat L2 scan); above, HNSW. Measured in
#: docs/benchmarks.md (bench_query): a flat scan costs ~20 ns per 64-d vector here.
EXACT_LIMIT = 100_000
#: From this many vectors an exact flat index is searched through a PCA-prefix bound.
PREFIX_MIN = 20_000
PREFIX_DIMS = 16
PREFIX_CANDIDATES = 128
#: HNSW parameters (docs/benchmarks.md: recall@10 0.993 at 1M, 0.15 ms per query).
HNSW_M = 32
HNSW_EF_CONSTRUCTION = 80
HNSW_EF_SEARCH = 128


@dataclass
class LoadedIndex:
    """An index ready to search, and how it was obtained."""

    kind: str
    index: Any  # faiss.Index
    generation: int
    count: int
    factory: str
    rebuilt: str | None  # why it was rebuilt, or None if the file was current
    prefix: PrefixBound | None = None  # the exact fast path of large flat indexes

    def __post_init__(self) -> None:
        if self.prefix is None and self.factory == "Flat" and self.count >= PREFIX_MIN:
            self.prefix = PrefixBound.of(self.index)


class PrefixBound:
    """Exact nearest neighbours of one query, faster than a flat scan.

    The vectors are rotated onto their principal axes (an orthogonal map: distances are
    unchanged). The squared distance over the first ``PREFIX_DIMS`` coordinates is a lower
    bound of the full one, so a flat scan of that prefix finds ``PREFIX_CANDIDATES``
    candidates, their full distances are computed, and the answer is proven exact when the
    k-th of them is no larger than the smallest bound left out; otherwise (rarely) the caller
    falls back to the full scan.
    """

    def __init__(self, vectors: NDArray[np.float32], ids: NDArray[np.int64]) -> None:
        import faiss

        self.mean = vectors.mean(axis=0, dtype=np.float64).astype(np.float32)
        centred = vectors - self.mean
        _, v = np.linalg.eigh(centred.T.astype(np.float64) @ centred.astype(np.float64))
        # columns: the principal axes, largest variance first
        self.rotation = np.ascontiguousarray(v[:, ::-1], dtype=np.float32)
        self.rotated = np.ascontiguousarray(centred @ self.rotation)
        self.ids = ids
        self.scan = faiss.IndexFlatL2(PREFIX_DIMS)
        self.scan.add(np.ascontiguousarray(self.rotated[:, :PREFIX_DIMS]))

    @classmethod
    def of(cls, index: Any) -> PrefixBound:
        """The bound for a stored ``IndexIDMap2(IndexFlatL2)``."""
        import faiss

        inner = faiss.downcast_index(index.index)
        vectors = inner.reconstruct_n(0, inner.ntotal)
        return cls(vectors, held_ids(index))

    def search(
        self, q: NDArray[np.float32], k: int
    ) -> tuple[NDArray[np.float32], NDArray[np.int64]] | None:
        """Squared distances and ids ``(k,)``, nearest first, or None if not proven exact."""
        y = (q - self.mean) @ self.rotation
        c = min(len(self.ids), max(PREFIX_CANDIDATES, 4 * k))
        bounds, rows = self.scan.search(np.ascontiguousarray(y[None, :PREFIX_DIMS]), c)
        rows = rows[0]
        d = np.sum((self.rotated[rows] - y) ** 2, axis=1)
        order = np.argsort(d, kind="stable")[:k]
        # the bound and the distances carry float32 rounding: demand a small margin
        if c < len(self.ids) and d[order[-1]] > bounds[0, -1] * (1 - 1e-5):
            return None
        return d[order].astype(np.float32), self.ids[rows[order]]


def index_path(db: Path, kind: str) -> Path:
    """The index file of ``kind`` beside the database file ``db``."""
    return db.with_name(f"{db.name}.{kind}.faiss")


def build(vectors: NDArray[np.float32], ids: NDArray[np.int64]) -> tuple[Any, str]:
    """An index over ``vectors (N, dim)`` with ``ids (N,)``; exact up to EXACT_LIMIT."""
    import faiss

    dim = vectors.shape[1]
    inner: Any
    if len(vectors) <= EXACT_LIMIT:
        inner, factory = faiss.IndexFlatL2(dim), "Flat"
    else:
        inner = faiss.IndexHNSWFlat(dim, HNSW_M)
        inner.hnsw.efConstruction = HNSW_EF_CONSTRUCTION
        inner.hnsw.efSearch = HNSW_EF_SEARCH
        factory = f"HNSW{HNSW_M},efConstruction={HNSW_EF_CONSTRUCTION},efSearch={HNSW_EF_SEARCH}"
    index = faiss.IndexIDMap2(inner)
    faiss.omp_set_num_threads(os.cpu_count() or 1)
    if len(vectors):
        index.add_with_ids(np.ascontiguousarray(vectors, dtype=np.float32), ids)
    return index, factory


def _write(index: Any, path: Path, meta: dict[str, Any]) -> None:
    """Write index and sidecar atomically (temp file, then rename), sidecar last."""
    import faiss

    for target, write in (
        (path, lambda p: faiss.write_index(index, str(p))),
        (path.with_suffix(".faiss.json"), lambda p: Path(p).write_text(json.dumps(meta))),
    ):
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=target.name, suffix=".tmp")
        os.close(fd)
        try:
            write(tmp)
            os.replace(tmp, target)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)


def _read(
    path: Path, generation: int, identity: str = "", dim: int = 0
) -> tuple[Any, dict[str, Any]] | str:
    """The index at ``path`` if it is current, else why not."""
    import faiss

    side = path.with_suffix(".faiss.json")
    if not path.exists() or not side.exists():
        return "index file missing"
    try:
        meta = json.loads(side.read_text())
    except (OSError, ValueError):
        return "index metadata unreadable"
    if identity and meta.get("store") != identity:
        return "index file belongs to another database"
    if meta.get("generation") != generation:
        return f"index holds generation {meta.get('generation')}, database {generation}"
    if dim and meta.get("dim") != dim:
        return f"index holds {meta.get('dim')}-d vectors, the descriptors are {dim}-d"
    try:
        index = faiss.read_index(str(path))
    except Exception:  # faiss raises RuntimeError on any corrupt file
        return "index file unreadable"
    if index.ntotal != meta.get("count"):
        return "index size does not match its metadata"
    return index, meta


#: Indexes already loaded by this process, so that a long-lived one (``mdb serve``) does not
#: re-read the file on every query: (database identity, kind) -> (generation, file state, index).
_LOADED: dict[tuple[str, str], tuple[int, tuple[int, int] | None, LoadedIndex]] = {}
_LOADED_LOCK = threading.Lock()


def _file_state(path: Path) -> tuple[int, int] | None:
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size


def load(store: Store, kind: str, *, rebuild: bool = False) -> LoadedIndex:
    """The current index of ``kind``: the file if it matches the database, else rebuilt.

    An index this process loaded before is reused while the database's generation and the
    file's modification time and size are unchanged (the result then says it was current).
    """
    generation = store.generation()
    identity = store.identity()
    path = index_path(store.path, kind)
    in_memory = str(store.path) == ":memory:"
    key = (identity, kind)
    if not rebuild:
        with _LOADED_LOCK:
            held = _LOADED.get(key)
        current = held is not None and held[0] == generation
        if held is not None and current and (in_memory or held[1] == _file_state(path)):
            cached = held[2]
            return dataclasses.replace(cached, generation=generation, rebuilt=None)
    loaded = _load(store, kind, rebuild=rebuild)
    with _LOADED_LOCK:
        _LOADED[key] = (loaded.generation, None if in_memory else _file_state(path), loaded)
    return loaded


def _load(store: Store, kind: str, *, rebuild: bool) -> LoadedIndex:
    generation = store.generation()
    identity = store.identity()
    path = index_path(store.path, kind)
    in_memory = str(store.path) == ":memory:"
    reason: str | None = "rebuild requested" if rebuild else None
    if not rebuild and not in_memory:
        got = _read(path, generation, identity, store.descriptor_options().dim)
        if not isinstance(got, str):
            index, meta = got
            return LoadedIndex(kind, index, generation, index.ntotal, meta["factory"], None)
        reason = got
    with store.snapshot():  # the generation and the vectors from one state of the database
        generation = store.generation()
        ids, vectors = store.vectors(kind)
    index, factory = build(vectors, ids)
    meta = {
        "store": identity,
        "generation": generation,
        "count": int(index.ntotal),
        "factory": factory,
        "dim": int(vectors.shape[1]),
        "kind": kind,
    }
    if not in_memory:
        try:
            _write(index, path, meta)
        except OSError as exc:  # a read-only folder: search works, the cache is not kept
            log.warning("cannot write %s: %s", path, exc)
    log.info("rebuilt %s index (%s): %s", kind, factory, reason)
    return LoadedIndex(kind, index, generation, int(index.ntotal), factory, reason)


def reindex(store: Store, options: DescriptorOptions | None = None) -> list[LoadedIndex]:
    """Recompute every descriptor from the stored targets (with new ``options``, or the
    stored ones) and rebuild the index files."""
    opt = options or store.descriptor_options()
    by_track: dict[int, Sequence[Descriptor]] = {}
    for clip in store.clips():
        times, coords = store.targets_of(clip.name)
        by_track[clip.track_id] = track_descriptors(times, coords, opt)
    store.replace_descriptors(opt, by_track)
    return [load(store, kind, rebuild=True) for kind in KINDS]


def refresh(store: Store) -> list[LoadedIndex]:
    """Bring every index file up to date with the database (after ingest or rm)."""
    return [load(store, kind) for kind in KINDS]


def held_ids(index: Any) -> NDArray[np.int64]:
    """The ids an index holds, in insertion order."""
    import faiss

    return faiss.vector_to_array(index.id_map).astype(np.int64)


def search(
    loaded: LoadedIndex, queries: NDArray[np.float32], k: int
) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    """Squared L2 distances and ids ``(n_queries, k)``, nearest first; id -1 pads."""
    q = np.ascontiguousarray(np.atleast_2d(queries), dtype=np.float32)
    k = max(1, min(k, loaded.count)) if loaded.count else 1
    if loaded.count == 0:
        return np.full((len(q), 1), np.inf, np.float32), np.full((len(q), 1), -1, np.int64)
    import faiss

    faiss.omp_set_num_threads(1)  # one query at a time: threads only add overhead here
    if loaded.prefix is not None and len(q) == 1:
        found = loaded.prefix.search(q[0], k)
        if found is not None:
            return found[0][None, :], found[1][None, :]
    distances, ids = loaded.index.search(q, k)
    return distances, ids
