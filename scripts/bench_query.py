"""Query latency, build time and recall of the descriptor index at 10 000 to 1 000 000 vectors.

Descriptors are realistic, not uniform noise: a few thousand real descriptors (clip and
segment, ``mdb.retrieval.descriptors.track_descriptors`` of DPPLA targets) of seeded synthetic
gestures and smooth paths, grown to 1 000 000 by mixing each with a near neighbour and adding a
little Gaussian noise; the queries are 1 000 more such vectors, held out of the index. Every index
is wrapped in ``IndexIDMap2`` as ``mdb.retrieval.index.build`` does and queried one vector at a time
with k = 10, as the CLI does. Measures:

* the exact ``IndexFlatL2`` at each size with 1 and 2 faiss threads, and other exact
  single-query paths at 100 000 (numpy matvec, ``IndexFlatIP`` over norm-augmented vectors, a
  PCA-prefix lower bound with exact re-ranking) plus float16 storage (not exact);
* HNSW at 100 000 (would the approximate index be needed there?);
* HNSW (M 16/32, efConstruction 40/80, efSearch 32-256), IVF-Flat (nlist = 4 sqrt(N),
  nprobe 8-64) and the index ``mdb.retrieval.index.build`` ships (IVF-Flat, ``factory_for``) at
  1 000 000: build time, median / p99 latency, recall at 10 against the exact index,
  serialized size.

The full run writes its section of ``docs/benchmarks.md``; ``--quick`` stops at 100 000 and
writes nothing.

    .venv/bin/python scripts/bench_query.py [--quick]

``--store`` measures instead the whole-clip query through the store (``mdb.retrieval.query.query``,
k = 10, one faiss thread) with and without ``rerank="dtw"`` on a database of ``--clips``
(100 000) synthetic clips built as ``scripts/bench_serve.py`` builds its own (cached under
``/tmp``), and writes its own section (``bench_query_store``).
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import platform
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import faiss
import numpy as np
from numpy.typing import NDArray

from harness import BENCHMARKS, cpu_model, load_average, write_section
from mdb.datasets import gesture, smooth_3d
from mdb.datasets.trajectories import GESTURES
from mdb.dppla import approximate
from mdb.retrieval import index as mdb_index
from mdb.retrieval.descriptors import DescriptorOptions, track_descriptors

K = 10
DIM = DescriptorOptions().dim  # the shipped descriptors (65 since the duration element)
RATE = 100.0
#: Synthetic trajectories that give the real ("base") descriptors.
N_TRAJECTORIES = 600
TRAJECTORY_SEED = 20261212
#: Growth: each new vector mixes a base descriptor with one of its NEIGHBOURS nearest base
#: descriptors (weight U(0, MIX_MAX)) and adds N(0, (NOISE_FRACTION * per-dimension std)^2).
NEIGHBOURS = 8
MIX_MAX = 0.5
NOISE_FRACTION = 0.02
GROW_SEED, QUERY_SEED = 1, 2
N_QUERIES = 1000
PASSES = 3
TWO_THREAD_QUERIES = 300
WARMUP = 20
LATENCY_GOAL_EXACT = 1e-3
LATENCY_GOAL_ANN = 2e-3
RECALL_GOAL = 0.95
#: PCA-prefix exact search: leading principal dimensions scanned, candidates re-ranked.
PREFIX_DIMS = ((8, 256), (12, 192), (16, 128), (24, 96))
BOUND_SLACK = 1e-3  # relative slack on the proof (float32 rounding of rotation and sums)

Array = NDArray[np.float32]


# ---------------------------------------------------------------------------------- data


def base_descriptors() -> tuple[Array, int]:
    """Real descriptors of N_TRAJECTORIES seeded synthetic trajectories, and that count.

    Trajectory i: kind ``(GESTURES + ("smooth",))[i % 6]``, duration U(1, 6) s at 100 Hz,
    size U(0.1, 0.4) m (a smooth path, ~0.3 m span, is scaled by size / 0.3), white noise
    0, 0.5 or 2 mm, seed 1000 + i; DPPLA at rate 0.85, targets at ``indices / rate``; the clip
    descriptor and every segment descriptor (default options) are kept.
    """
    rng = np.random.default_rng(TRAJECTORY_SEED)
    kinds = (*GESTURES, "smooth")
    out: list[Array] = []
    for i in range(N_TRAJECTORIES):
        n = int(round(rng.uniform(1.0, 6.0) * RATE))
        size = float(rng.uniform(0.1, 0.4))
        noise = float(rng.choice([0.0, 0.0005, 0.002]))
        kind = kinds[i % len(kinds)]
        if kind == "smooth":
            X = smooth_3d(n, rate=RATE, seed=1000 + i, noise=noise) * (size / 0.3)
        else:
            X = gesture(kind, n=n, rate=RATE, size=size, seed=1000 + i, noise=noise)
        a = approximate(X, rate=0.85)
        out += [d.vector for d in track_descriptors(a.indices / RATE, a.points)]
    return np.asarray(out, dtype=np.float32), N_TRAJECTORIES


def grow(base: Array, n: int, seed: int) -> Array:
    """``n`` new vectors near the base descriptors (see the module constants)."""
    rng = np.random.default_rng(seed)
    flat = faiss.IndexFlatL2(base.shape[1])
    flat.add(base)
    _, nn = flat.search(base, NEIGHBOURS + 1)
    nn = nn[:, 1:]
    spread = base.std(axis=0)
    out = np.empty((n, base.shape[1]), np.float32)
    for lo in range(0, n, 100_000):
        m = min(100_000, n - lo)
        i = rng.integers(0, len(base), m)
        j = nn[i, rng.integers(0, NEIGHBOURS, m)]
        a = rng.uniform(0.0, MIX_MAX, m).astype(np.float32)[:, None]
        noise = rng.normal(size=(m, base.shape[1])).astype(np.float32) * (NOISE_FRACTION * spread)
        out[lo : lo + m] = (1 - a) * base[i] + a * base[j] + noise
    return out


# ------------------------------------------------------------------------------- timing


@dataclass
class Timing:
    """Single-query latencies (seconds): median over passes of each pass's median and p99."""

    median: float
    p99: float


def latency(search: Callable[[Array], Any], queries: Array, passes: int = PASSES) -> Timing:
    """Time ``search(q (1, dim))`` one query at a time over ``queries``, ``passes`` times."""
    for i in range(min(WARMUP, len(queries))):
        search(queries[i : i + 1])
    meds, p99s = [], []
    for _ in range(passes):
        ts = np.empty(len(queries))
        for i in range(len(queries)):
            q = queries[i : i + 1]
            t0 = time.perf_counter()
            search(q)
            ts[i] = time.perf_counter() - t0
        meds.append(float(np.median(ts)))
        p99s.append(float(np.percentile(ts, 99)))
    return Timing(statistics.median(meds), statistics.median(p99s))


def ids_of(search: Callable[[Array], Any], queries: Array) -> NDArray[np.int64]:
    """The ids ``(n, K)`` that ``search`` answers for each query, one at a time."""
    return np.vstack(
        [
            np.asarray(search(queries[i : i + 1])[1]).reshape(1, -1)[:, :K]
            for i in range(len(queries))
        ]
    )


def ground_truth(flat: Any, X: Array, queries: Array, extra: int = 40) -> NDArray[np.int64]:
    """The exact top K ids: a batched flat search for K + ``extra`` candidates, re-ranked in
    float64 (so that float32 near-ties do not decide which answer counts as right)."""
    _, cand = flat.search(queries, K + extra)
    out = np.empty((len(queries), K), np.int64)
    for i, c in enumerate(cand):
        d = np.sum((X[c].astype(np.float64) - queries[i].astype(np.float64)) ** 2, axis=1)
        out[i] = c[np.argsort(d, kind="stable")[:K]]
    return out


def recall(found: NDArray[np.int64], truth: NDArray[np.int64]) -> tuple[float, float]:
    """Recall at K (mean share of the true top K found) and the share of exact top-K sets."""
    hits = [len(set(f.tolist()) & set(t.tolist())) for f, t in zip(found, truth, strict=True)]
    return float(np.mean(hits)) / K, float(np.mean([h == K for h in hits]))


def nbytes(index: Any) -> int:
    """Serialized size of a faiss index."""
    return int(faiss.serialize_index(index).nbytes)


def faiss_search(index: Any) -> Callable[[Array], Any]:
    """Single-query search of a faiss index, k = K."""
    return lambda q: index.search(q, K)


# ------------------------------------------------------------------- exact alternatives


def numpy_matvec(X: Array) -> Callable[[Array], Any]:
    """Exact: ``|x|^2 - 2 x.q`` by one BLAS matvec (norms precomputed), then argpartition."""
    n2 = np.einsum("ij,ij->i", X, X)

    def search(q: Array) -> tuple[Array, NDArray[np.int64]]:
        d = n2 - 2.0 * (X @ q[0])
        top = np.argpartition(d, K - 1)[:K]
        top = top[np.argsort(d[top])]
        return d[top] + float(q[0] @ q[0]), top.astype(np.int64)

    return search


def flat_ip_augmented(X: Array, ids: NDArray[np.int64]) -> tuple[Any, Callable[[Array], Any]]:
    """Exact: ``IndexFlatIP`` over ``[x, -|x|^2 / 2]`` queried with ``[q, 1]``."""
    aug = np.hstack([X, -0.5 * np.einsum("ij,ij->i", X, X)[:, None]]).astype(np.float32)
    index = faiss.IndexIDMap2(faiss.IndexFlatIP(X.shape[1] + 1))
    index.add_with_ids(aug, ids)
    one = np.ones((1, 1), np.float32)
    return index, lambda q: index.search(np.hstack([q, one]), K)


@dataclass
class PrefixBound:
    """Exact k-NN through a lower bound on a PCA prefix, then exact re-ranking.

    The vectors are rotated onto their principal axes (an orthonormal rotation keeps every L2
    distance), and a flat index over the first ``dims`` coordinates gives, for each point, a
    lower bound of its distance to the query. The ``candidates`` smallest bounds are
    re-ranked with exact distances on the original vectors; if the largest bound among them
    exceeds the K-th exact distance, no other point can be nearer (its distance is at least
    its bound) and the answer is proven exact. Otherwise the full flat index answers.
    """

    X: Array
    ids: NDArray[np.int64]
    dims: int
    candidates: int
    fallback: Any
    mean: Array = field(init=False)
    rotation: Array = field(init=False)
    prefix: Any = field(init=False)
    fallbacks: int = 0

    def __post_init__(self) -> None:
        self.mean = self.X.mean(axis=0)
        C = self.X - self.mean
        cov = np.zeros((C.shape[1], C.shape[1]))
        for lo in range(0, len(C), 200_000):
            block = C[lo : lo + 200_000].astype(np.float64)
            cov += block.T @ block
        _, vecs = np.linalg.eigh(cov)
        self.rotation = np.ascontiguousarray(vecs[:, ::-1][:, : self.dims], dtype=np.float32)
        self.prefix = faiss.IndexFlatL2(self.dims)
        for lo in range(0, len(C), 200_000):
            self.prefix.add(np.ascontiguousarray(C[lo : lo + 200_000] @ self.rotation))

    def search(self, q: Array) -> tuple[Array, NDArray[np.int64]]:
        """Squared distances and ids ``(1, K)`` of the exact nearest K to ``q (1, dim)``."""
        y = (q - self.mean) @ self.rotation
        bound, cand = self.prefix.search(y, self.candidates)
        c = cand[0]
        d = np.einsum("ij,ij->i", self.X[c] - q, self.X[c] - q)
        top = np.argpartition(d, K - 1)[:K]
        if not bound[0, -1] > d[top].max() * (1 + BOUND_SLACK):
            self.fallbacks += 1
            return self.fallback.search(q, K)
        top = top[np.argsort(d[top])]
        return d[top][None], self.ids[c[top]][None]


# ----------------------------------------------------------------------------- report


def ms(seconds: float) -> str:
    """Seconds as milliseconds, 3 decimals."""
    return f"{seconds * 1e3:.3f}"


def mb(n: int) -> str:
    """Bytes as MB."""
    return f"{n / 1e6:,.1f}"


@dataclass
class Row:
    """One measured configuration."""

    n: int
    method: str
    exact: str
    build: float | None
    t1: Timing
    t2: Timing | None
    rec: float
    same: float
    size: int | None
    note: str = ""

    def cells(self) -> list[str]:
        """Markdown cells."""
        t2 = self.t2
        return [
            f"{self.n:,}",
            self.method,
            self.exact,
            "" if self.build is None else f"{self.build:.2f}",
            ms(self.t1.median),
            ms(self.t1.p99),
            "" if t2 is None else ms(t2.median),
            "" if t2 is None else ms(t2.p99),
            f"{self.rec:.4f}",
            f"{self.same:.3f}",
            "" if self.size is None else mb(self.size),
            self.note,
        ]


HEADER = (
    "| N | method | exact | build s | median ms (1 thread) | p99 ms (1 thread) "
    "| median ms (2 threads) | p99 ms (2 threads) | recall@10 | exact top-10 share "
    "| size MB | note |\n|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"
)


def table(rows: list[Row]) -> list[str]:
    """A markdown table of rows."""
    return [HEADER] + ["| " + " | ".join(r.cells()) + " |" for r in rows]


def measure(
    n: int,
    method: str,
    exact: str,
    build: float | None,
    search: Callable[[Array], Any],
    queries: Array,
    truth: NDArray[np.int64],
    size: int | None,
    *,
    threads: tuple[int, ...] = (1, 2),
    passes: int = PASSES,
    note: str = "",
) -> Row:
    """Latency with each thread count, recall against ``truth``; prints the row."""
    timings = []
    for t in threads:
        faiss.omp_set_num_threads(t)
        if t == 1:
            timings.append(latency(search, queries, passes))
        else:  # 2 threads: one pass over fewer queries (slow when the other core is busy)
            timings.append(latency(search, queries[:TWO_THREAD_QUERIES], 1))
    faiss.omp_set_num_threads(1)
    rec, same = recall(ids_of(search, queries), truth)
    row = Row(
        n,
        method,
        exact,
        build,
        timings[0],
        timings[1] if len(timings) > 1 else None,
        rec,
        same,
        size,
        note,
    )
    print("| " + " | ".join(row.cells()) + " |", flush=True)
    return row


# ------------------------------------------------------------------------------- main


def store_bench(clips: int, queries: int, write: bool) -> None:
    """Whole-clip query latency through the store, with and without the re-rank."""
    import random

    from bench_serve import build

    from mdb.retrieval.query import query
    from mdb.store import Store

    db = Path(f"/tmp/mdb_bench_query_store/{clips}.db")
    db.parent.mkdir(parents=True, exist_ok=True)
    if not db.exists():
        build(db, clips)
    faiss.omp_set_num_threads(1)
    with Store(db) as store:
        names = store.names()
        pick = random.Random(SEED_QUERIES).sample(names, queries)
        rows = []
        for rerank in (None, "dtw"):
            query(store, pick[0], k=K, rerank=rerank)  # loads the index, compiles numba
            for label in ("first pass", "second pass"):
                times = []
                for name in pick:
                    t0 = time.perf_counter()
                    query(store, name, k=K, rerank=rerank)
                    times.append(time.perf_counter() - t0)
                times.sort()
                med = 1e3 * statistics.median(times)
                p99 = 1e3 * times[min(len(times) - 1, int(0.99 * len(times)))]
                rows.append((str(rerank or "none"), label, med, p99))
                print(f"rerank={rerank} {label}: median {med:.2f} ms, p99 {p99:.2f} ms", flush=True)
                if rerank is None:
                    break  # nothing is cached without the re-rank
        rows.append(("dtw", "first pass, targets read", *_without_paths(store, pick)))
        print(f"rerank=dtw targets read: median {rows[-1][2]:.2f} ms", flush=True)
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        f"Measured {now} on {platform.node()} ({cpu_model()}, {os.cpu_count()} cores, "
        f"load average {load_average()}); `scripts/bench_query.py --store --clips {clips}`: "
        f"{queries} whole-clip queries (`mdb.retrieval.query.query`, k = {K}, clips drawn with "
        "seed "
        f"{SEED_QUERIES}) on a database of {clips} synthetic clips (`bench_serve.build`), one "
        "faiss thread. The re-rank's first pass takes each candidate's path from its "
        "descriptor row (stored at ingest since schema 6, read with the candidates' spans); "
        "the second finds them in its memory cache (`mdb.retrieval.rerank.PathCache`); "
        "'targets read' is the first pass of a database whose rows have no paths (stored "
        "before schema 6), whose candidates' targets are read (one SQLite read per query).",
        "",
        "| rerank | pass | median ms | p99 ms |",
        "|---|---|---|---|",
        *(f"| {r} | {p} | {m:.2f} | {q:.2f} |" for r, p, m, q in rows),
    ]
    print("\n".join(lines))
    if write:
        write_section(BENCHMARKS, "bench_query_store", "\n" + "\n".join(lines) + "\n")


SEED_QUERIES = 20261218


def _without_paths(store: Any, pick: list[str]) -> tuple[float, float]:
    """Median and p99 ms of the re-ranked first pass when the descriptor rows have no paths
    (a database from before schema 6), in a transaction rolled back afterwards."""
    from mdb.retrieval import rerank
    from mdb.retrieval.query import query

    conn = store.conn
    conn.execute("BEGIN")
    try:
        conn.execute("UPDATE descriptors SET path = NULL WHERE kind = 'clip'")
        rerank.CACHE = rerank.PathCache()
        times = []
        for name in pick:
            t0 = time.perf_counter()
            query(store, name, k=K, rerank="dtw")
            times.append(time.perf_counter() - t0)
    finally:
        conn.execute("ROLLBACK")
    times.sort()
    return 1e3 * statistics.median(times), 1e3 * times[min(len(times) - 1, int(0.99 * len(times)))]


def main() -> None:  # noqa: PLR0915 - a report: one section after another
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10k and 100k only, write nothing")
    parser.add_argument("--store", action="store_true", help="whole-clip queries via the store")
    parser.add_argument("--clips", type=int, default=100_000, help="with --store: clips")
    parser.add_argument("--queries", type=int, default=300, help="with --store: queries")
    parser.add_argument("--no-write", action="store_true", help="with --store: print only")
    args = parser.parse_args()
    if args.store:
        store_bench(args.clips, args.queries, not args.no_write)
        return
    t_start = time.perf_counter()
    started = datetime.datetime.now(datetime.UTC)
    load_start = load_average()
    sizes = (10_000, 100_000) if args.quick else (10_000, 100_000, 1_000_000)
    threads_default = faiss.omp_get_max_threads()

    approximate(np.random.default_rng(0).normal(size=(100, 3)), rate=0.85)  # compile
    t0 = time.perf_counter()
    base, n_traj = base_descriptors()
    t_base = time.perf_counter() - t0
    if len(base) >= sizes[0]:
        base = base[: sizes[0] // 2]
    X_all = np.vstack([base, grow(base, sizes[-1] - len(base), GROW_SEED)])
    queries = grow(base, N_QUERIES, QUERY_SEED)
    print(
        f"{len(base):,} base descriptors from {n_traj} trajectories in {t_base:.1f} s; "
        f"{len(X_all):,} vectors, {len(queries):,} queries",
        flush=True,
    )

    exact_rows: list[Row] = []
    alt_rows: list[Row] = []
    ann100_rows: list[Row] = []
    ann_rows: list[Row] = []
    print(HEADER, flush=True)
    flat_median: dict[int, dict[int, float]] = {}
    for n in sizes:
        X = X_all[:n]
        ids = np.arange(n, dtype=np.int64)
        faiss.omp_set_num_threads(threads_default)
        t0 = time.perf_counter()
        flat = faiss.IndexIDMap2(faiss.IndexFlatL2(DIM))
        flat.add_with_ids(X, ids)
        t_flat = time.perf_counter() - t0
        truth = ground_truth(flat, X, queries)
        q_lat = queries if n < 1_000_000 else queries[:100]
        row = measure(
            n,
            "Flat (IndexFlatL2)",
            "yes",
            t_flat,
            faiss_search(flat),
            q_lat,
            truth[: len(q_lat)],
            nbytes(flat),
            passes=PASSES if n < 1_000_000 else 1,
        )
        exact_rows.append(row)
        flat_median[n] = {1: row.t1.median, 2: row.t2.median if row.t2 else math.nan}

        if n == 100_000 or n == sizes[-1]:
            for dims, cand in PREFIX_DIMS if n == 100_000 else ((16, 128),):
                t0 = time.perf_counter()
                pb = PrefixBound(X, ids, dims, cand, flat)
                t_pb = time.perf_counter() - t0
                size = nbytes(pb.prefix) + pb.rotation.nbytes + pb.mean.nbytes
                pb.fallbacks = 0
                row = measure(
                    n,
                    f"PCA-prefix bound ({dims} dims, {cand} candidates) + exact re-rank",
                    "yes (proven bound)",
                    t_pb,
                    pb.search,
                    queries,
                    truth,
                    size,
                    threads=(1,),
                )
                calls = (WARMUP + PASSES * len(queries)) + len(queries)
                row.note = (
                    f"full-scan fallback {pb.fallbacks} of {calls} calls; size "
                    "excludes the vectors, which the flat fallback holds"
                )
                alt_rows.append(row)
        if n == 100_000:
            t0 = time.perf_counter()
            shipped = mdb_index.LoadedIndex(
                "clip", flat, 0, n, "Flat", None
            )  # builds its prefix bound
            t_shipped = time.perf_counter() - t0
            alt_rows.append(
                measure(
                    n,
                    "**mdb.retrieval.index.search as shipped** (Flat + PrefixBound, "
                    f"{mdb_index.PREFIX_DIMS} dims, {mdb_index.PREFIX_CANDIDATES} candidates)",
                    "yes (proven bound, flat fallback)",
                    t_shipped,
                    lambda q, shipped=shipped: mdb_index.search(shipped, q, K),  # type: ignore[misc]
                    queries,
                    truth,
                    None,
                    threads=(1,),
                    note="build = the bound's set-up when the index is loaded",
                )
            )
            alt_rows.append(
                measure(
                    n,
                    "numpy matvec (OpenBLAS, default threads)",
                    "yes (same |x|^2 - 2 x.q as Flat's BLAS path)",
                    None,
                    numpy_matvec(X),
                    queries,
                    truth,
                    None,
                    threads=(1,),
                    note="faiss thread count does not apply",
                )
            )
            t0 = time.perf_counter()
            ip_index, ip_search = flat_ip_augmented(X, ids)
            t_ip = time.perf_counter() - t0
            alt_rows.append(
                measure(
                    n,
                    "IndexFlatIP over [x, -|x|^2/2]",
                    "yes (up to rounding)",
                    t_ip,
                    ip_search,
                    queries,
                    truth,
                    nbytes(ip_index),
                )
            )
            del ip_index
            t0 = time.perf_counter()
            fp16 = faiss.IndexIDMap2(
                faiss.IndexScalarQuantizer(DIM, faiss.ScalarQuantizer.QT_fp16, faiss.METRIC_L2)
            )
            fp16.train(X)
            fp16.add_with_ids(X, ids)
            t_fp16 = time.perf_counter() - t0
            alt_rows.append(
                measure(
                    n,
                    "float16 storage (IndexScalarQuantizer fp16)",
                    "no (rounded vectors)",
                    t_fp16,
                    faiss_search(fp16),
                    queries,
                    truth,
                    nbytes(fp16),
                )
            )
            del fp16
            for m, efc in ((16, 40), (32, 80)):
                ann100_rows += hnsw_rows(n, X, ids, m, efc, queries, truth, threads_default)
        if n == 1_000_000:
            del flat
            for m, efc in ((16, 40), (32, 80)):  # each M built once; efSearch swept
                ann_rows += hnsw_rows(n, X, ids, m, efc, queries, truth, threads_default)
            ann_rows += ivf_rows(n, X, ids, queries, truth, threads_default)
            ann_rows.append(shipped_row(n, X, ids, queries, truth, threads_default))

    wall = time.perf_counter() - t_start
    lines = report(
        args,
        started,
        load_start,
        wall,
        len(base),
        n_traj,
        sizes,
        exact_rows,
        alt_rows,
        ann100_rows,
        ann_rows,
        flat_median,
        threads_default,
    )
    text = "\n".join(lines)
    print()
    print(text)
    if not args.quick:
        write_section(BENCHMARKS, "bench_query", text)


def hnsw_rows(
    n: int,
    X: Array,
    ids: NDArray[np.int64],
    m: int,
    efc: int,
    queries: Array,
    truth: NDArray[np.int64],
    threads: int,
) -> list[Row]:
    """Build ``IndexIDMap2(IndexHNSWFlat(M=m, efConstruction=efc))`` and sweep efSearch."""
    faiss.omp_set_num_threads(threads)
    t0 = time.perf_counter()
    inner = faiss.IndexHNSWFlat(DIM, m)
    inner.hnsw.efConstruction = efc
    index = faiss.IndexIDMap2(inner)
    index.add_with_ids(X, ids)
    t_build = time.perf_counter() - t0
    size = nbytes(index)
    rows = []
    for ef in (32, 64, 128, 256):
        inner.hnsw.efSearch = ef
        note = "the HNSW mdb shipped before" if (m, efc, ef) == (32, 80, 128) else ""
        rows.append(
            measure(
                n,
                f"HNSW M={m} efConstruction={efc} efSearch={ef}",
                "no",
                t_build,
                faiss_search(index),
                queries,
                truth,
                size,
                note=note,
            )
        )
    return rows


def shipped_row(
    n: int, X: Array, ids: NDArray[np.int64], queries: Array, truth: NDArray[np.int64], threads: int
) -> Row:
    """The index ``mdb.retrieval.index.build`` makes for ``n`` vectors, timed like the others."""
    faiss.omp_set_num_threads(threads)
    t0 = time.perf_counter()
    index, factory = mdb_index.build(X, ids)
    t_build = time.perf_counter() - t0
    return measure(
        n,
        f"**mdb.retrieval.index.build as shipped** ({factory}; k = {K}: "
        f"{mdb_index.probes(mdb_index.ivf_lists(n), K)} probes)",
        "no",
        t_build,
        faiss_search(index),
        queries,
        truth,
        nbytes(index),
        note="mdb.retrieval.index default",
    )


def ivf_rows(
    n: int,
    X: Array,
    ids: NDArray[np.int64],
    queries: Array,
    truth: NDArray[np.int64],
    threads: int,
) -> list[Row]:
    """Train and fill IVF-Flat with nlist = 4 sqrt(N) (k-means on 64 points per list)."""
    faiss.omp_set_num_threads(threads)
    nlist = int(round(4 * math.sqrt(n)))
    t0 = time.perf_counter()
    quantizer = faiss.IndexFlatL2(DIM)
    inner = faiss.IndexIVFFlat(quantizer, DIM, nlist)
    sample = np.random.default_rng(3).choice(n, min(n, 64 * nlist), replace=False)
    inner.train(X[np.sort(sample)])
    index = faiss.IndexIDMap2(inner)
    index.add_with_ids(X, ids)
    t_build = time.perf_counter() - t0
    size = nbytes(index)
    rows = []
    for nprobe in (8, 16, 32, 64):
        inner.nprobe = nprobe
        rows.append(
            measure(
                n,
                f"IVF-Flat nlist={nlist} nprobe={nprobe}",
                "no",
                t_build,
                faiss_search(index),
                queries,
                truth,
                size,
            )
        )
    return rows


def report(
    args: argparse.Namespace,
    started: datetime.datetime,
    load_start: str,
    wall: float,
    n_base: int,
    n_traj: int,
    sizes: tuple[int, ...],
    exact_rows: list[Row],
    alt_rows: list[Row],
    ann100_rows: list[Row],
    ann_rows: list[Row],
    flat_median: dict[int, dict[int, float]],
    threads_default: int,
) -> list[str]:
    """The markdown section."""
    command = ".venv/bin/python scripts/bench_query.py" + (" --quick" if args.quick else "")
    lines = [
        "## Query latency and recall (`scripts/bench_query.py`)",
        "",
        "Generated by the script; do not edit by hand.",
        "",
        f"- Machine: {cpu_model()}, {os.cpu_count()} cores; faiss default "
        f"{threads_default} OpenMP threads.",
        f"- Software: Python {platform.python_version()}, numpy {np.__version__}, "
        f"faiss {faiss.__version__}.",
        f"- Command: `{command}`",
        f"- Date: {started:%Y-%m-%d %H:%M} UTC. Load average (1, 5, 15 min) at start "
        f"{load_start}, at end {load_average()}: the machine is shared, so timings carry "
        "noise. Wall time of the whole run: "
        f"{wall / 60:.1f} min.",
        "",
        "### Data",
        "",
        f"- Base: {n_base:,} real descriptors ({DIM}-d, default `DescriptorOptions`, clip and "
        f"segment descriptors pooled) from {n_traj} trajectories "
        f"(`numpy.random.default_rng({TRAJECTORY_SEED})`): trajectory i is "
        '`(GESTURES + ("smooth",))[i % 6]`, duration U(1, 6) s at 100 Hz, size U(0.1, 0.4) m '
        "(`smooth_3d`, ~0.3 m span, scaled by size / 0.3), white noise 0, 0.5 or 2 mm "
        "(equally likely), seed 1000 + i; `approximate(X, rate=0.85)`, targets at "
        "`indices / 100`, `track_descriptors`.",
        f"- Growth to {sizes[-1]:,}: the base descriptors first, then vectors "
        f"`(1 - a) b_i + a b_j + e` with i uniform over the base, j uniform among the "
        f"{NEIGHBOURS} nearest other base descriptors of b_i, a ~ U(0, {MIX_MAX}), e ~ "
        f"N(0, ({NOISE_FRACTION} s_d)^2) per dimension d, s_d the base's per-dimension "
        f"standard deviation (`default_rng({GROW_SEED})`). Each size is a prefix of the same "
        "sequence.",
        f"- Queries: {N_QUERIES:,} more vectors made the same way with `default_rng("
        f"{QUERY_SEED})` (held out: not in any index).",
        f"- Latency: `index.search(q, {K})` with one `(1, {DIM})` query at a time (the CLI's "
        f"case) on `IndexIDMap2`-wrapped indexes, after {WARMUP} warm-up queries; "
        f"{PASSES} passes over the queries, the table shows the median over passes of each "
        f"pass's median and 99th percentile at 1 thread; the 2-thread columns are one pass over "
        f"the first {TWO_THREAD_QUERIES} queries (Flat at 1,000,000: one pass over 100 queries "
        "at each thread count). "
        "Build times use the default threads. Recall at 10: the mean share of the exact "
        "top 10 found (IndexFlatL2 batched for 50 candidates, re-ranked in float64); "
        '"exact top-10 share": queries whose whole top 10 matches. Size: '
        "`faiss.serialize_index` bytes.",
        "",
    ]
    # goals
    by = {(r.n, r.method): r for r in exact_rows + alt_rows + ann100_rows + ann_rows}
    goal_lines = ["### Goals", "", "| goal | result | met |", "|---|---|---|"]
    f100 = by.get((100_000, "Flat (IndexFlatL2)"))
    if f100 and f100.t2:
        for t, tm in ((1, f100.t1), (2, f100.t2)):
            goal_lines.append(
                f"| median <= 1 ms at 100,000, exact, faiss IndexFlatL2, {t} thread(s) | "
                f"{ms(tm.median)} ms (p99 {ms(tm.p99)} ms) | "
                f"{'met' if tm.median <= LATENCY_GOAL_EXACT else 'not met'} |"
            )
    exact_alts = [r for r in alt_rows if r.n == 100_000 and r.exact.startswith("yes")]
    if exact_alts:
        best = min(exact_alts, key=lambda r: r.t1.median)
        goal_lines.append(
            f"| median <= 1 ms at 100,000, exact, best other exact path | {best.method}: "
            f"{ms(best.t1.median)} ms (p99 {ms(best.t1.p99)} ms), recall {best.rec:.4f} | "
            f"{'met' if best.t1.median <= LATENCY_GOAL_EXACT and best.rec == 1.0 else 'not met'}"
            " |"
        )
    ok = [r for r in ann_rows if r.t1.median <= LATENCY_GOAL_ANN and r.rec >= RECALL_GOAL]
    pick: Row | None = None
    if ann_rows:
        if ok:
            top = max(r.rec for r in ok)
            pick = min((r for r in ok if r.rec >= top - 0.002), key=lambda r: r.t1.median)
            goal_lines.append(
                f"| median <= 2 ms at 1,000,000 with recall@10 >= 0.95 | {len(ok)} of "
                f"{len(ann_rows)} configurations; recommended {pick.method}: "
                f"{ms(pick.t1.median)} ms (p99 {ms(pick.t1.p99)} ms), recall {pick.rec:.4f} "
                "| met |"
            )
        else:
            goal_lines.append(
                "| median <= 2 ms at 1,000,000 with recall@10 >= 0.95 | none | not met |"
            )
        cur = next((r for r in ann_rows if r.note == "mdb.retrieval.index default"), None)
        if cur:
            goal_lines.append(
                f"| (`mdb.retrieval.index` as shipped at 1,000,000) | {cur.method}: "
                f"{ms(cur.t1.median)} ms (p99 {ms(cur.t1.p99)} ms), recall {cur.rec:.4f} | "
                f"{'met' if cur in ok else 'not met'} |"
            )
    lines += goal_lines + [""]

    lines += ["### Exact IndexFlatL2 at each size", ""] + table(exact_rows) + [""]
    ns = sorted(flat_median)
    if len(ns) >= 2:
        per = statistics.median(flat_median[n][1] / n for n in ns[1:])
        lines.append(
            f"Flat's single-query time grows ~linearly ({per * 1e9:.1f} ns per vector, "
            f"1 thread, from N >= {ns[1]:,}): it reaches 1 ms near "
            f"{LATENCY_GOAL_EXACT / per:,.0f} vectors and 2 ms near "
            f"{LATENCY_GOAL_ANN / per:,.0f}. A second faiss thread did not help a single "
            "query here: it adds OpenMP overhead, and stalls badly when the other core is busy."
        )
        lines.append("")
    lines += [
        "### Other single-query paths (exact unless stated)",
        "",
        "The PCA-prefix bound is not in faiss: it would be a change to `mdb.retrieval.index`. "
        "It is "
        "exact by construction (a rotation keeps distances; the distance over a prefix of "
        "coordinates is a lower bound; a relative slack of "
        f"{BOUND_SLACK:g} covers float32 rounding; unproven queries fall back to the full "
        "scan). numpy's matvec and the augmented inner product compute the same "
        "`|x|^2 - 2 x.q` expansion as faiss's batched BLAS path and so are exact up to its "
        "float32 rounding (near-ties may swap); float16 storage changes the vectors and is "
        "not exact.",
        "",
    ]
    lines += table(alt_rows) + [""]
    if ann100_rows:
        lines += ["### HNSW at 100,000 (is an approximate index needed there?)", ""]
        lines += table(ann100_rows) + [""]
    if ann_rows:
        lines += ["### Approximate indexes at 1,000,000", ""] + table(ann_rows) + [""]
        lines.append(
            "HNSW was built once per M (efConstruction 40 for M = 16, 80 for M = 32, the "
            "index mdb shipped before) and efSearch swept at query time; IVF trained k-means "
            "on 64 points per list; the shipped IVF as `mdb.retrieval.index.build` does it "
            f"({mdb_index.IVF_TRAIN_PER_LIST} seeded points per list, "
            f"{mdb_index.IVF_TRAIN_ITERATIONS} iterations). The 2-thread columns show what a "
            "busy second core does to a single query."
        )
        lines.append("")
    lines += ["### Recommendation", ""]
    if pick is not None:
        lines.append(
            f"- At 1,000,000: {pick.method} (median {ms(pick.t1.median)} ms, p99 "
            f"{ms(pick.t1.p99)} ms, recall@10 {pick.rec:.4f}, build {pick.build:.0f} "
            f"s, {mb(pick.size or 0)} MB): among the configurations meeting both "
            "goals, the fastest within 0.002 of the best recall."
        )
    if len(ns) >= 2:
        lines.append(
            f"- `EXACT_LIMIT`: exact Flat meets the 1 ms goal only up to about "
            f"{LATENCY_GOAL_EXACT / per:,.0f} vectors on this machine, and the ANN's 2 ms up "
            f"to about {LATENCY_GOAL_ANN / per:,.0f}; the current limit "
            f"({mdb_index.EXACT_LIMIT:,}) means ~{per * mdb_index.EXACT_LIMIT * 1e3:.1f} ms "
            "exact searches just below it."
        )
    return lines


if __name__ == "__main__":
    main()
