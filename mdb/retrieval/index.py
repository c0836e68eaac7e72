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

from mdb.retrieval.descriptors import (
    Descriptor,
    DescriptorOptions,
    settings_of,
    stored_options,
    track_descriptors,
)
from mdb.store import Store

log = logging.getLogger(__name__)

KINDS = ("clip", "segment")
#: Up to this many vectors the index is exact (a flat L2 scan); above, IVF-Flat. Measured in
#: docs/benchmarks.md (bench_query): a flat scan costs ~20 ns per 64-d vector here.
EXACT_LIMIT = 100_000
#: From this many vectors an exact flat index is searched through a PCA-prefix bound.
PREFIX_MIN = 20_000
PREFIX_DIMS = 16
PREFIX_CANDIDATES = 128
#: Above EXACT_LIMIT: IVF-Flat with ``round(IVF_LISTS_PER_ROOT * sqrt(N))`` lists, k-means
#: trained on IVF_TRAIN_PER_LIST seeded samples per list (IVF_TRAIN_ITERATIONS iterations).
#: A search for k neighbours probes ``IVF_PROBES_PER_K * k`` lists, clamped to
#: [IVF_PROBES_MIN, IVF_PROBES_MAX]: the k-th neighbour lies farther out as k grows, so more
#: lists can hold the k nearest. Chosen in docs/retrieval.md ("Index recall"): on the 333 000
#: real segment vectors of the 10 000-clip database the part queries' 40 exact nearest are
#: found 0.99 of the time in 0.4 ms, where HNSW32 (efSearch 128) found 0.92.
IVF_LISTS_PER_ROOT = 8
IVF_TRAIN_PER_LIST = 40
IVF_TRAIN_ITERATIONS = 10
IVF_SEED = 20261212
IVF_PROBES_PER_K = 4
IVF_PROBES_MIN = 32
IVF_PROBES_MAX = 256


@dataclass
class LoadedIndex:
    """An index ready to search, and how it was obtained."""

    kind: str
    index: Any  # faiss.Index
    generation: int
    count: int
    factory: str
    rebuilt: str | None  # why it was rebuilt, or None if the file was current
    nlist: int = 0  # IVF lists, 0 for a flat index
    _prefix: list[PrefixBound | None] = dataclasses.field(default_factory=list, repr=False)

    @property
    def prefix(self) -> PrefixBound | None:
        """The exact fast path of a large flat index (None for others), made on first use:
        an ingest that only brings the index files up to date never pays for it (0.17 s at
        40 000 segment vectors)."""
        if not self._prefix:
            large = self.factory == "Flat" and self.count >= PREFIX_MIN
            self._prefix.append(PrefixBound.of(self.index) if large else None)
        return self._prefix[0]

    def __post_init__(self) -> None:
        if self.factory.startswith("IVF"):
            import faiss

            inner: Any = faiss.downcast_index(self.index.index)
            self.nlist = int(inner.nlist)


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


def ivf_lists(count: int) -> int:
    """The number of IVF lists for an index of ``count`` vectors (above EXACT_LIMIT)."""
    return max(1, round(IVF_LISTS_PER_ROOT * float(np.sqrt(count))))


def factory_for(count: int) -> str:
    """The index ``build`` makes for ``count`` vectors, as its sidecar records it."""
    if count <= EXACT_LIMIT:
        return "Flat"
    return (
        f"IVF{ivf_lists(count)},Flat,nprobe={IVF_PROBES_PER_K}k[{IVF_PROBES_MIN},"
        f"{IVF_PROBES_MAX}],train={IVF_TRAIN_PER_LIST}x{IVF_TRAIN_ITERATIONS},seed={IVF_SEED}"
    )


def probes(nlist: int, k: int) -> int:
    """The IVF lists a search for ``k`` neighbours probes in an index of ``nlist`` lists."""
    return min(nlist, max(IVF_PROBES_MIN, min(IVF_PROBES_MAX, IVF_PROBES_PER_K * k)))


def _configure(index: Any) -> None:
    """Set the default search-time parameter of a built or loaded IVF index (the probes for
    k = 10; ``search`` passes its own for each call)."""
    import faiss

    inner = faiss.downcast_index(index.index)
    if isinstance(inner, faiss.IndexIVF):
        inner.nprobe = probes(inner.nlist, 10)


def build(vectors: NDArray[np.float32], ids: NDArray[np.int64]) -> tuple[Any, str]:
    """An index over ``vectors (N, dim)`` with ``ids (N,)``; exact up to EXACT_LIMIT, then
    IVF-Flat (``factory_for``). Deterministic: the k-means sample and seed are fixed."""
    import faiss

    dim = vectors.shape[1]
    x = np.ascontiguousarray(vectors, dtype=np.float32)
    factory = factory_for(len(x))
    faiss.omp_set_num_threads(os.cpu_count() or 1)
    inner: Any
    if factory == "Flat":
        inner = faiss.IndexFlatL2(dim)
        index = faiss.IndexIDMap2(inner)
    else:
        nlist = ivf_lists(len(x))
        quantizer = faiss.IndexFlatL2(dim)
        inner = faiss.IndexIVFFlat(quantizer, dim, nlist)
        inner.cp.seed = IVF_SEED
        inner.cp.niter = IVF_TRAIN_ITERATIONS
        inner.cp.max_points_per_centroid = IVF_TRAIN_PER_LIST
        n_train = min(len(x), IVF_TRAIN_PER_LIST * nlist)
        sample = np.random.default_rng(IVF_SEED).choice(len(x), n_train, replace=False)
        inner.train(x[np.sort(sample)])
        index = faiss.IndexIDMap2(inner)  # the wrappers keep inner and quantizer alive
        _configure(index)
    if len(x):
        index.add_with_ids(x, ids)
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


def read_index(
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
    count = meta.get("count")
    want = factory_for(count) if isinstance(count, int) else None
    if meta.get("factory") != want:  # other parameters (or an older mdb's HNSW): rebuild
        return f"index built as {meta.get('factory')}, this mdb builds {want}"
    try:
        index = faiss.read_index(str(path))
    except Exception:  # faiss raises RuntimeError on any corrupt file
        return "index file unreadable"
    if index.ntotal != meta.get("count"):
        return "index size does not match its metadata"
    _configure(index)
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
        got = read_index(path, generation, identity, stored_options(store).dim)
        if not isinstance(got, str):
            index, meta = got
            return LoadedIndex(kind, index, generation, index.ntotal, meta["factory"], None)
        reason = got
    with store.snapshot():  # the generation and the vectors from one state of the database
        generation = store.generation()
        ids, vectors = store.vectors(kind, stored_options(store).dim)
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
    opt = options or stored_options(store)
    by_track: dict[int, Sequence[Descriptor]] = {}
    for clip in store.clips():
        times, coords = store.targets_of(clip.name)
        by_track[clip.track_id] = track_descriptors(times, coords, opt)
    store.replace_descriptors(settings_of(opt), by_track)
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
    """Squared L2 distances and ids ``(n_queries, k)``, nearest first; id -1 pads.

    Exact for a flat index; an IVF index probes ``probes(nlist, k)`` lists per query."""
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
    if loaded.nlist:
        params = faiss.SearchParametersIVF()
        params.nprobe = probes(loaded.nlist, k)
        distances, ids = loaded.index.search(q, k, params=params)
    else:
        distances, ids = loaded.index.search(q, k)
    return distances, ids
