"""Ingest throughput: the local process pool against a Dask LocalCluster, and batch overhead.

Builds a folder of the sample captures (``examples/captures``) and seeded synthetic CSV
captures from ``mdb.datasets``, then ingests it into fresh databases (median of
``--repeats`` runs) with: one process, the process pool of ``--workers`` processes, and a
LocalCluster of as many single-threaded worker processes (started once; its start-up is
timed apart), files read in place and shipped. Then times the round trip of an empty batch
task, and of a batch of one small file, on the cluster. Replaces the measured section of
``docs/scale.md``.

    .venv/bin/python scripts/bench_scale.py [--repeats 3] [--workers 2] [--csv 40] [--no-write]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from harness import ROOT, stamp, write_section
from mdb.datasets import gesture, smooth_3d
from mdb.ingest import IngestOptions, Runner, file_hash, ingest, walk
from mdb.ingest.distributed import DaskRunner, connect, process_batch
from mdb.retrieval.descriptors import stored_options
from mdb.store import Store


def build_folder(folder: Path, n_csv: int) -> None:
    """The sample captures and ``n_csv`` synthetic CSV captures of one point, 100 Hz."""
    shutil.copytree(
        ROOT / "examples" / "captures",
        folder / "real",
        ignore=shutil.ignore_patterns("*.txt", "*.md"),
    )
    (folder / "synthetic").mkdir()
    kinds = ["circle", "figure8", "zigzag", "reach", "spiral"]
    for i in range(n_csv):
        if i % 2:
            X = smooth_3d(4000, seed=i, noise=2e-4)
        else:
            X = gesture(kinds[i % 5], n=1000, seed=i, noise=5e-4)
        t = np.arange(len(X)) / 100.0
        np.savetxt(
            folder / "synthetic" / f"take_{i:02d}.csv",
            np.column_stack([t, X * 1000.0]),
            delimiter=",",
            header="time,W_x,W_y,W_z",
            comments="",
            fmt="%.6f",
        )


def timed_ingest(
    folder: Path, options: IngestOptions, runner: Runner | None, repeats: int
) -> tuple[float, int, int]:
    """Median seconds of ``repeats`` ingests into fresh databases; frames, failures."""
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp, Store(Path(tmp) / "db.sqlite") as store:
            t0 = time.perf_counter()
            summary = ingest(store, [folder], options, runner=runner)
            times.append(time.perf_counter() - t0)
    return statistics.median(times), summary.frames, len(summary.failed)


def round_trip(call: Callable[[], object], n: int) -> float:
    """Median seconds of ``n`` calls, after one warm-up call."""
    call()
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        call()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--csv", type=int, default=40)
    parser.add_argument("--batch", type=int, default=20)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()

    rows: list[tuple[str, float, int, int]] = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "captures"
        build_folder(folder, args.csv)
        n_files = len(walk([folder]))
        for label, opts in [
            ("1 process (serial, in this warm process)", IngestOptions(workers=1)),
            (
                f"process pool, {args.workers} workers (started by each ingest)",
                IngestOptions(workers=args.workers),
            ),
        ]:
            rows.append((label, *timed_ingest(folder, opts, None, args.repeats)))
        cold, starts = [], []
        for _ in range(args.repeats):  # as `mdb ingest --scheduler local` does
            t0 = time.perf_counter()
            with connect("local", workers=args.workers) as client:
                starts.append(time.perf_counter() - t0)
                _, frames, failed = timed_ingest(
                    folder, IngestOptions(), DaskRunner(client, batch=args.batch), 1
                )
            cold.append(time.perf_counter() - t0)
        start = statistics.median(starts)
        rows.append(
            (
                f"LocalCluster, {args.workers} workers, batch {args.batch} (started, and "
                "closed, by each ingest)",
                statistics.median(cold),
                frames,
                failed,
            )
        )
        with connect("local", workers=args.workers) as client:
            warm = DaskRunner(client, batch=args.batch)
            timed_ingest(folder, IngestOptions(), warm, 1)  # imports and JIT in the workers
            for ship in (False, True):
                label = f"LocalCluster, {args.workers} workers, batch {args.batch}"
                label += ", --ship" if ship else ""
                label += " (running, warm)"
                runner = DaskRunner(client, batch=args.batch, ship=ship)
                rows.append((label, *timed_ingest(folder, IngestOptions(), runner, args.repeats)))
            store = Store(":memory:")
            describe = stored_options(store)
            small = folder / "real" / "131_01.bvh"
            sha, size = file_hash(small)
            empty = round_trip(
                lambda: client.submit(
                    process_batch, [], IngestOptions(), describe, pure=False
                ).result(),
                50,
            )
            one = round_trip(
                lambda: client.submit(
                    process_batch, [(str(small), sha, size)], IngestOptions(), describe, pure=False
                ).result(),
                10,
            )
            store.close()
            from mdb.ingest import safe_process

            in_process = round_trip(
                lambda: safe_process(str(small), sha, size, IngestOptions(), describe), 10
            )

    import dask

    command = (
        f".venv/bin/python scripts/bench_scale.py --repeats {args.repeats} --workers "
        f"{args.workers} --csv {args.csv} --batch {args.batch}"
    )
    lines = [
        f"{stamp(command)} dask {dask.__version__}. "
        f"{n_files} files: `examples/captures` and {args.csv} synthetic CSVs from "
        f"`mdb.datasets`; median of {args.repeats} ingests into a fresh database, rate 0.85. "
        "The process pool is started by each ingest, as `mdb ingest` does; a LocalCluster "
        f"takes {start:.1f} s to start (median), included in the third row; the last two "
        "rows use a cluster that is already running and has done one ingest (imports and "
        "JIT done), as a long-lived cluster behind `--scheduler tcp://...` would be.",
        "",
        "| runner | seconds | frames | frames/s | failed |",
        "|---|---:|---:|---:|---:|",
    ]
    for label, seconds, frames, failed in rows:
        lines.append(f"| {label} | {seconds:.2f} | {frames} | {frames / seconds:,.0f} | {failed} |")
    lines += [
        "",
        f"Round trip of one batch task on the LocalCluster (median): empty batch "
        f"{empty * 1000:.1f} ms; a batch of one BVH file (`131_01.bvh`, 994 frames) "
        f"{one * 1000:.0f} ms, against {in_process * 1000:.0f} ms to process that file in "
        f"this process; so a batch of {args.batch} files pays about "
        f"{empty * 1000 / args.batch:.1f} ms of task overhead per file.",
    ]
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        write_section(ROOT / "docs" / "scale.md", "bench_scale", text)


if __name__ == "__main__":
    main()
