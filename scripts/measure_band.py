"""What the paper's band costs in accuracy on the real corpus, and what a wider band buys.

For every right-wrist track of the corpus at rates 0.65, 0.75 and 0.85, solves DPPLA exactly
with the paper's band (2n/K), with that band times 2, 4 and 8, and without a band (band =
n - 1; clips of at most 6 000 frames, to keep the n^2 cost table in memory), and reports the
SSE relative to the paper's band and the solve times. Writes the "What the band costs"
section of docs/dppla.md.

    .venv/bin/python scripts/measure_band.py [--corpus PATH] [--no-write]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

from harness import ROOT, stamp, write_section
from mdb.capture import extract_tracks, read_capture_isolated
from mdb.dppla import approximate, paper_band
from mdb.errors import MdbError
from mdb.ingest import walk

FACTORS = (1, 2, 4, 8, None)  # None: no band
MAX_UNBANDED = 6000


def tracks(corpus: Path) -> list[tuple[str, np.ndarray]]:
    out = []
    for path in walk([corpus]):
        try:
            capture = read_capture_isolated(path)
            for tr in extract_tracks(capture):
                if tr.n_frames >= 50:
                    out.append((f"{path.relative_to(corpus)}{tr.suffix}", tr.samples))
        except MdbError:
            continue
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = ROOT.parent / "shared" / "data" / "captures"
    parser.add_argument("--corpus", type=Path, default=Path(os.environ.get("MDB_CORPUS", default)))
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    approximate(np.random.default_rng(0).normal(size=(100, 3)), rate=0.85)  # compile

    data = tracks(args.corpus)
    rows = []
    for rate in (0.65, 0.75, 0.85):
        ratios: dict[object, list[float]] = {f: [] for f in FACTORS}
        times: dict[object, list[float]] = {f: [] for f in FACTORS}
        for _, X in data:
            n = len(X)
            K = max(2, round((1 - rate) * n))
            base = None
            for f in FACTORS:
                if f is None and n > MAX_UNBANDED:
                    continue
                band = n - 1 if f is None else min(n - 1, f * paper_band(n, K))
                t0 = time.perf_counter()
                a = approximate(X, n_targets=K, band=band)
                times[f].append((time.perf_counter() - t0) / n * 1e6)
                base = a.sse if f == 1 else base
                if base and base > 0:
                    ratios[f].append(a.sse / base)
        rows.append((rate, ratios, times))

    head = " | ".join("no band" if f is None else f"x{f}" for f in FACTORS)
    lines = [
        f"{stamp('.venv/bin/python scripts/measure_band.py')} {len(data)} right-"
        "wrist tracks of the real corpus (every readable capture with a wrist, at least 50 "
        "frames), solved exactly with the paper's band (x1), wider bands, and no band "
        f"(clips of at most {MAX_UNBANDED} frames). SSE relative to the paper's band: median, "
        "and in brackets the 10th percentile and the minimum (the clips that gain most).",
        "",
        f"| rate | {head} |",
        "|---|" + "---:|" * len(FACTORS),
    ]
    for rate, ratios, _ in rows:
        cells = [
            f"{statistics.median(r):.3f} ({np.percentile(r, 10):.3f}; {min(r):.3f})" if r else "-"
            for r in ratios.values()
        ]
        lines.append(f"| {rate} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Solve time, median microseconds per frame:",
        "",
        f"| rate | {head} |",
        "|---|" + "---:|" * len(FACTORS),
    ]
    for rate, _, times in rows:
        lines.append(
            f"| {rate} | "
            + " | ".join(f"{statistics.median(t):.2f}" if t else "-" for t in times.values())
            + " |"
        )
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        write_section(ROOT / "docs" / "dppla.md", "measure_band", text)


if __name__ == "__main__":
    main()
