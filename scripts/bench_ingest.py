"""Ingest throughput on real C3D files against ezc3d alone, where the time goes, and the
whole corpus.

The C3D set: the corpus' 11 wrist-bearing C3D files of issue 19 (:data:`WRIST_C3D`),
``--copies`` copies each (every copy made unique by a
512-byte block appended after its data, which readers ignore, so that ingest does not skip
it as a duplicate). In one run it measures:

- ezc3d alone parsing the set in this process (``ezc3d.c3d(path)``, the peer), and mdb's
  C3D reader alone (``read_capture``: the numpy reader, ezc3d for files it hands over);
- ``mdb ingest --workers 1`` and ``--workers 2`` on the set into a fresh database, as a
  command (start-up included), median of ``--repeats``, and on a set ``BIG_FACTOR`` times
  larger (the steady rate the projections use: one run with 1 worker, the median of
  ``--repeats`` with 2);
- each stage of that ingest in this process (hash, parse, tracks, DPPLA, descriptors, SQLite);
- the cost of isolation: ``read_capture_isolated`` on a file that goes to the reader child
  against ``read_capture`` in-process;
- a worker's start-up: a forked worker of a warm parent (what ingest does) and a spawned one;
- ``mdb ingest one.c3d`` (one file, wall time of the command);
- the corpus' wrist-bearing BVH and TRC files (:data:`WRIST_TEXT`), copied to about 100 000
  frames each, through ``mdb ingest --workers 2`` (medians of ``--repeats`` runs);
- the whole corpus (all formats) with 1 and 2 workers, and frames/s per format for parsing.

Writes a section of ``docs/benchmarks.md``.

    .venv/bin/python scripts/bench_ingest.py [--corpus PATH] [--copies 20] [--repeats 3]
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from harness import BENCHMARKS, ROOT, cpu_model, load_average, write_section
from mdb.capture import extract_tracks, read_capture, read_capture_isolated
from mdb.capture.c3d_points import Unsupported, read_points
from mdb.dppla import approximate
from mdb.errors import MdbError
from mdb.ingest import IngestOptions, file_hash, process_file, walk
from mdb.ingest.workers import load_compiled
from mdb.retrieval.descriptors import keep_options, track_descriptors
from mdb.store import Store

#: a file the numpy reader hands to ezc3d, so that it goes through the reader child
CHILD_FILE = "BTKData/C3DSamples/c3d.org/sample28/type1.C3D"
CMU_FRAMES, AMASS_FRAMES = 4_500_000, 17_000_000


def mdb_command(*args: str) -> list[str]:
    return [sys.executable, "-c", "from mdb.cli import run; run()", *args]


def run_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    return env


#: The issue's set: the 11 wrist-bearing C3D files (Plug-in Gait, FunctionalWalk, Gait, the
#: three tennis serves). FunctionalWalk's wrist markers are gaps in every frame, so ingest
#: parses it and reports it failed; the others are stored.
WRIST_C3D = [
    "BTKData/C3DSamples/PiG/PiG_Calibration-FlatFoot-Full.c3d",
    "BTKData/C3DSamples/PiG/PiG_Calibration-FlatFoot-Hole.c3d",
    "BTKData/C3DSamples/PiG/PiG_Calibration2-NoOption.c3d",
    "BTKData/C3DSamples/PiG/PiG_Motion-FlatFoot-Full.c3d",
    "BTKData/C3DSamples/PiG/PiG_Motion-FlatFoot-Hole.c3d",
    "BTKData/C3DSamples/PiG/PiG_Motion-FlatFoot-One.c3d",
    "BTKData/C3DSamples/others/FunctionalWalk.c3d",
    "BTKData/C3DSamples/others/Gait.c3d",
    "kineticstoolkit/kinematics_tennis_serve.c3d",
    "kineticstoolkit/kinematics_tennis_serve_2players.c3d",
    "kineticstoolkit/kinematics_tennis_serve_nan.c3d",
]


#: Wrist-bearing BVH and TRC files of the corpus, for the per-format end-to-end rates.
WRIST_TEXT = {
    "bvh": [
        "bvh11-cmu131/131_01.bvh",
        "bvh11-cmu131/131_02.bvh",
        "bvh11-cmu131/131_03.bvh",
        "PyMO/AV_8Walk_Meredith_HVHA_Rep1.bvh",
        "bvh-python/test_freebvh.bvh",
        "bvh-python/test_mocapbank.bvh",
    ],
    "trc": [
        "BTKData/TRCSamples/Anto.trc",
        "BTKData/TRCSamples/SprintCalib.trc",
        "BTKData/TRCSamples/SprintMotion.trc",
        "BTKData/TRCSamples/MOTEK/T.trc",
        "BTKData/TRCSamples/Gait.trc",
        "BTKData/TRCSamples/UpperLimbStatic.trc",
        "BTKData/TRCSamples/MOTEK/ballet_reduced.trc",
    ],
}
#: Copies of each text file in its set (about 100 000 frames each).
TEXT_COPIES = {"bvh": 20, "trc": 50}


def wrist_files(corpus: Path) -> list[Path]:
    """The files of :data:`WRIST_C3D` in ``corpus``."""
    return [corpus / rel for rel in WRIST_C3D]


#: The steady-state set is this many times the main one.
BIG_FACTOR = 5


def make_set(files: list[Path], copies: int, folder: Path, *, text: bool = False) -> list[Path]:
    """``copies`` copies of each file, each made unique: 512 bytes after a C3D's data, or
    (``text``) ``i + 1`` more newlines at the end of a text file, which its reader ignores."""
    out = []
    for i in range(copies):
        for f in files:
            target = folder / f"copy{i:02d}" / f.name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(f, target)
            with target.open("ab") as fh:
                fh.write(b"\n" * (i + 1) if text else i.to_bytes(4, "little") * 128)
            out.append(target)
    return out


def _span(frames: int, times: list[float]) -> str:
    """The frames/s of the slowest and the fastest of ``times``."""
    return f"{frames / max(times):,.0f}-{frames / min(times):,.0f} frames/s"


def median_time(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Median wall seconds and median CPU seconds (this process) of ``fn()``."""
    times, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(times), statistics.median(cpu)


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def ezc3d_alone(files: list[Path]) -> None:
    import ezc3d

    for f in files:
        ezc3d.c3d(str(f))


def mdb_reader_alone(files: list[Path]) -> None:
    for f in files:
        read_capture(f)


def _numpy_reads(path: Path) -> bool:
    try:
        read_points(path, size=path.stat().st_size)
    except Unsupported:
        return False
    return True


def cli_ingest(
    paths: list[Path], workers: int, repeats: int
) -> tuple[float, float, str, list[float]]:
    """Median wall seconds and CPU seconds (the command and its workers) of ``mdb ingest
    --workers N`` into a fresh database, its summary line, and every run's wall seconds."""
    times, cpu, line = [], [], ""
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            cmd = mdb_command(
                "--db", str(Path(tmp) / "db.sqlite"), "ingest", "--workers", str(workers)
            )
            t0, c0 = time.perf_counter(), _children_cpu()
            proc = subprocess.run(
                [*cmd, *map(str, paths)], env=run_env(), capture_output=True, text=True
            )
            times.append(time.perf_counter() - t0)
            cpu.append(_children_cpu() - c0)
            if proc.returncode not in (0, 1):
                raise SystemExit(proc.stderr)
            line = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    return statistics.median(times), statistics.median(cpu), line, times


def stages(files: list[Path]) -> tuple[dict[str, float], dict[str, tuple[int, float]]]:
    """Seconds per stage summed over ``files`` in this process, and frames/seconds of
    parsing per format."""
    names = ["hash", "parse", "tracks", "dppla", "descriptors", "sqlite"]
    totals = dict.fromkeys(names, 0.0)
    per_format: dict[str, tuple[int, float]] = {}
    options = IngestOptions()
    with Store(":memory:") as store:
        describe = keep_options(store)
        for i, path in enumerate(files):
            t0 = time.perf_counter()
            sha, size = file_hash(path)
            totals["hash"] += time.perf_counter() - t0
            is_c3d = path.suffix.lower() == ".c3d"
            t0 = time.perf_counter()
            try:
                capture = (read_capture_isolated if is_c3d else read_capture)(path)
            except MdbError:
                continue
            dt = time.perf_counter() - t0
            totals["parse"] += dt
            n, secs = per_format.get(capture.format, (0, 0.0))
            per_format[capture.format] = (n + capture.n_frames, secs + dt)
            t0 = time.perf_counter()
            try:
                tracks = extract_tracks(capture)
            except MdbError:
                continue
            totals["tracks"] += time.perf_counter() - t0
            for tr in tracks:
                t0 = time.perf_counter()
                a = approximate(tr.samples, rate=options.rate)
                totals["dppla"] += time.perf_counter() - t0
                t0 = time.perf_counter()
                track_descriptors(float(tr.times[0]) + a.indices / tr.rate, a.points, describe)
                totals["descriptors"] += time.perf_counter() - t0
            info, records = process_file(str(path), sha, size, options, describe)
            t0 = time.perf_counter()
            store.write_capture(info, f"clip{i}", records)
            totals["sqlite"] += time.perf_counter() - t0
    return totals, per_format


def isolation_cost(corpus: Path, n: int = 40) -> list[tuple[str, float, float, float, float]]:
    """Per file: median and minimum ms through the reader child and in-process, for a
    request that fails at once (the mechanism alone) and for two files the child reads."""
    out = []
    for rel in ("missing.trc", CHILD_FILE, "BTKData/TRCSamples/Knee.trc"):
        path = corpus / rel
        inner: list[float] = []
        outer: list[float] = []
        for i in range(n + 1):
            for read, times in ((read_capture, inner), (read_capture_isolated, outer)):
                t0 = time.perf_counter()
                with contextlib.suppress(MdbError):
                    read(path)
                if i:  # the first round forks the child
                    times.append(time.perf_counter() - t0)
        out.append(
            (
                rel,
                1e3 * statistics.median(outer),
                1e3 * statistics.median(inner),
                1e3 * min(outer),
                1e3 * min(inner),
            )
        )
    return out


def _ready() -> int:
    return os.getpid()


def _first_file(path: str) -> int:
    sha, size = file_hash(Path(path))
    info, _ = process_file(path, sha, size, IngestOptions())
    return info.frames


def worker_start(sample: Path) -> tuple[float, float, float, float]:
    """Seconds until a forked worker (of this warm process) and a spawned one answer a
    no-op, and until each has processed its first file."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    out = []
    for method in ("fork", "spawn"):
        ctx = multiprocessing.get_context(method)
        t0 = time.perf_counter()
        # as ingest's pool: a spawned worker loads the compiled kernels first
        init = load_compiled if method == "spawn" else None
        with ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=init) as pool:
            pool.submit(_ready).result()
            ready = time.perf_counter() - t0
            pool.submit(_first_file, str(sample)).result()
            first = time.perf_counter() - t0
        out += [ready, first]
    return out[0], out[1], out[2], out[3]


def one_file(sample: Path, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            cmd = mdb_command("--db", str(Path(tmp) / "db.sqlite"), "ingest", str(sample))
            t0 = time.perf_counter()
            subprocess.run(cmd, env=run_env(), capture_output=True, check=True)
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def warm(files: list[Path]) -> None:
    """Load numba's kernels and the readers once in this process, as an ingest of several
    files does (``load_compiled``: else small files would take the numpy paths)."""
    load_compiled()
    process_file(str(files[0]), "0" * 64, 1, IngestOptions())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = ROOT.parent / "shared" / "data" / "captures"
    parser.add_argument("--corpus", type=Path, default=Path(os.environ.get("MDB_CORPUS", default)))
    parser.add_argument("--copies", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    load_start = load_average()
    started = datetime.datetime.now(datetime.UTC)

    originals = wrist_files(args.corpus)
    warm(originals)
    with tempfile.TemporaryDirectory(prefix="mdb-bench-") as tmp:
        files = make_set(originals, args.copies, Path(tmp))
        frames = 0
        for f in files:
            frames += read_capture(f).n_frames
        t_ezc3d, c_ezc3d = median_time(lambda: ezc3d_alone(files), args.repeats)
        t_numpy, c_numpy = median_time(lambda: mdb_reader_alone(files), args.repeats)
        runs = {w: cli_ingest([Path(tmp)], w, args.repeats) for w in (1, 2)}
        st, _ = stages(files)
    with tempfile.TemporaryDirectory(prefix="mdb-bench-big-") as tmp:
        big = make_set(originals, BIG_FACTOR * args.copies, Path(tmp))
        big_frames = frames * BIG_FACTOR
        # the rate the goal is judged at: a median, the shared host's noise being large
        big_runs = {w: cli_ingest([Path(tmp)], w, 1 if w == 1 else args.repeats) for w in (1, 2)}
    text_runs: dict[tuple[str, int], tuple[int, int, float, str, list[float]]] = {}
    for fmt, rels in WRIST_TEXT.items():
        text_files = [args.corpus / r for r in rels]
        for factor in (1, BIG_FACTOR):  # as the C3D set, and its steady-state size
            with tempfile.TemporaryDirectory(prefix=f"mdb-bench-{fmt}-") as tmp:
                copies = TEXT_COPIES[fmt] * factor
                made = make_set(text_files, copies, Path(tmp), text=True)
                n = sum(read_capture(f).n_frames for f in text_files) * copies
                seconds, _, line, times = cli_ingest([Path(tmp)], 2, args.repeats)
                text_runs[fmt, factor] = (len(made), n, seconds, line, times)
    corpus_runs = {w: cli_ingest([args.corpus], w, args.repeats) for w in (1, 2)}
    _, per_format = stages(walk([args.corpus]))
    isolation = isolation_cost(args.corpus)
    fork_ready, fork_first, spawn_ready, spawn_first = worker_start(originals[0])
    one = one_file(originals[0], args.repeats)
    load_end = load_average()

    cpu = cpu_model()
    n_files = len(files)
    handed = sum(1 for f in originals if not _numpy_reads(f))
    t2 = runs[2][0]
    fps2 = frames / t2
    fps_big = big_frames / big_runs[2][0]
    lines = [
        "## Ingest (`scripts/bench_ingest.py`)",
        "",
        f"{started:%Y-%m-%d %H:%M} UTC, {cpu}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, load average {load_start} at the start and {load_end} "
        f"at the end (other agents share the cores); command `.venv/bin/python "
        f"scripts/bench_ingest.py --copies {args.copies} --repeats {args.repeats}`. "
        f"Medians of {args.repeats} runs.",
        "",
        f"**The C3D set**: the {len(originals)} wrist-bearing corpus C3D files "
        f"({', '.join(p.name for p in originals)}; FunctionalWalk's wrist is a gap in every "
        f"frame: parsed, then reported failed), {args.copies} copies "
        f"each (each copy made unique by a trailing 512-byte block): {n_files} files, "
        f"{frames:,} frames.",
        "",
        "| what | seconds | frames/s | vs ezc3d alone | CPU seconds | CPU vs ezc3d |",
        "|---|---:|---:|---:|---:|---:|",
        f"| ezc3d alone, one process (`ezc3d.c3d(path)` per file) | {t_ezc3d:.2f} | "
        f"{frames / t_ezc3d:,.0f} | 1.00x | {c_ezc3d:.2f} | 1.00x |",
        f"| mdb's C3D reader alone, one process (`read_capture`: numpy; ezc3d for the "
        f"{handed} file(s) it hands over) | {t_numpy:.2f} | "
        f"{frames / t_numpy:,.0f} | {t_numpy / t_ezc3d:.2f}x | {c_numpy:.2f} | "
        f"{c_numpy / c_ezc3d:.2f}x |",
    ]
    for w in (1, 2):
        seconds, cpu_s, line, _ = runs[w]
        lines.append(
            f"| `mdb ingest --workers {w}` (whole command, fresh database) | {seconds:.2f} | "
            f"{frames / seconds:,.0f} | {seconds / t_ezc3d:.2f}x | {cpu_s:.2f} | "
            f"{cpu_s / c_ezc3d:.2f}x |"
        )
    lines += [
        "",
        f"The 2-worker ingest takes **{t2 / t_ezc3d:.2f}x** the time ezc3d alone needs to "
        f"parse the same files (goal <= 0.5x) at **{fps2:,.0f} frames/s** end to end. The "
        "goal of 100 000 frames/s is a rate for large collections, judged on the steady-state "
        "set below: on this one the fixed start-up (imports, numba's kernels, about 0.7 s) is "
        f"a large part of the run. Ingest summary: {runs[2][2]}. CPU seconds count the "
        "command and its worker processes: they grow less than wall seconds when other jobs "
        "share the cores.",
        "",
        "Where the time goes (the same files, one process, summed):",
        "",
        "| stage | seconds | frames/s | share |",
        "|---|---:|---:|---:|",
    ]
    total = sum(st.values())
    for k, v in st.items():
        lines.append(f"| {k} | {v:.3f} | {frames / max(v, 1e-9):,.0f} | {100 * v / total:.0f} % |")
    lines += [
        "",
        "Start-up and overheads:",
        "",
        "- the long-lived reader child against reading in-process (median, and minimum, of "
        "40 reads each, in ms):",
        "",
        "  | file | child | in-process | child, min | in-process, min | overhead (medians) |",
        "  |---|---:|---:|---:|---:|---:|",
        *(
            f"  | `{rel}` | {a:.3f} | {b:.3f} | {c:.3f} | {d:.3f} | {a - b:.3f} |"
            for rel, a, b, c, d in isolation
        ),
        "",
        "  (`missing.trc` fails at once: the mechanism alone, request and reply; `type1.C3D` is "
        "handed to ezc3d by the numpy reader, so it goes through the child; goal <= 1 ms.)",
        f"- a worker forked from the warm ingest process answers after {fork_ready:.3f} s and "
        f"has stored its first file after {fork_first:.3f} s; a spawned one: "
        f"{spawn_ready:.3f} s and {spawn_first:.3f} s (imports, numba's cache). Goal <= 0.3 s.",
        f"- `mdb ingest {originals[0].name}` (one file, the whole command): **{one:.2f} s** "
        "(goal <= 0.8 s).",
        "",
        f"**Steady state**: the same files, {BIG_FACTOR * args.copies} copies each "
        f"({len(big):,} files, {big_frames:,} frames): `--workers 1` "
        f"{big_runs[1][0]:.2f} s ({big_frames / big_runs[1][0]:,.0f} frames/s, one run), "
        f"`--workers 2` {big_runs[2][0]:.2f} s (**{fps_big:,.0f} frames/s**, the median of "
        f"{len(big_runs[2][3])} runs: {_span(big_frames, big_runs[2][3])}; CPU "
        f"{big_runs[2][1]:.2f} s), where the fixed costs (start-up, numba's kernels, the "
        "index) weigh less.",
        "",
        f"Projection at the steady 2-worker rate ({fps_big:,.0f} frames/s): a CMU-size "
        f"collection (~2 600 clips, ~4.5 M frames) in **{CMU_FRAMES / fps_big / 60:.1f} min**, "
        f"an AMASS-size one (~17 M frames) in **{AMASS_FRAMES / fps_big / 60:.1f} min** "
        "(C3D-like files; "
        "at the ezc3d-alone rate: "
        f"{CMU_FRAMES / (frames / t_ezc3d) / 60:.1f} and "
        f"{AMASS_FRAMES / (frames / t_ezc3d) / 60:.1f} min for parsing only).",
        "",
        f"**BVH and TRC end to end** (`mdb ingest --workers 2`, medians of {args.repeats} "
        "runs, frames/s of the slowest and fastest in brackets; copies made "
        f"unique by trailing newlines; each set also {BIG_FACTOR}x larger, the steady state, "
        "where the goal of >= 50 000 frames/s is judged, as for C3D):",
        "",
        "| format | files | frames | seconds | frames/s | summary |",
        "|---|---:|---:|---:|---:|---|",
        *(
            f"| {fmt} | {nf:,} | {n:,} | {sec:.2f} | **{n / sec:,.0f}** ({_span(n, times)}) "
            f"| {line} |"
            for (fmt, _), (nf, n, sec, line, times) in text_runs.items()
        ),
        f"({', '.join(r.rsplit('/', 1)[-1] for rels in WRIST_TEXT.values() for r in rels)}; "
        f"{TEXT_COPIES['bvh']} and {TEXT_COPIES['trc']} copies each.)",
        "",
        f"**The whole corpus** (`{args.corpus.name}/`, {len(walk([args.corpus]))} files, "
        "all formats, most without a right wrist, some broken):",
        "",
        "| workers | seconds | summary |",
        "|---:|---:|---|",
    ]
    for w in (1, 2):
        lines.append(f"| {w} | {corpus_runs[w][0]:.2f} | {corpus_runs[w][2]} |")
    lines += ["", "Parsing per format (one process, corpus files that read):", ""]
    lines += ["| format | frames | seconds | frames/s |", "|---|---:|---:|---:|"]
    for fmt, (n, secs) in sorted(per_format.items()):
        lines.append(f"| {fmt} | {n:,} | {secs:.3f} | {n / max(secs, 1e-9):,.0f} |")
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        write_section(BENCHMARKS, "bench_ingest", text)


if __name__ == "__main__":
    main()
