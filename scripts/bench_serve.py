"""Latency of ``mdb serve`` on a database of 100 000 synthetic clips (``--quick``: 10 000).

The database is built once and kept under ``/tmp`` (``--db`` to put it elsewhere): each
clip is a seeded gesture or smooth path of ``mdb.datasets`` (100-200 samples at 100 or
120 Hz, 1-2 s), compressed by DPPLA at rate 0.85 and described as ingest does, written
through ``Store.write_capture`` (ingesting files would take hours). Formats, rates and
folders vary so that the facets have several values each.

The service runs in a real uvicorn on a free loopback port (a child process); one
keep-alive ``httpx`` client sends, for each route, one warm-up request (reported apart:
it loads the index, fills caches) and then ``--requests`` requests one after another, on
clips drawn with a fixed seed:

* ``/clips.json`` (the first page, then pages after random cursors; and with a facet filter),
* ``/clips/{key}.json`` (max_samples 2000),
* ``/clips/{key}/similar.json?k=10``,
* ``/clips/{key}/segments.json?start=..&end=..&k=10`` (fewer requests: a part query is slow).

It prints a Markdown table (median and 99th percentile, ms) and the full run (not
``--quick``, not ``--no-write``) replaces its section of ``docs/benchmarks.md`` (between
``<!-- bench_serve -->`` and ``<!-- /bench_serve -->``, appended at the end the first time).

    .venv/bin/python scripts/bench_serve.py [--quick] [--requests 300] [--segment-requests 100]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import random
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import quote

import numpy as np

from harness import BENCHMARKS, stamp, write_section
from mdb.datasets import gesture, smooth_3d
from mdb.datasets.trajectories import GESTURES
from mdb.dppla import approximate
from mdb.retrieval.descriptors import keep_options, track_descriptors
from mdb.store import CaptureInfo, Store, TrackRecord

SEED = 20261212
FORMATS = ("csv", "c3d", "trc", "bvh")
RATES = (100.0, 120.0)
KINDS = (*GESTURES, "smooth")


def build(db: Path, n: int, *, seed: int = SEED) -> None:
    """Write ``n`` synthetic clips into a new database ``db`` (then build its indexes)."""
    from mdb.retrieval import index

    tmp = db.with_name(db.name + ".part")
    for p in tmp.parent.glob(tmp.name + "*"):
        p.unlink()
    rng = np.random.default_rng(seed)
    began = time.perf_counter()
    with Store(tmp) as store:
        options = keep_options(store)
        for i in range(n):
            kind = KINDS[i % len(KINDS)]
            rate = RATES[int(rng.integers(len(RATES)))]
            frames = int(rng.integers(100, 201))
            size = float(rng.uniform(0.1, 0.4))
            noise = float(rng.choice([0.0, 0.0005, 0.002]))
            if kind == "smooth":
                X = smooth_3d(frames, rate=rate, seed=i, noise=noise) * (size / 0.3)
            else:
                X = gesture(kind, n=frames, rate=rate, size=size, seed=i, noise=noise)
            X = X + np.array([0.0, 0.0, 1.0])  # a wrist about a metre up
            a = approximate(X, rate=0.85)
            fmt = FORMATS[int(rng.integers(len(FORMATS)))]
            folder = f"{kind}-{i % 7}"
            path = f"/synthetic/{folder}/clip{i:06d}.{fmt}"
            record = TrackRecord(
                suffix="",
                points=("RWRA",),
                start_frame=0,
                rate=rate,
                start_time=0.0,
                samples=X,
                filled=np.zeros(frames, bool),
                indices=a.indices,
                compression=0.85,
                tolerance=None,
                band=a.band,
                sse=a.sse,
                solver=a.solver,
                descriptors=track_descriptors(a.indices / rate, a.points, options),
            )
            info = CaptureInfo(
                path=path,
                sha256=hashlib.sha256(path.encode()).hexdigest(),
                size=0,
                format=fmt,
                rate=rate,
                frames=frames,
                points=1,
                units="m",
            )
            store.write_capture(info, f"{folder}/clip{i:06d}", [record])
            if (i + 1) % 10_000 == 0:
                print(f"  {i + 1} clips, {time.perf_counter() - began:.0f} s", flush=True)
        index.refresh(store)
    for suffix in ("", ".clip.faiss", ".clip.faiss.json", ".segment.faiss", ".segment.faiss.json"):
        src = tmp.with_name(tmp.name + suffix)
        if src.exists():
            os.replace(src, db.with_name(db.name + suffix))
    print(f"built {db} ({n} clips) in {time.perf_counter() - began:.0f} s", flush=True)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def serve(db: Path, port: int) -> subprocess.Popen[bytes]:
    """uvicorn in a child process, ready when it answers."""
    import httpx

    proc = subprocess.Popen(
        [sys.executable, "-m", "mdb", "--db", str(db), "serve", "--port", str(port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(
                f"mdb serve exited: {proc.stderr.read().decode() if proc.stderr else ''}"
            )
        try:
            httpx.get(f"http://127.0.0.1:{port}/", timeout=5)  # a redirect: loads nothing
            return proc
        except httpx.HTTPError:
            time.sleep(0.2)
    proc.kill()
    raise SystemExit("mdb serve did not answer within 60 s")


def timed(client: object, urls: list[str]) -> tuple[float, list[float]]:
    """Seconds of the first request (warm-up) and of each of the others."""
    out = []
    for url in urls:
        t0 = time.perf_counter()
        r = client.get(url)  # type: ignore[attr-defined]
        out.append(time.perf_counter() - t0)
        if r.status_code != (404 if url.endswith("x.json") else 200):
            raise SystemExit(f"{url}: {r.status_code} {r.text[:200]}")
    return out[0], out[1:]


#: The issue's goal: queries answer in a median under 20 ms.
GOAL_MS = 20.0


def goal_lines(rows: list[tuple[str, int, float, float, float]]) -> list[str]:
    out = []
    for label, _, _, median, _ in rows:
        if label.startswith(("similar", "segments")):
            verdict = "met" if median < GOAL_MS else "not met"
            out.append(f"- {label}: median {median:.1f} ms, goal {GOAL_MS:g} ms {verdict}.")
    return out


def main() -> None:
    import httpx

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--quick", action="store_true", help="10 000 clips instead of 100 000; writes nothing"
    )
    parser.add_argument("--clips", type=int, default=None, help="database size (overrides)")
    parser.add_argument("--db", type=Path, default=None, help="where the database is kept")
    parser.add_argument("--requests", type=int, default=300, help="timed requests per route")
    parser.add_argument("--segment-requests", type=int, default=None, help="(default: requests)")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args()
    n = args.clips or (10_000 if args.quick else 100_000)
    db = args.db or Path(f"/tmp/mdb-bench-serve-{n}.sqlite")
    if not db.exists():
        print(f"building {db} ...", flush=True)
        build(db, n)
    with Store(db) as store:
        names = store.names()
        clips = {c.name: c for c in store.clips()}
        segments = store.conn.execute(
            "SELECT COUNT(*) FROM descriptors WHERE kind = 'segment'"
        ).fetchone()[0]
    rng = random.Random(SEED)
    m = args.requests + 1
    picks = [rng.choice(names) for _ in range(m)]
    keys = [quote(os.fsencode(p), safe="") for p in picks]
    cursors = [quote(os.fsencode(rng.choice(names)), safe="") for _ in range(m)]
    seg_m = (args.segment_requests or args.requests) + 1
    parts = []
    for name, key in zip(picks[:seg_m], keys[:seg_m], strict=True):
        c = clips[name]
        span = min(1.0, c.duration / 2)
        start = rng.uniform(c.start_time, c.start_time + c.duration - span)
        parts.append(f"/clips/{key}/segments.json?start={start:.3f}&end={start + span:.3f}&k=10")
    routes = {
        "clip list, first page (limit 50)": ["/clips.json?limit=50"] * m,
        "clip list, after a cursor": ["/clips.json?limit=50"]
        + [f"/clips.json?limit=50&after={c}" for c in cursors[1:]],
        "clip list, format filter + cursor": ["/clips.json?limit=50&format=c3d"]
        + [f"/clips.json?limit=50&format=c3d&after={c}" for c in cursors[1:]],
        "one clip": [f"/clips/{k}.json?max_samples=2000" for k in keys],
        "unknown clip (404 with suggestions)": [f"/clips/{k}x.json" for k in keys],
        "similar clips (k 10)": [f"/clips/{k}/similar.json?k=10" for k in keys],
        "segments (k 10)": parts,
    }
    port = free_port()
    proc = serve(db, port)
    rows = []
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=120) as client:
            for label, urls in routes.items():
                first, times = timed(client, urls)
                ms = np.array(times) * 1000
                rows.append(
                    (label, len(times), first * 1000, statistics.median(ms), np.percentile(ms, 99))
                )
                print(
                    f"{label}: warm-up {first * 1000:.1f} ms, median {rows[-1][3]:.2f} ms, "
                    f"p99 {rows[-1][4]:.2f} ms",
                    flush=True,
                )
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    table = [
        "| route | requests | warm-up (ms) | median (ms) | p99 (ms) |",
        "|---|---:|---:|---:|---:|",
        *(f"| {r[0]} | {r[1]} | {r[2]:.1f} | {r[3]:.2f} | {r[4]:.2f} |" for r in rows),
    ]
    command = "scripts/bench_serve.py" + (" --quick" if args.quick else "")
    if args.segment_requests:
        command += f" --segment-requests {args.segment_requests}"
    text = "\n".join(
        [
            f"## mdb serve: route latency on {n:,} synthetic clips",
            "",
            stamp(f".venv/bin/python {command} --requests {args.requests}"),
            "One uvicorn worker on loopback, one keep-alive "
            "client, requests one after another; the warm-up is each route's first request "
            "(the first list request reads the clip catalogue, the first similar and segment "
            "requests load the faiss index files). The clips: seeded gestures and smooth "
            f"paths of 100-200 samples at 100 or 120 Hz, {segments:,} segment descriptors.",
            "",
            *table,
            "",
            *goal_lines(rows),
        ]
    )
    print("\n" + text)
    if args.no_write or args.quick or args.clips:
        return
    write_section(BENCHMARKS, "bench_serve", text)
    print(f"wrote {BENCHMARKS}")


if __name__ == "__main__":
    main()
