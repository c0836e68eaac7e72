"""Part-query latency and hit rate on the corpus database and on a much larger one.

A part query (``search_targets(..., part=True)``) is a segment-index search followed by the
localisation (``mdb.retrieval.localise``) inside the best candidate clips. This script times
both, per query, on

* the corpus database of ``scripts/eval_retrieval.py`` (``/tmp/mdb_eval/corpus.sqlite``, 38
  clips; run that script once first), and
* the same database plus ``--clips`` (default 10 000) synthetic distractor clips (seeded
  ``mdb.datasets`` paths and gesture chains, 3-10 s at 100 Hz, DPPLA rate 0.85, written with
  ``Store.write_capture``; cached in ``/tmp/mdb_bench_part/``),

with the (b) excerpts of ``eval_retrieval`` (cut, time-warped, noised, translated) as the
queries, so that the hit rate (source clip and place) is measured on both. Writes its table
between the ``bench_part_query`` markers of ``docs/benchmarks.md`` (``--no-write``: print only).

    .venv/bin/python scripts/bench_part_query.py [--clips 10000] [--excerpts 150] [--no-write]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import time
from pathlib import Path
from typing import Any

import eval_retrieval as ev
import numpy as np

from harness import BENCHMARKS, stamp, write_section
from mdb.datasets import gesture, smooth_3d
from mdb.datasets.trajectories import GESTURES
from mdb.dppla import approximate
from mdb.retrieval import index as mindex
from mdb.retrieval import query as mquery
from mdb.retrieval.descriptors import (
    describe,
    keep_options,
    stored_options,
    track_descriptors,
)
from mdb.retrieval.query import search_targets
from mdb.store import CaptureInfo, Store, TrackRecord
from mdb.targets import excerpt

DOC = BENCHMARKS
WORK = Path("/tmp/mdb_bench_part")
RATE = 100.0
SEED = 20261213


def distractor(i: int, rng: np.random.Generator) -> np.ndarray:
    """A 3-10 s synthetic wrist path: a smooth random path, or a chain of gestures."""
    n = int(rng.uniform(3.0, 10.0) * RATE)
    if i % 2 == 0:
        return smooth_3d(n, rate=RATE, seed=SEED + i, noise=float(rng.uniform(0, 0.002)))
    parts: list[np.ndarray] = []
    pos = np.zeros(3)
    while sum(len(p) for p in parts) < n:
        kind = GESTURES[int(rng.integers(len(GESTURES)))]
        g = gesture(
            kind,
            n=int(rng.uniform(1.0, 3.0) * RATE),
            size=float(rng.uniform(0.1, 0.4)),
            seed=SEED + 7 * i + len(parts),
            noise=float(rng.uniform(0, 0.002)),
        )
        g = g - g[0] + pos
        pos = g[-1]
        parts.append(g)
    return np.vstack(parts)[:n]


def build_big(clips: int) -> Path:
    """The corpus database plus ``clips`` distractors (cached)."""
    src = ev.WORK / "corpus.sqlite"
    if not src.exists():
        raise SystemExit(f"{src} is missing: run scripts/eval_retrieval.py once first")
    db = WORK / f"big-{clips}.sqlite"
    done = db.with_suffix(".done")
    if db.exists() and done.exists():
        return db
    WORK.mkdir(parents=True, exist_ok=True)
    for f in WORK.glob(db.name + "*"):
        f.unlink()
    shutil.copy(src, db)
    rng = np.random.default_rng(SEED)
    t0 = time.perf_counter()
    with Store(db) as store:
        options = keep_options(store)
        for i in range(clips):
            X = distractor(i, rng) + rng.uniform(-1.0, 1.0, 3) + [0.0, 0.0, 1.0]
            a = approximate(X, rate=0.85)
            times = a.indices / RATE
            record = TrackRecord(
                suffix="",
                points=("W",),
                start_frame=0,
                rate=RATE,
                start_time=0.0,
                samples=X,
                filled=np.zeros(len(X), dtype=bool),
                indices=a.indices,
                compression=0.85,
                tolerance=None,
                band=a.band,
                sse=a.sse,
                solver=a.solver,
                descriptors=track_descriptors(times, a.points, options),
            )
            path = f"synthetic/distractor_{i:06d}.csv"
            info = CaptureInfo(
                path=path,
                sha256=hashlib.sha256(path.encode()).hexdigest(),
                size=0,
                format="csv",
                rate=RATE,
                frames=len(X),
                points=1,
                units="m",
            )
            store.write_capture(info, f"distractor_{i:06d}", [record])
            if (i + 1) % 1000 == 0:
                ev.log(f"{i + 1} distractors written ({time.perf_counter() - t0:.0f} s)")
        mindex.refresh(store)
    done.write_text("ok\n")
    return db


def run(db: Path, excerpts: list[ev.Excerpt], copies: ev.Copies) -> dict[str, Any]:
    """Median / p99 ms of the whole part query and of its index stage; P@1 clip + place."""
    total, stage, sub, hits, hits_whole = [], [], [], 0, 0
    with Store(db) as store:
        options = stored_options(store)
        loaded = mindex.load(store, "segment")
        n_clips, n_segments = len(store.clips()), loaded.count
        search_targets(store, excerpts[0].times, excerpts[0].coords, part=True)  # compile
        for ex in excerpts:
            t0 = time.perf_counter()
            vec = describe(ex.times, ex.coords, options)
            _, ids = mindex.search(mindex.load(store, "segment"), vec, 50)
            store.descriptor_rows([int(i) for i in ids[0] if i >= 0])
            t1 = time.perf_counter()
            segments = mindex.load(store, "segment")
            mquery.sub_probes(store, segments, options, ex.times, ex.coords, [], None)
            t2 = time.perf_counter()
            res, _ = search_targets(store, ex.times, ex.coords, part=True, k=10)
            t3 = time.perf_counter()
            stage.append(t1 - t0)
            sub.append(t2 - t1)
            total.append(t3 - t2)
            hits += bool(res) and ev.span_hit(res[0], ex, copies)
        # the same queries with the sub-window search switched off (this run only): what
        # the whole part's REFINE_CANDIDATES nearest segments alone find
        saved, mquery.SUB_CLIPS = mquery.SUB_CLIPS, 0
        try:
            for ex in excerpts:
                res, _ = search_targets(store, ex.times, ex.coords, part=True, k=10)
                hits_whole += bool(res) and ev.span_hit(res[0], ex, copies)
        finally:
            mquery.SUB_CLIPS = saved
        recall = index_recall(loaded, store, excerpts)
    rest = np.array(total) - np.array(stage) - np.array(sub)
    return {
        "clips": n_clips,
        "segments": n_segments,
        "factory": loaded.factory,
        "median": 1e3 * float(np.median(total)),
        "p99": 1e3 * float(np.percentile(total, 99)),
        "index_median": 1e3 * float(np.median(stage)),
        "sub_median": 1e3 * float(np.median(sub)),
        "rest_median": 1e3 * float(np.median(rest)),
        "p1": hits / len(excerpts),
        "p1_whole": hits_whole / len(excerpts),
        **recall,
    }


def index_recall(
    loaded: mindex.LoadedIndex, store: Store, excerpts: list[ev.Excerpt]
) -> dict[str, float]:
    """Recall@40 and @10 of the segment index against an exact flat scan of the same
    vectors, for the excerpts' whole-part descriptors and their sub-window descriptors
    (the vectors ``search_targets`` and ``sub_probes`` search with)."""
    import faiss

    from mdb.retrieval.descriptors import SEGMENT_DURATIONS

    options = stored_options(store)
    ids, vectors = store.vectors("segment", options.dim)
    flat = faiss.IndexIDMap2(faiss.IndexFlatL2(vectors.shape[1]))
    flat.add_with_ids(np.ascontiguousarray(vectors, dtype=np.float32), ids)
    whole, subs = [], []
    for ex in excerpts:
        whole.append(describe(ex.times, ex.coords, options))
        t0, length = float(ex.times[0]), float(ex.times[-1] - ex.times[0])
        for d in SEGMENT_DURATIONS:  # the sub-windows of sub_probes
            if d > 0.8 * length:
                continue
            grid = np.unique(np.append(np.arange(0.0, length - d, mquery.SUB_STEP * d), length - d))
            if len(grid) > mquery.SUB_MAX:
                grid = np.linspace(0.0, length - d, mquery.SUB_MAX)
            for o in grid:
                st, sc = excerpt(ex.times, ex.coords, t0 + float(o), t0 + float(o) + d)
                subs.append(describe(st, sc, options))
    out: dict[str, float] = {}
    for name, q in (("whole", np.stack(whole)), ("sub", np.stack(subs))):
        _, truth = flat.search(np.ascontiguousarray(q, dtype=np.float32), 40)
        found = np.stack([mindex.search(loaded, v, 40)[1][0] for v in q])
        for k in (10, 40):
            out[f"recall{k}_{name}"] = float(
                np.mean(
                    [len(set(f[:k]) & set(t[:k])) / k for f, t in zip(found, truth, strict=True)]
                )
            )
    out["recall_n_sub"] = len(subs)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--clips", type=int, default=10_000, help="synthetic distractor clips")
    ap.add_argument("--excerpts", type=int, default=150, help="(b) excerpts as queries")
    ap.add_argument("--no-write", action="store_true", help="do not update docs/benchmarks.md")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    ev.log("building / checking the databases")
    big = build_big(args.clips)
    with Store(ev.WORK / "corpus.sqlite") as store:
        copies = ev.find_copies(store, [c.name for c in store.clips()])
        sources = ev.moving_sources(store, copies)
        excerpts = ev.make_excerpts(store, sources, args.excerpts, rotated=False)
    rows = []
    for label, db in (("corpus", ev.WORK / "corpus.sqlite"), (f"corpus + {args.clips}", big)):
        r = run(db, excerpts, copies)
        ev.log(f"{label}: {r}")
        rows.append((label, r))
    command = (
        f".venv/bin/python scripts/bench_part_query.py --clips {args.clips} "
        f"--excerpts {args.excerpts}"
    )
    lines = [
        "## Part-query latency (`scripts/bench_part_query.py`)",
        "",
        f"{stamp(command)} {args.excerpts} (b) excerpts (not rotated) queried one "
        "at a time, k = 10. The stages are timed separately, repeating the work the query "
        "does: *whole part*: describing it, the segment-index search and the candidates' "
        "rows; *sub-windows*: describing and searching its sub-windows (`sub_probes`); "
        "*localisation*: the rest (the candidate clips' targets from SQLite, windowed DTW, "
        "polish), as the median of the total minus the two. *Without sub-windows*: the same "
        "queries again with `mdb.retrieval.query.SUB_CLIPS` set to 0 for that pass (only the "
        "whole part's 40 nearest segments are localised). *Recall*: the share of the exact 40 (10) "
        "nearest segment vectors (a flat scan) that `mdb.retrieval.index.search` returns for "
        "k = 40, for the "
        "excerpts' whole-part descriptors and for their sub-window descriptors "
        f"({rows[-1][1]['recall_n_sub']:.0f} vectors); segment index: "
        f"`{rows[-1][1]['factory']}`.",
        "",
        "| database | clips | segment vectors | median ms | p99 ms | whole part, median ms "
        "| sub-windows, median ms | localisation, median ms | P@1 clip + place "
        "| P@1 without sub-windows | segment index recall@40 (@10), whole part "
        "| recall@40 (@10), sub-windows |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, r in rows:
        lines.append(
            f"| {label} | {r['clips']:,} | {r['segments']:,} | {r['median']:.1f} | "
            f"{r['p99']:.1f} | {r['index_median']:.1f} | {r['sub_median']:.1f} | "
            f"{r['rest_median']:.1f} | {r['p1']:.3f} | {r['p1_whole']:.3f} | "
            f"{r['recall40_whole']:.3f} ({r['recall10_whole']:.3f}) | "
            f"{r['recall40_sub']:.3f} ({r['recall10_sub']:.3f}) |".replace(",", " ")
        )
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.no_write:
        write_section(DOC, "bench_part_query", text)
        ev.log(f"wrote {DOC}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
