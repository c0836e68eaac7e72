"""Load test of ``mdb serve``: 50 concurrent clients for 60 s over the main routes.

A database of the five clips of ``examples/captures/`` is ingested into a temporary folder
(``--db`` to use another; its clips must include ``gait`` and ``tennis_serve``), and
``mdb serve`` runs on a free loopback port in a child process (a real uvicorn). Every
route is fetched once first (the catalogue is read, the faiss indexes loaded, Fig. 2 and
``gait``'s video rendered: these warm-up requests are not counted). Then ``--clients``
threads, each with its own keep-alive ``http.client`` connection, go round the routes
(each thread starting at another route) until ``--seconds`` have passed or it has sent
``--max-requests``; a request gets 30 s. The script stops by itself.

Reported per route: requests, median and 99th percentile latency (ms) and errors (any
status other than the one expected, or a failed connection: there must be none), then the
total rate, the server's peak resident memory (``VmHWM`` of the server process, and its
resident memory sampled every 0.5 s, before and after the load), and the load average.
Unless ``--no-write``, the result replaces the ``bench_load`` section of ``docs/web.md``.

    .venv/bin/python scripts/bench_load.py [--clients 50] [--seconds 60] [--no-write]
"""

from __future__ import annotations

import argparse
import http.client
import json
import math
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from harness import ROOT, load_average, stamp, table, write_section

DOC = ROOT / "docs" / "web.md"

#: A drawn stroke (a figure of eight in 2 s, 60 points) for ``POST /sketch.json``.
_T = [i / 30 for i in range(60)]
SKETCH = json.dumps(
    {
        "points": [
            [200 + 100 * math.sin(math.pi * t), 150 + 60 * math.sin(2 * math.pi * t)] for t in _T
        ],
        "times": _T,
    }
).encode()
JSON = {"Content-Type": "application/json"}

#: (label, target, extra headers, expected status, body: POSTed when given).
ROUTES: list[tuple[str, str, dict[str, str], int, bytes | None]] = [
    ("list page", "/clips", {}, 200, None),
    ("list JSON", "/clips.json", {}, 200, None),
    ("list, searched", "/clips.json?q=ten&limit=2", {}, 200, None),
    ("list, faceted", "/clips.json?format=bvh", {}, 200, None),
    ("clip page", "/clips/gait", {}, 200, None),
    ("clip JSON", "/clips/gait.json", {}, 200, None),
    ("clip JSON, 21.8 s", "/clips/tennis_serve.json?max_samples=2000", {}, 200, None),
    ("similar", "/clips/gait/similar.json?k=5", {}, 200, None),
    ("segments", "/clips/tennis_serve/segments.json?start=3&end=6&k=5", {}, 200, None),
    ("Fig. 2 (cached)", "/clips/gait/fig2.png", {}, 200, None),
    ("video range (cached)", "/clips/gait/video.mp4", {"Range": "bytes=0-65535"}, 206, None),
    ("compose", "/compose.json?item=gait&item=pig_motion", {}, 200, None),
    ("static script", "/static/js/clip.js", {}, 200, None),
    ("unknown clip", "/clips/nope.json", {}, 404, None),
    ("list, sorted", "/clips.json?sort=duration&order=desc", {}, 200, None),
    ("samples download", "/clips/gait/samples.csv", {}, 200, None),
    ("compose check", "/compose/check.json?item=giat", {}, 200, None),
    ("drawn query", "/sketch.json", JSON, 200, SKETCH),
]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def build(db: Path) -> None:
    from mdb.ingest import IngestOptions, ingest
    from mdb.store import Store

    with Store(db) as store:
        summary = ingest(store, [ROOT / "examples" / "captures"], IngestOptions(workers=1))
    if summary.failed:
        raise SystemExit(f"ingest failed: {summary.failed}")


def serve(db: Path, port: int) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "mdb", "--db", str(db), "serve", "--port", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            err = proc.stderr.read().decode() if proc.stderr else ""
            raise SystemExit(f"mdb serve exited: {err}")
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1):
                return proc
        except OSError:
            time.sleep(0.2)
    proc.kill()
    raise SystemExit("mdb serve did not answer within 60 s")


def memory_kib(pid: int, field: str) -> int:
    """``VmRSS`` or ``VmHWM`` of a process, KiB (0 where unknown)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def fetch(
    conn: http.client.HTTPConnection,
    target: str,
    headers: dict[str, str],
    body: bytes | None = None,
) -> int:
    conn.request("GET" if body is None else "POST", target, body=body, headers=headers)
    response = conn.getresponse()
    response.read()
    return response.status


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--max-requests", type=int, default=20_000, help="per client")
    parser.add_argument("--db", type=Path, help="an existing database (default: the examples)")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="mdb-bench-load-") as tmp:
        db = args.db
        if db is None:
            db = Path(tmp) / "mdb.sqlite"
            build(db)
        port = free_port()
        proc = serve(db, port)
        try:
            rows, summary = run(proc.pid, port, args)
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
    command = "python scripts/bench_load.py" + (
        ""
        if (args.clients, args.seconds) == (50, 60.0)
        else f" --clients {args.clients} --seconds {args.seconds:g}"
    )
    text = "\n\n".join(
        [stamp(command), table(["route", "requests", "p50 ms", "p99 ms", "errors"], rows), summary]
    )
    print(text)
    if not args.no_write:
        write_section(DOC, "bench_load", text, title="# The web service")


def run(pid: int, port: int, args: argparse.Namespace) -> tuple[list[list[object]], str]:
    warm = http.client.HTTPConnection("127.0.0.1", port, timeout=300)
    for label, target, headers, want, body in ROUTES:
        status = fetch(warm, target, headers, body)
        if status != want:
            raise SystemExit(f"warm-up: {label} {target} gave {status}, not {want}")
    warm.close()
    rss_before = memory_kib(pid, "VmRSS")

    n_routes = len(ROUTES)
    latencies: list[list[list[float]]] = [[[] for _ in ROUTES] for _ in range(args.clients)]
    errors: list[list[int]] = [[0] * n_routes for _ in range(args.clients)]
    failures: list[str] = []
    stop_at = time.monotonic() + args.seconds
    done = threading.Event()
    rss_peak = [rss_before]

    def sample() -> None:
        while not done.wait(0.5):
            rss_peak[0] = max(rss_peak[0], memory_kib(pid, "VmRSS"))

    def client(c: int) -> None:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        for i in range(args.max_requests):
            if time.monotonic() >= stop_at:
                break
            r = (c + i) % n_routes
            _, target, headers, want, body = ROUTES[r]
            t0 = time.perf_counter()
            try:
                status = fetch(conn, target, headers, body)
            except (OSError, http.client.HTTPException) as exc:
                status = -1
                conn.close()
                conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
                if len(failures) < 5:
                    failures.append(f"{target}: {exc!r}")
            latencies[c][r].append(time.perf_counter() - t0)
            if status != want:
                errors[c][r] += 1
        conn.close()

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    began = time.monotonic()
    threads = [threading.Thread(target=client, args=(c,)) for c in range(args.clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    elapsed = time.monotonic() - began
    done.set()
    sampler.join()
    hwm = memory_kib(pid, "VmHWM")
    rss_after = memory_kib(pid, "VmRSS")

    rows: list[list[object]] = []
    total = total_errors = 0
    for r, (label, target, _, _, _) in enumerate(ROUTES):
        times = np.array([x for c in range(args.clients) for x in latencies[c][r]]) * 1e3
        n_err = sum(errors[c][r] for c in range(args.clients))
        total += len(times)
        total_errors += n_err
        p50, p99 = np.percentile(times, [50, 99]) if len(times) else (np.nan, np.nan)
        rows.append([f"{label} `{target}`", len(times), f"{p50:.1f}", f"{p99:.1f}", n_err])
    summary = (
        f"{args.clients} clients, {elapsed:.1f} s: {total} requests ({total / elapsed:.0f} per "
        f"second), **{total_errors} errors**"
        + (f" (first: {'; '.join(failures)})" if failures else "")
        + f". Server memory: {rss_before / 1024:.0f} MiB resident after the warm-up, peak "
        f"{max(hwm, rss_peak[0]) / 1024:.0f} MiB (VmHWM), {rss_after / 1024:.0f} MiB after "
        f"the load. Load average at the end: {load_average()} (the machine's cores are shared "
        f"with other jobs, and the {args.clients} client threads run on the same cores as the "
        "server)."
    )
    return rows, summary


if __name__ == "__main__":
    main()
