"""Parse-only speed of the text and skeleton readers (TRC, CSV, BVH), frames per second.

Times ``read_capture`` (file to Capture, in this process, one core) on a synthetic 40-marker
TRC and CSV (mm with 5 decimals, as OpenSim writes them; 2 % empty cells) and on a CMU BVH of
the corpus (31 joints, 62 channels) tiled to ``--frames`` frames, and the BVH forward
kinematics alone. The reference is the readers as they were before the compiled parsers
(``--baseline``, a git revision; its TRC/CSV/BVH modules are loaded from git and called
directly), timed in the same run. Medians of ``--repeats`` runs, after one warm-up run (numba's
cache is loaded then). Writes a section of ``docs/benchmarks.md``.

    .venv/bin/python scripts/bench_readers.py [--frames 50000] [--repeats 5] [--no-write]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import types
from collections.abc import Callable
from pathlib import Path

import numpy as np

from harness import BENCHMARKS, ROOT, write_section
from mdb.capture import read_capture
from mdb.capture.bvh import forward_kinematics, parse_hierarchy

BASELINE = "f5a1933"  # the readers before #19 item 2
CMU = ROOT.parent / "shared" / "data" / "captures" / "bvh11-cmu131" / "131_01.bvh"
N_MARKERS = 40


def old_module(name: str, revision: str) -> types.ModuleType:
    """``mdb/capture/<name>.py`` at ``revision``, loaded without registering its reader."""
    src = subprocess.run(
        ["git", "show", f"{revision}:mdb/capture/{name}.py"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    src = "\n".join(ln for ln in src.splitlines() if not ln.startswith("register("))
    module = types.ModuleType(f"baseline_{name}")
    sys.modules[module.__name__] = module
    exec(compile(src, f"{revision}:{name}.py", "exec"), module.__dict__)  # noqa: S102
    return module


def write_trc(path: Path, n: int, rng: np.random.Generator) -> None:
    values = rng.normal(0.0, 500.0, size=(n, 3 * N_MARKERS))
    cells = np.char.mod("%.5f", values)
    cells[rng.random(cells.shape) < 0.02] = ""
    names = "\t".join(f"M{i}\t\t" for i in range(N_MARKERS))
    axes = "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(N_MARKERS))
    head = (
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}\n"
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
        f"100\t100\t{n}\t{N_MARKERS}\tmm\n"
        f"Frame#\tTime\t{names}\n\t\t{axes}\n\n"
    )
    rows = [f"{i + 1}\t{i / 100:.5f}\t" + "\t".join(r) for i, r in enumerate(cells.tolist())]
    path.write_text(head + "\n".join(rows) + "\n")


def write_csv(path: Path, n: int, rng: np.random.Generator) -> None:
    values = rng.normal(0.0, 500.0, size=(n, 3 * N_MARKERS))
    cells = np.char.mod("%.5f", values)
    cells[rng.random(cells.shape) < 0.02] = ""
    head = "time," + ",".join(f"M{i}_{a}" for i in range(N_MARKERS) for a in "xyz")
    rows = [f"{i / 100:.5f}," + ",".join(r) for i, r in enumerate(cells.tolist())]
    path.write_text(head + "\n" + "\n".join(rows) + "\n")


def write_bvh(path: Path, n: int) -> None:
    text = CMU.read_text()
    at = text.index("MOTION")
    rows = [ln for ln in text[at:].splitlines()[3:] if ln.strip()]
    tiled = [rows[i % len(rows)] for i in range(n)]
    path.write_text(
        text[:at] + f"MOTION\nFrames: {n}\nFrame Time: 0.0083333\n" + "\n".join(tiled) + "\n"
    )


def median_seconds(run: Callable[[], object], repeats: int) -> float:
    """Median CPU seconds of ``run()`` in this process (the machine is shared: CPU time is
    what one core spends, wall time would count the other processes' turns)."""
    run()  # warm-up: numba cache, page cache
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        run()
        times.append(time.process_time() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=50_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--baseline", default=BASELINE)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    n = args.frames
    load = os.getloadavg()
    rows: list[tuple[str, float, float]] = []
    with tempfile.TemporaryDirectory() as tmp:
        trc, csv, bvh = Path(tmp) / "m40.trc", Path(tmp) / "m40.csv", Path(tmp) / "cmu.bvh"
        write_trc(trc, n, rng)
        write_csv(csv, n, rng)
        write_bvh(bvh, n)
        old = {name: old_module(name, args.baseline) for name in ("trc", "csv", "bvh")}
        for name, path in (("trc", trc), ("csv", csv), ("bvh", bvh)):
            reader = getattr(old[name], f"read_{name}")
            new_s = median_seconds(lambda p=path: read_capture(p), args.repeats)  # type: ignore[misc]
            old_s = median_seconds(lambda r=reader, p=path: r(p, display=str(p)), args.repeats)  # type: ignore[misc]
            rows.append((f"{name.upper()} read_capture", new_s, old_s))
        lines = bvh.read_text().splitlines()
        motion_at = lines.index("MOTION")
        joints = parse_hierarchy(" ".join(lines[1:motion_at]).split(), "cmu.bvh")
        motion = np.loadtxt(lines[motion_at + 3 :])
        old_joints = old["bvh"].parse_hierarchy(" ".join(lines[1:motion_at]).split(), "cmu.bvh")
        new_s = median_seconds(lambda: forward_kinematics(joints, motion), args.repeats)
        old_s = median_seconds(
            lambda: old["bvh"].forward_kinematics(old_joints, motion), args.repeats
        )
        rows.append(("BVH forward kinematics only", new_s, old_s))
        same = np.allclose(
            forward_kinematics(joints, motion),
            old["bvh"].forward_kinematics(old_joints, motion),
            atol=1e-9,
        )

    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    out = [
        "## Reader parse speed (`scripts/bench_readers.py`)",
        "",
        f"{now}; {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, load average {load[0]:.2f} at the start; "
        f"`python scripts/bench_readers.py --frames {n} --repeats {args.repeats}`. "
        f"One process, one core, CPU time (`time.process_time`); {n} frames per file; "
        f"medians of {args.repeats} runs after a warm-up. TRC and CSV: 40 markers, mm with 5 "
        "decimals, 2 % empty cells. BVH: CMU 131_01 (31 joints, 62 channels) tiled. "
        f"Reference: the readers at `{args.baseline}` "
        "(per-cell `float()` for TRC/CSV, `np.array` of split tokens and numpy FK for BVH), "
        f"in the same run. FK of both paths agree within 1e-9 file units: {same}.",
        "",
        "| what | mdb frames/s | reference frames/s | ratio |",
        "|---|---:|---:|---:|",
    ]
    for what, new_s, old_s in rows:
        out.append(f"| {what} | {n / new_s:,.0f} | {n / old_s:,.0f} | {old_s / new_s:.1f}x |")
    out += [
        "",
        "Goals (#19 item 2): TRC/CSV >= 200 k frames/s per core on 40-marker files; BVH forward "
        "kinematics >= 100 k frames/s per core on CMU-size skeletons.",
    ]
    text = "\n".join(out)
    print(text)
    if not args.no_write:
        write_section(BENCHMARKS, "bench_readers", text)


if __name__ == "__main__":
    main()
