"""Ingest throughput on the real corpus, and where the time goes.

Runs the whole pipeline (``mdb.ingest.ingest``) on the corpus into fresh databases with 1 and
2 workers (median of ``--repeats`` runs), then times each stage on its own in this process:
parsing (the readers, C3D in its isolating child process as in ingest, and C3D once more
in-process to separate ezc3d from the isolation cost), track extraction, DPPLA, and the
SQLite writes. Writes a section of ``docs/benchmarks.md``.

    .venv/bin/python scripts/bench_ingest.py [--corpus PATH] [--repeats 3] [--no-write]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mdb.capture import extract_tracks, read_capture, read_capture_isolated  # noqa: E402
from mdb.dppla import approximate  # noqa: E402
from mdb.errors import MdbError  # noqa: E402
from mdb.ingest import IngestOptions, file_hash, ingest, safe_process, walk  # noqa: E402
from mdb.store import Store  # noqa: E402

START, END = "<!-- bench_ingest:start -->", "<!-- bench_ingest:end -->"


def pipeline(corpus: Path, workers: int, repeats: int) -> tuple[float, int, int, int]:
    """Median wall seconds of a full ingest, and frames, ingested and failed counts."""
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp, Store(Path(tmp) / "db.sqlite") as store:
            t0 = time.perf_counter()
            summary = ingest(store, [corpus], IngestOptions(workers=workers))
            times.append(time.perf_counter() - t0)
    return statistics.median(times), summary.frames, len(summary.ingested), len(summary.failed)


def stages(corpus: Path) -> dict[str, float]:
    """Seconds per stage, summed over the corpus, in this process."""
    totals = dict.fromkeys(
        ["hash", "parse (isolated)", "parse (ezc3d in-process)", "tracks", "dppla", "sqlite"],
        0.0,
    )
    totals["bytes"] = 0.0
    with Store(":memory:") as store:
        for path in walk([corpus]):
            t0 = time.perf_counter()
            sha, size = file_hash(path)
            totals["hash"] += time.perf_counter() - t0
            is_c3d = path.suffix.lower() == ".c3d"
            t0 = time.perf_counter()
            try:
                capture = (read_capture_isolated if is_c3d else read_capture)(path)
            except MdbError:
                continue
            totals["parse (isolated)"] += time.perf_counter() - t0
            totals["bytes"] += size
            if is_c3d:
                t0 = time.perf_counter()
                read_capture(path)
                totals["parse (ezc3d in-process)"] += time.perf_counter() - t0
            t0 = time.perf_counter()
            try:
                tracks = extract_tracks(capture)
            except MdbError:
                continue
            totals["tracks"] += time.perf_counter() - t0
            t0 = time.perf_counter()
            for tr in tracks:
                approximate(tr.samples, rate=0.85)
            totals["dppla"] += time.perf_counter() - t0
            result = safe_process(str(path), sha, size, IngestOptions())
            if isinstance(result, str):
                continue
            t0 = time.perf_counter()
            store.write_capture(result[0], str(path), result[1])
            totals["sqlite"] += time.perf_counter() - t0
    return totals


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = ROOT.parent / "shared" / "data" / "captures"
    parser.add_argument("--corpus", type=Path, default=Path(os.environ.get("MDB_CORPUS", default)))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()

    approximate(np.random.default_rng(0).normal(size=(100, 3)), rate=0.85)  # compile
    rows = []
    for workers in (1, 2):
        seconds, frames, ok, failed = pipeline(args.corpus, workers, args.repeats)
        rows.append((workers, seconds, frames, ok, failed))
    st = stages(args.corpus)
    mb = st.pop("bytes") / 1e6

    cpu = next(
        (
            ln.split(":", 1)[1].strip()
            for ln in Path("/proc/cpuinfo").read_text().splitlines()
            if ln.startswith("model name")
        ),
        platform.processor(),
    )
    lines = [
        START,
        "## Ingest (`scripts/bench_ingest.py`)",
        "",
        f"{datetime.date.today()}, {cpu}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}; command `.venv/bin/python scripts/bench_ingest.py`; "
        f"corpus `{args.corpus.name}/` ({len(walk([args.corpus]))} capture files). "
        f"Median of {args.repeats} runs into a fresh database, rate 0.85, right wrist.",
        "",
        "| workers | seconds | frames | frames/s | ingested | failed |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for workers, seconds, frames, ok, failed in rows:
        lines.append(
            f"| {workers} | {seconds:.2f} | {frames} | {frames / seconds:,.0f} | {ok} | {failed} |"
        )
    lines += [
        "",
        f"Where the time goes (one process, summed over the {mb:.1f} MB that parsed):",
        "",
        "| stage | seconds | share |",
        "|---|---:|---:|",
    ]
    total = sum(v for k, v in st.items() if k != "parse (ezc3d in-process)")
    for k, v in st.items():
        share = "" if k == "parse (ezc3d in-process)" else f"{100 * v / total:.0f} %"
        lines.append(f"| {k} | {v:.2f} | {share} |")
    lines.append("")
    lines.append(
        f"ezc3d alone parses {mb / max(st['parse (ezc3d in-process)'], 1e-9):.1f} MB/s "
        "of the C3D files here (all formats together, with isolation: "
        f"{mb / max(st['parse (isolated)'], 1e-9):.1f} MB/s)."
    )
    lines.append(END)
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        doc = ROOT / "docs" / "benchmarks.md"
        old = doc.read_text() if doc.exists() else "# Benchmarks\n"
        if START in old:
            old = old[: old.index(START)] + text + old[old.index(END) + len(END) :]
        else:
            old = old.rstrip() + "\n\n" + text + "\n"
        doc.write_text(old)


if __name__ == "__main__":
    main()
