"""DPPLA benchmark: mdb's exact solver against the layered reference, ruptures and RDP.

What it measures, on seeded smooth 3-D trajectories (``mdb.datasets.smooth_3d``, 100 Hz,
seed 0, white noise of 1e-4 m) of n = 330, 2 000, 10 000 and 100 000 samples at compression
rate 0.85 (K = round(0.15 n) targets):

* ``mdb.dppla.approximate(X, rate=0.85)`` and the classic O(K n band) layered recursion
  ``mdb.dppla.layered_reference``: time, frames per second, SSE and their SSE ratio;
* ruptures ``Dynp`` (exact), ``BottomUp`` and ``Binseg`` (greedy) with the same chord cost
  (``model="clinear"``), each where it finishes within 60 s; each result is compared with
  mdb at the same K and a band that admits it;
* Ramer-Douglas-Peucker with its tolerance searched to give the same K: the compiled
  ``simplification`` package on the first two columns (a 2-D pen-trace-like path) and the
  pure-Python n-D ``rdp`` package on all three; mdb must never have a larger SSE at equal K;
* mdb at n = 100 000 for rates 0.65, 0.75 and 0.85 with ``band=None`` and ``band="auto"``,
  and which solver path (the ``solver`` field) answered over a sweep of seeds.

The process is pinned to one CPU and numba to one thread. Every solver is warmed up first;
a timing is the median of 21 runs below 0.1 s, 7 below 1 s, 3 up to 10 s, else 1 run; mdb's
timings are taken twice (start and end of the run) and the better median is reported.

Run from the repository root::

    .venv/bin/python scripts/bench_dppla.py            # full run, writes docs/benchmarks.md
    .venv/bin/python scripts/bench_dppla.py --quick    # n = 330 and 2000 only, prints only

The script replaces only its own section of ``docs/benchmarks.md``, between the markers
``<!-- bench_dppla:start -->`` and ``<!-- bench_dppla:end -->``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import functools
import math
import multiprocessing as mp
import os
import platform
import statistics
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any, Generic, Literal, TypeVar

import numpy as np
from numpy.typing import NDArray

from harness import (
    BENCHMARKS,
    ROOT,
    available_bytes,
    cpu_model,
    memory_gib,
    table,
    version,
    write_section,
)
from mdb.datasets import smooth_3d
from mdb.dppla import (
    Approximation,
    approximate,
    layered_reference,
    paper_band,
    resolve_band,
    resolve_n_targets,
    squared_error,
)
from mdb.dppla.solve import AUTO_BAND_FACTOR

DOCS = BENCHMARKS

SIZES_FULL = (330, 2_000, 10_000, 100_000)
SIZES_QUICK = (330, 2_000)
RATE = 0.85
RATES_TABLE = (0.65, 0.75, 0.85)
SAMPLE_RATE_HZ = 100.0
SEED = 0
NOISE_M = 1e-4
SWEEP_SEEDS_FULL = 20
SWEEP_SEEDS_QUICK = 5

LIMIT_S = 60.0  # ruptures and the rdp package: skip (estimated) or kill beyond this
LAYERED_LIMIT_S = 120.0  # the layered reference: skip when estimated beyond this
REL_TOL = 1e-9  # "same SSE" for mdb vs the layered reference, and slack for "never worse"
RDP_MAX_ITER = 40
RUPTURES_METHODS = ("Dynp", "BottomUp", "Binseg")

T = TypeVar("T")
BandOption = Literal["auto"] | None
BAND_OPTIONS: tuple[BandOption, ...] = (None, "auto")
Index = NDArray[np.int64]
Array = NDArray[np.float64]


# --------------------------------------------------------------------------- timing


def n_repeats(first_s: float) -> int:
    """How many runs a timing takes, from the duration of the first one."""
    if first_s < 0.1:
        return 21
    if first_s < 1.0:
        return 7
    if first_s <= 10.0:
        return 3
    return 1


@dataclass
class Timed(Generic[T]):
    """The median duration of repeated calls, and the last call's value."""

    seconds: float
    repeats: int
    value: T


def timed(fn: Callable[[], T]) -> Timed[T]:
    """Time ``fn`` with :func:`n_repeats` runs; the median is reported."""
    t0 = time.perf_counter()
    value = fn()
    times = [time.perf_counter() - t0]
    for _ in range(n_repeats(times[0]) - 1):
        t0 = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - t0)
    return Timed(statistics.median(times), len(times), value)


# --------------------------------------------------------------------------- formatting


def fmt_s(seconds: float) -> str:
    """A duration with a readable unit."""
    if seconds < 1e-3:
        return f"{seconds * 1e6:.0f} µs"
    if seconds < 1.0:
        return f"{seconds * 1e3:.2f} ms"
    return f"{seconds:.2f} s"


def fmt_fps(n: int, seconds: float) -> str:
    """Frames per second."""
    fps = n / seconds
    return f"{fps / 1e6:.2f} M" if fps >= 1e6 else f"{fps / 1e3:.1f} k"


def fmt_sse(sse: float) -> str:
    """An SSE in m²."""
    return f"{sse:.6e}"


def fmt_ratio(r: float) -> str:
    """A ratio close to 1, with enough digits to see the difference."""
    if abs(r - 1.0) < 1e-3:
        return f"{r:.9f}"
    return f"{r:.4f}" if r >= 0.01 else f"{r:.2e}"


def fmt_x(r: float) -> str:
    """A speed-up factor."""
    return f"{r:,.0f}×" if r >= 10 else f"{r:.2f}×"


# --------------------------------------------------------------------------- machine


def pin_one_core(cpu: int) -> str:
    """Pin this process (and the children it forks) to one CPU; say what was done."""
    if not hasattr(os, "sched_setaffinity"):
        return "not pinned (no sched_setaffinity)"
    try:
        os.sched_setaffinity(0, {cpu})
    except OSError as exc:
        return f"not pinned ({exc})"
    return f"pinned to CPU {cpu}"


def single_thread_numba() -> None:
    """Make numba single-threaded; re-execute if numba was imported before this could."""
    if os.environ.get("NUMBA_NUM_THREADS") == "1":
        return
    os.environ["NUMBA_NUM_THREADS"] = "1"
    if "numba" in sys.modules:
        os.execv(sys.executable, [sys.executable, *sys.argv])


@dataclass
class Machine:
    """Where and when the benchmark ran."""

    cpu: str
    cores: int
    pinning: str
    memory: str
    versions: dict[str, str]
    command: str
    date: str
    load_start: tuple[float, float, float]
    load_end: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def describe(self) -> list[str]:
        """Markdown bullet lines."""
        v = self.versions
        ls = ", ".join(f"{x:.2f}" for x in self.load_start)
        le = ", ".join(f"{x:.2f}" for x in self.load_end)
        return [
            f"- Machine: {self.cpu}, {self.cores} cores, {self.memory} RAM; {self.pinning}, "
            "`NUMBA_NUM_THREADS=1`.",
            f"- Software: Python {v['python']}, numpy {v['numpy']}, numba {v['numba']}, "
            f"ruptures {v['ruptures']}, rdp {v['rdp']}, simplification {v['simplification']}.",
            f"- Command: `{self.command}`",
            f"- Date: {self.date}. Load average (1, 5, 15 min) at start {ls}, at end {le}: "
            "the machine was shared, so timings carry some noise.",
        ]


def machine_info(pinning: str, cores: int) -> Machine:
    """Collect the machine, versions, command and date."""
    exe = Path(sys.executable)
    try:
        exe_s = str(exe.relative_to(ROOT))
    except ValueError:
        exe_s = str(exe)
    script = Path(sys.argv[0]).resolve()
    try:
        script_s = str(script.relative_to(ROOT))
    except ValueError:
        script_s = str(script)
    versions = {"python": platform.python_version()}
    for pkg in ("numpy", "numba", "ruptures", "rdp", "simplification"):
        versions[pkg] = version(pkg)
    return Machine(
        cpu=cpu_model(),
        cores=cores,
        pinning=pinning,
        memory=f"{memory_gib():.0f} GiB",
        versions=versions,
        command=" ".join([exe_s, script_s, *sys.argv[1:]]),
        date=dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        load_start=os.getloadavg(),
    )


# --------------------------------------------------------------------------- data


def trajectory(n: int, seed: int = SEED) -> Array:
    """The benchmark input: a seeded smooth 3-D path in metres, with a little noise."""
    return np.ascontiguousarray(smooth_3d(n, rate=SAMPLE_RATE_HZ, seed=seed, noise=NOISE_M))


def check_indices(idx: Index, n: int, who: str) -> None:
    """Raise if ``idx`` is not a valid target set (ascending, first 0, last n - 1)."""
    ok = len(idx) >= 2 and idx[0] == 0 and idx[-1] == n - 1 and bool(np.all(np.diff(idx) > 0))
    if not ok:
        raise RuntimeError(f"{who} returned an invalid index set for n={n}: {idx[:10]}...")


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel the timed calls use."""
    for seed in range(3):
        X = trajectory(400, seed=seed)
        X2 = np.ascontiguousarray(X[:, :2])
        for Y in (X, X2):
            for rate in RATES_TABLE:
                approximate(Y, rate=rate)
                approximate(Y, rate=rate, band="auto")
                layered_reference(Y, rate=rate)
            approximate(Y, n_targets=37, band=40)
            approximate(Y, n_targets=61, band=11)
            squared_error(Y, np.array([0, 100, 399]))


# --------------------------------------------------------------------------- exact solvers


@dataclass
class ExactRow:
    """mdb and the layered reference at one n."""

    n: int
    K: int
    band: int
    mdb: Timed[Approximation]
    mdb_times: list[float]
    ref: Timed[Approximation] | None
    ref_note: str


def layered_estimate(prev: tuple[int, int, int, float] | None, n: int, K: int, B: int) -> float:
    """The layered recursion's time from a smaller run, scaled by K n band."""
    if prev is None:
        return 0.0
    n0, K0, B0, t0 = prev
    return t0 * (K * n * B) / (K0 * n0 * B0)


def bench_exact(sizes: Sequence[int]) -> list[ExactRow]:
    """Time mdb and the layered reference at every n."""
    rows: list[ExactRow] = []
    prev: tuple[int, int, int, float] | None = None
    for n in sizes:
        X = trajectory(n)
        K = resolve_n_targets(n, rate=RATE)
        B = resolve_band(n, K, None)
        mdb = timed(functools.partial(approximate, X, rate=RATE))
        check_indices(mdb.value.indices, n, "mdb")
        est = layered_estimate(prev, n, K, B)
        need = 2.0 * K * n  # int16 back-pointers
        ref: Timed[Approximation] | None = None
        if est > LAYERED_LIMIT_S:
            note = f"skipped: estimated {est:.0f} s > {LAYERED_LIMIT_S:.0f} s"
        elif need > 0.7 * available_bytes():
            note = f"skipped: needs {need / 2**30:.1f} GiB of back-pointers"
        else:
            ref = timed(functools.partial(layered_reference, X, rate=RATE))
            prev = (n, K, B, ref.seconds)
            note = f"estimated {est:.1f} s" if est else ""
        rows.append(ExactRow(n, K, B, mdb, [mdb.seconds], ref, note))
        print(
            f"  exact n={n}: mdb {fmt_s(mdb.seconds)}, layered "
            f"{fmt_s(ref.seconds) if ref else note}",
            flush=True,
        )
    return rows


# --------------------------------------------------------------------------- equal K


@dataclass
class EqualK:
    """mdb at the K of another method's answer, with a band that admits that answer."""

    K: int
    gap: int
    band: int
    other_sse: float
    mdb: Timed[Approximation] | None
    note: str = ""

    @property
    def ratio(self) -> float:
        """mdb's SSE over the other method's (<= 1 expected)."""
        return self.mdb.value.sse / self.other_sse if self.mdb else math.nan

    @property
    def never_worse(self) -> bool:
        """mdb's SSE is at most the other's (to rounding)."""
        return self.mdb is not None and self.mdb.value.sse <= self.other_sse * (1 + REL_TOL)


def equal_k(X: Array, idx: Index) -> EqualK:
    """Run mdb with ``n_targets=len(idx)`` and ``band=max(paper band, longest gap)``."""
    n = X.shape[0]
    K = len(idx)
    gap = int(np.diff(idx).max())
    band = max(paper_band(n, K), gap)
    other = squared_error(X, idx)
    if n * band * 8 > 0.5 * available_bytes():
        return EqualK(K, gap, band, other, None, f"skipped: band {band} too wide")
    res = timed(lambda: approximate(X, n_targets=K, band=band))
    check_indices(res.value.indices, n, "mdb")
    return EqualK(K, gap, band, other, res)


# --------------------------------------------------------------------------- ruptures


def _ruptures_child(conn: Connection, method: str, X: Array, n_bkps: int) -> None:
    """Run one ruptures method with the timing rule; send the first time, then the result."""
    try:
        import ruptures as rpt

        cls = getattr(rpt, method)

        def run() -> list[int]:
            return list(cls(model="clinear", min_size=1, jump=1).fit(X).predict(n_bkps=n_bkps))

        t0 = time.perf_counter()
        bkps = run()
        times = [time.perf_counter() - t0]
        conn.send(("first", times[0]))
        for _ in range(n_repeats(times[0]) - 1):
            t0 = time.perf_counter()
            bkps = run()
            times.append(time.perf_counter() - t0)
        conn.send(("done", times, bkps))
    except Exception as exc:  # reported by the parent
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


@dataclass
class RupturesRow:
    """One ruptures method at one n."""

    method: str
    n: int
    K_asked: int
    seconds: float | None = None
    repeats: int = 0
    indices: Index | None = None
    note: str = ""
    cmp: EqualK | None = None


def run_ruptures(method: str, X: Array, K: int) -> RupturesRow:
    """Run ``method`` in a forked child, killed after :data:`LIMIT_S` seconds."""
    n = X.shape[0]
    row = RupturesRow(method, n, K)
    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_ruptures_child, args=(send, method, X, K - 2), daemon=True)
    proc.start()
    send.close()
    try:
        if not recv.poll(LIMIT_S):
            row.note = f"> {LIMIT_S:.0f} s (killed)"
            return row
        msg: Any = recv.recv()
        if msg[0] == "error":
            row.note = msg[1]
            return row
        first = float(msg[1])
        if recv.poll(first * n_repeats(first) * 2 + 30):
            msg = recv.recv()
        else:
            msg = ("done", [first], None)
        if msg[0] != "done" or msg[2] is None:
            row.seconds, row.repeats = first, 1
            row.note = "repeats did not finish"
            return row
        times, bkps = msg[1], msg[2]
        row.seconds, row.repeats = statistics.median(times), len(times)
        # ruptures' segment [s, e) is the chord (s - 1) -> (e - 1).
        idx = np.array([0] + [b - 1 for b in bkps], dtype=np.int64)
        check_indices(idx, n, method)
        row.indices = idx
        if len(idx) != K:
            row.note = f"stopped at K = {len(idx)}, asked {K}"
        return row
    finally:
        if proc.is_alive():
            proc.kill()
        proc.join()
        recv.close()


def ruptures_model(method: str, n: int, K: int) -> float:
    """How each method's time grows (up to a constant): used to extrapolate."""
    if method == "Dynp":
        return K * n * n
    if method == "Binseg":
        return n * n
    return n * math.log(n)  # BottomUp


def bench_ruptures(sizes: Sequence[int]) -> list[RupturesRow]:
    """ruptures' Dynp, BottomUp and Binseg with the chord cost, within the 60 s rule."""
    rows: list[RupturesRow] = []
    last: dict[str, tuple[int, int, float]] = {}
    for n in sizes:
        X = trajectory(n)
        K = resolve_n_targets(n, rate=RATE)
        for method in RUPTURES_METHODS:
            est = None
            if method in last:
                n0, K0, t0 = last[method]
                est = t0 * ruptures_model(method, n, K) / ruptures_model(method, n0, K0)
            if est is not None and est > LIMIT_S:
                row = RupturesRow(method, n, K, note=f"> {LIMIT_S:.0f} s (estimated {est:,.0f} s)")
            else:
                row = run_ruptures(method, X, K)
                if row.seconds is not None:
                    last[method] = (n, K, row.seconds)
                if row.indices is not None:
                    row.cmp = equal_k(X, row.indices)
            rows.append(row)
            t = fmt_s(row.seconds) if row.seconds is not None else ""
            print(f"  ruptures {method} n={n}: {t} {row.note}", flush=True)
    return rows


# --------------------------------------------------------------------------- RDP


@dataclass
class RdpRow:
    """An RDP tolerance search for K targets, and mdb at RDP's K."""

    impl: str
    dims: int
    n: int
    K_asked: int
    epsilon: float = math.nan
    indices: Index | None = None
    iterations: int = 0
    search_s: float | None = None
    call: Timed[Index] | None = None
    note: str = ""
    cmp: EqualK | None = None

    @property
    def K_found(self) -> int:
        """RDP's count at the chosen epsilon."""
        return 0 if self.indices is None else len(self.indices)


def search_epsilon(
    simplify: Callable[[float], Index], K: int, hi: float, time_limit: float | None
) -> tuple[float, Index, int, float, bool]:
    """Bisection on log epsilon until RDP keeps exactly K points (or the closest count).

    Returns ``(epsilon, indices, iterations, seconds, stopped_by_time_limit)``.
    """
    lo = hi * 1e-9
    best: tuple[int, float, Index] | None = None
    t0 = time.perf_counter()
    it = 0
    stopped = False
    while it < RDP_MAX_ITER:
        it += 1
        eps = math.sqrt(lo * hi)
        idx = simplify(eps)
        count = len(idx)
        if best is None or abs(count - K) < best[0]:
            best = (abs(count - K), eps, idx)
        if count == K:
            break
        if count > K:
            lo = eps
        else:
            hi = eps
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            stopped = True
            break
    assert best is not None
    return best[1], best[2], it, time.perf_counter() - t0, stopped


def _simplification_2d(X2: Array) -> Callable[[float], Index]:
    from simplification.cutil import simplify_coords_idx

    def simplify(eps: float) -> Index:
        return np.asarray(simplify_coords_idx(X2, eps), dtype=np.int64)

    return simplify


def _rdp_nd(X: Array) -> Callable[[float], Index]:
    import rdp

    def simplify(eps: float) -> Index:
        return np.flatnonzero(rdp.rdp(X, epsilon=eps, return_mask=True)).astype(np.int64)

    return simplify


def run_rdp(impl: str, X: Array, K: int, time_limit: float | None) -> RdpRow:
    """Search RDP's epsilon for K points on ``X``, time one call, compare with mdb."""
    n, p = X.shape
    simplify = _simplification_2d(X) if impl == "simplification" else _rdp_nd(X)
    hi = float(np.linalg.norm(X.max(axis=0) - X.min(axis=0)))  # keeps only the endpoints
    eps, idx, its, secs, stopped = search_epsilon(simplify, K, hi, time_limit)
    row = RdpRow(impl, p, n, K, eps, idx, its, secs)
    check_indices(idx, n, impl)
    if stopped:
        row.note = f"search stopped after {LIMIT_S:.0f} s; "
    row.call = timed(lambda: simplify(eps))
    if len(idx) != K:
        row.note += f"closest count {len(idx)}, asked {K}"
    row.cmp = equal_k(X, idx)
    return row


def bench_rdp(sizes: Sequence[int]) -> list[RdpRow]:
    """RDP (2-D compiled and 3-D pure Python) at the same K as mdb."""
    rows: list[RdpRow] = []
    last_nd: tuple[int, float] | None = None
    for n in sizes:
        X = trajectory(n)
        X2 = np.ascontiguousarray(X[:, :2])
        K = resolve_n_targets(n, rate=RATE)
        r2 = run_rdp("simplification", X2, K, None)
        rows.append(r2)
        print(f"  rdp 2-D n={n}: search {fmt_s(r2.search_s or 0)}, {r2.iterations} its", flush=True)
        est = None
        if last_nd is not None:
            n0, t0 = last_nd
            call = t0 * n * math.log(n) / (n0 * math.log(n0))
            est = call * max(r2.iterations, 1)
        if est is not None and est > LIMIT_S:
            row = RdpRow("rdp", 3, n, K, note=f"> {LIMIT_S:.0f} s (estimated {est:,.0f} s)")
        else:
            row = run_rdp("rdp", X, K, LIMIT_S)
            if row.call is not None:
                last_nd = (n, row.call.seconds)
        rows.append(row)
        t = fmt_s(row.search_s) if row.search_s is not None else ""
        print(f"  rdp 3-D n={n}: search {t} {row.note}", flush=True)
    return rows


# --------------------------------------------------------------------------- rates, solvers


@dataclass
class RateRow:
    """mdb at one rate and band option."""

    rate: float
    band_arg: BandOption
    K: int
    res: Timed[Approximation]
    times: list[float] = field(default_factory=list)


def bench_rates(n: int) -> list[RateRow]:
    """mdb at n samples for each rate, with the paper's band and ``band="auto"``."""
    X = trajectory(n)
    rows = []
    for rate in RATES_TABLE:
        for band_arg in BAND_OPTIONS:
            res = timed(functools.partial(approximate, X, rate=rate, band=band_arg))
            check_indices(res.value.indices, n, "mdb")
            rows.append(RateRow(rate, band_arg, res.value.n_targets, res, [res.seconds]))
    return rows


@dataclass
class SweepCell:
    """Solver paths and exactness over seeds, for one rate and band option."""

    rate: float
    band_arg: str
    solvers: Counter[str]
    max_rel: float
    checked: int


def bench_sweep(n: int, n_seeds: int) -> list[SweepCell]:
    """Which solver path answers, over seeds, and the SSE gap to the layered reference."""
    cells = []
    for rate in RATES_TABLE:
        for band_arg in BAND_OPTIONS:
            cell = SweepCell(rate, str(band_arg), Counter(), 0.0, 0)
            for seed in range(n_seeds):
                X = trajectory(n, seed=seed)
                a = approximate(X, rate=rate, band=band_arg)
                r = layered_reference(X, rate=rate, band=a.band)
                cell.solvers[a.solver] += 1
                cell.max_rel = max(cell.max_rel, abs(a.sse - r.sse) / r.sse)
                cell.checked += 1
                if abs(a.sse - r.sse) > REL_TOL * r.sse:
                    print(
                        f"  MISMATCH n={n} seed={seed} rate={rate} band={band_arg}: "
                        f"mdb {a.sse!r} layered {r.sse!r}",
                        flush=True,
                    )
            cells.append(cell)
    return cells


# --------------------------------------------------------------------------- report


@dataclass
class Results:
    """Everything one run measured."""

    machine: Machine
    sizes: tuple[int, ...]
    exact: list[ExactRow]
    rupt: list[RupturesRow]
    rdp: list[RdpRow]
    rates_n: int
    rates: list[RateRow]
    sweep_n: int
    sweep_seeds: int
    sweep: list[SweepCell]
    wall_s: float = 0.0


def goals(r: Results) -> list[tuple[str, str, bool]]:
    """(goal, result, met) for each goal of the issue."""
    out = []
    big = [e for e in r.exact if e.n == 100_000]
    if big:
        e = big[0]
        fps = e.n / e.mdb.seconds
        out.append(
            (
                "100 000 frames at rate 0.85 in < 0.1 s on one core (>= 1 M frames/s)",
                f"{fmt_s(e.mdb.seconds)}, {fps / 1e6:.2f} M frames/s",
                e.mdb.seconds < 0.1,
            )
        )
    checked = [e for e in r.exact if e.ref is not None]
    rels = [abs(e.mdb.value.sse - e.ref.value.sse) / e.ref.value.sse for e in checked if e.ref]
    worst = max(rels, default=math.nan)
    sweep_worst = max((c.max_rel for c in r.sweep), default=0.0)
    ns = ", ".join(f"{e.n:,}" for e in checked)
    out.append(
        (
            "same SSE as the layered reference to 1e-9 relative",
            f"largest relative difference {worst:.1e} (n = {ns}); {sweep_worst:.1e} over the "
            f"{sum(c.checked for c in r.sweep)} runs of the seed sweep",
            bool(rels) and worst <= REL_TOL and sweep_worst <= REL_TOL,
        )
    )
    dyn = [x for x in r.rupt if x.method == "Dynp" and x.n == 330 and x.seconds is not None]
    e330 = [e for e in r.exact if e.n == 330]
    if dyn and e330:
        t_dyn = float(dyn[0].seconds or 0.0)
        speed = t_dyn / e330[0].mdb.seconds
        out.append(
            (
                ">= 1000× faster than ruptures Dynp at n = 330",
                f"{fmt_x(speed)} ({fmt_s(t_dyn)} vs {fmt_s(e330[0].mdb.seconds)})",
                speed >= 1000,
            )
        )
    cmps = [x for x in r.rdp if x.cmp is not None and x.cmp.mdb is not None]
    if cmps:
        worst_ratio = max(x.cmp.ratio for x in cmps if x.cmp)
        out.append(
            (
                "SSE never worse than RDP at equal K",
                f"largest SSE ratio mdb / RDP {worst_ratio:.4f} over {len(cmps)} comparisons",
                all(x.cmp.never_worse for x in cmps if x.cmp),
            )
        )
    rcmps = [x.cmp for x in r.rupt if x.cmp is not None and x.cmp.mdb is not None]
    if rcmps:
        out.append(
            (
                "(extra check) SSE never worse than ruptures at equal K",
                f"largest SSE ratio mdb / ruptures {max(c.ratio for c in rcmps):.9f} over "
                f"{len(rcmps)} comparisons",
                all(c.never_worse for c in rcmps),
            )
        )
    return out


def render(r: Results) -> str:  # noqa: C901, PLR0915 - a report: one section after another
    """The markdown section (without the markers)."""
    out: list[str] = ["## DPPLA solver (`scripts/bench_dppla.py`)", ""]
    out.append(
        "Generated by the script; do not edit by hand. Data: `mdb.datasets.smooth_3d(n, "
        f"rate={SAMPLE_RATE_HZ:g}, seed={SEED}, noise={NOISE_M:g})` (a smooth 3-D wrist-like "
        f"path in metres with {NOISE_M:g} m white noise), compression rate {RATE} "
        "(K = round(0.15 n)), the paper's band `ceil(2 (n - 1) / (K - 1))` unless stated. "
        "SSE is in m² over all n samples. Times are medians (21 runs below 0.1 s, 7 below 1 s, "
        "3 up to 10 s, else 1), after a warm-up of every solver; mdb is timed at the start "
        "and at the end of the run and the better median is shown."
    )
    out.append("")
    out += r.machine.describe()
    out.append(f"- Wall time of the whole run: {r.wall_s / 60:.1f} min.")
    out += ["", "### Goals", ""]
    out.append(
        table(
            ["goal", "result", "met"],
            [[g, res, "met" if ok else "**not met**"] for g, res, ok in goals(r)],
        )
    )

    out += ["", "### mdb vs the layered reference (both exact)", ""]
    rows = []
    for e in r.exact:
        a = e.mdb.value
        if e.ref is not None:
            ref = e.ref.value
            rel = (a.sse - ref.sse) / ref.sse
            same = "yes" if np.array_equal(a.indices, ref.indices) else "no"
            ref_cells = [
                fmt_s(e.ref.seconds),
                fmt_sse(ref.sse),
                f"{rel:+.1e}",
                same,
                fmt_x(e.ref.seconds / e.mdb.seconds),
            ]
        else:
            ref_cells = [e.ref_note, "", "", "", ""]
        passes = " / ".join(fmt_s(t) for t in e.mdb_times)
        rows.append(
            [
                f"{e.n:,}",
                f"{e.K:,}",
                str(e.band),
                fmt_s(e.mdb.seconds),
                passes,
                fmt_fps(e.n, e.mdb.seconds),
                a.solver,
                fmt_sse(a.sse),
                *ref_cells,
            ]
        )
    out.append(
        table(
            [
                "n",
                "K",
                "band",
                "mdb time",
                "(passes)",
                "frames/s",
                "solver",
                "mdb SSE",
                "layered time",
                "layered SSE",
                "SSE ratio - 1 (mdb / layered)",
                "same indices",
                "mdb speed-up",
            ],
            rows,
        )
    )

    out += ["", '### ruptures with the same chord cost (`model="clinear"`, `jump=1`)', ""]
    out.append(
        "ruptures' `CostCLinear` forces `min_size=3` (gaps >= 3, first gap >= 2) and has no "
        "band; its breakpoints `bkps` map to targets `[0] + [b - 1 for b in bkps]` "
        "(`n_bkps = K - 2`). `Dynp` is exact for that problem; `BottomUp` and `Binseg` are "
        "greedy. Each ran in a forked child, killed after 60 s; larger n are skipped when "
        "extrapolated beyond 60 s (Dynp ~ K n², Binseg ~ n², BottomUp ~ n log n). "
        '"mdb at equal K" is `approximate(X, n_targets=K, band=max(paper band, longest '
        "gap))`, a problem the ruptures answer is feasible for, so its SSE ratio must be <= 1; "
        "its speed-up is against that call."
    )
    early = [x for x in r.rupt if x.indices is not None and len(x.indices) != x.K_asked]
    for x in early:
        assert x.indices is not None
        out.append("")
        out.append(
            f"{x.method} at n = {x.n:,} stopped at K = {len(x.indices):,} of {x.K_asked:,}: "
            "ruptures stops when no segment has a split of positive gain, and with the chord "
            "cost splitting a long segment can raise its error (the split point is forced onto "
            f"the path); its longest gap is {int(np.diff(x.indices).max()):,} samples. Its "
            "equal-K comparison is at that K."
        )
    out.append("")
    rows = []
    e_by_n = {e.n: e for e in r.exact}
    for x in r.rupt:
        if x.seconds is None or x.indices is None:
            rows.append(
                [x.method, f"{x.n:,}", f"{x.K_asked:,}", x.note, "", "", "", "", "", "", ""]
            )
            continue
        c = x.cmp
        base = e_by_n.get(x.n)
        speed = fmt_x(x.seconds / base.mdb.seconds) if base else ""
        rows.append(
            [
                x.method,
                f"{x.n:,}",
                f"{len(x.indices):,}",
                fmt_s(x.seconds),
                fmt_sse(c.other_sse) if c else "",
                speed,
                str(c.gap) if c else "",
                str(c.band) if c else "",
                fmt_sse(c.mdb.value.sse) if c and c.mdb else c.note if c else "",
                fmt_ratio(c.ratio) if c and c.mdb else "",
                fmt_x(x.seconds / c.mdb.seconds) if c and c.mdb else "",
            ]
        )
        if x.note:
            rows[-1][0] += f" ({x.note})"
    out.append(
        table(
            [
                "method",
                "n",
                "K",
                "time",
                "SSE",
                "mdb speed-up (rate 0.85 call)",
                "longest gap",
                "mdb band",
                "mdb SSE at equal K",
                "SSE ratio mdb / ruptures",
                "speed-up at equal K",
            ],
            rows,
        )
    )

    out += ["", "### Ramer-Douglas-Peucker at equal K", ""]
    out.append(
        "RDP's tolerance epsilon (m) is searched by bisection on log epsilon (at most 40 "
        "iterations, stopping when RDP keeps exactly K points; RDP's count is not monotone "
        "in epsilon, so otherwise the closest count is used). `simplification` "
        "(`simplify_coords_idx`, compiled) runs on the first two columns of the 3-D data, a "
        "2-D pen-trace-like path, and mdb is compared on the same 2-D data; the pure-Python "
        "`rdp` package (`rdp.rdp(X, epsilon, return_mask=True)`) runs on the 3-D data, "
        "within the 60 s rule for the search (estimated from the smaller n, ~ n log n per "
        "call, times the 2-D search's iterations). mdb runs at `n_targets=K_rdp, "
        "band=max(paper band, RDP's longest gap)`, where RDP's answer is feasible, so the "
        "ratio must be <= 1. mdb's time is for that call."
    )
    out.append("")
    rows = []
    for y in r.rdp:
        if y.indices is None:
            rows.append([y.impl, str(y.dims), f"{y.n:,}", f"{y.K_asked:,}", y.note] + [""] * 9)
            continue
        c = y.cmp
        rows.append(
            [
                y.impl,
                str(y.dims),
                f"{y.n:,}",
                f"{y.K_asked:,}",
                f"{y.K_found:,}",
                f"{y.epsilon:.4e}",
                str(y.iterations),
                fmt_s(y.search_s or 0.0),
                fmt_s(y.call.seconds) if y.call else "",
                fmt_sse(c.other_sse) if c else "",
                f"{c.band}" if c else "",
                fmt_sse(c.mdb.value.sse) if c and c.mdb else c.note if c else "",
                fmt_ratio(c.ratio) if c and c.mdb else "",
                fmt_s(c.mdb.seconds) if c and c.mdb else "",
            ]
        )
        if y.note:
            rows[-1][0] += f" ({y.note.strip('; ')})"
    out.append(
        table(
            [
                "RDP",
                "dims",
                "n",
                "K asked",
                "K",
                "epsilon",
                "iterations",
                "search time",
                "one call",
                "RDP SSE",
                "mdb band",
                "mdb SSE",
                "SSE ratio mdb / RDP",
                "mdb time",
            ],
            rows,
        )
    )

    out += ["", f"### mdb at n = {r.rates_n:,}: rates and bands", ""]
    out.append(
        f'`band=None` is the paper\'s band; `band="auto"` widens it {AUTO_BAND_FACTOR}×. '
        "The SSE ratio is "
        "auto / None (<= 1: the wider band admits every answer of the narrower one)."
    )
    out.append("")
    rows = []
    by_rate = {(q.rate, q.band_arg): q for q in r.rates}
    for q in r.rates:
        a = q.res.value
        sse_none = by_rate[(q.rate, None)].res.value.sse
        rows.append(
            [
                f"{q.rate}",
                str(q.band_arg),
                f"{q.K:,}",
                str(a.band),
                fmt_s(q.res.seconds),
                " / ".join(fmt_s(t) for t in q.times),
                fmt_fps(r.rates_n, q.res.seconds),
                fmt_sse(a.sse),
                fmt_ratio(a.sse / sse_none),
                a.solver,
            ]
        )
    out.append(
        table(
            [
                "rate",
                "band",
                "K",
                "band (samples)",
                "time",
                "(passes)",
                "frames/s",
                "SSE",
                "SSE ratio",
                "solver",
            ],
            rows,
        )
    )

    out += [
        "",
        f"### Which solver path answered (n = {r.sweep_n:,}, seeds 0-{r.sweep_seeds - 1})",
        "",
    ]
    out.append(
        "Each run is also checked against the layered reference with the same band; "
        '"max rel. diff" is the largest |SSE_mdb - SSE_layered| / SSE_layered.'
    )
    out.append("")
    names = sorted({s for cell in r.sweep for s in cell.solvers})
    rows = [
        [
            f"{cell.rate}",
            cell.band_arg,
            *(str(cell.solvers.get(s, 0)) for s in names),
            f"{cell.max_rel:.1e}",
        ]
        for cell in r.sweep
    ]
    out.append(table(["rate", "band", *names, "max rel. diff"], rows))
    total: Counter[str] = Counter()
    for e in r.exact:
        total[e.mdb.value.solver] += 1
    for q in r.rates:
        total[q.res.value.solver] += 1
    for cell in r.sweep:
        total.update(cell.solvers)
    for cmp in [x.cmp for x in r.rupt] + [y.cmp for y in r.rdp]:
        if cmp is not None and cmp.mdb is not None:
            total[cmp.mdb.value.solver] += 1
    out += [
        "",
        "All mdb calls of the run: "
        + ", ".join(f"`{k}` {v}" for k, v in sorted(total.items()))
        + ".",
    ]
    return "\n".join(out) + "\n"


def retime_mdb(r: Results) -> None:
    """Time mdb again at the end of the run; keep the better median of the two passes."""
    for e in r.exact:
        X = trajectory(e.n)
        again = timed(functools.partial(approximate, X, rate=RATE))
        e.mdb_times.append(again.seconds)
        if again.seconds < e.mdb.seconds:
            e.mdb = again
    X = trajectory(r.rates_n)
    for x in r.rates:
        again = timed(functools.partial(approximate, X, rate=x.rate, band=x.band_arg))
        x.times.append(again.seconds)
        if again.seconds < x.res.seconds:
            x.res = again


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, print the tables, write the docs section."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="only n = 330 and 2000")
    parser.add_argument("--write", action="store_true", help="write the docs in --quick mode")
    parser.add_argument("--no-write", action="store_true", help="do not write the docs")
    parser.add_argument("--cpu", type=int, default=0, help="the CPU to pin to (default 0)")
    args = parser.parse_args(argv)

    single_thread_numba()
    cores = os.cpu_count() or 1
    pinning = pin_one_core(args.cpu)
    machine = machine_info(pinning, cores)
    t_start = time.perf_counter()
    sizes = SIZES_QUICK if args.quick else SIZES_FULL
    print(f"bench_dppla: n = {sizes}, {pinning}", flush=True)

    warm_up()
    print("exact solvers", flush=True)
    exact = bench_exact(sizes)
    rates_n = sizes[-1]
    print(f"rates and bands at n={rates_n}", flush=True)
    rates = bench_rates(rates_n)
    print("ruptures", flush=True)
    rupt = bench_ruptures(sizes)
    print("RDP", flush=True)
    rdp_rows = bench_rdp(sizes)
    sweep_n = 2_000 if args.quick else 10_000
    sweep_seeds = SWEEP_SEEDS_QUICK if args.quick else SWEEP_SEEDS_FULL
    print(f"solver sweep at n={sweep_n}, {sweep_seeds} seeds", flush=True)
    sweep = bench_sweep(sweep_n, sweep_seeds)

    r = Results(machine, sizes, exact, rupt, rdp_rows, rates_n, rates, sweep_n, sweep_seeds, sweep)
    print("re-timing mdb", flush=True)
    retime_mdb(r)
    r.wall_s = time.perf_counter() - t_start
    machine.load_end = os.getloadavg()

    section = render(r)
    print()
    print(section)
    write = args.write or not (args.quick or args.no_write)
    if write:
        write_section(DOCS, "bench_dppla", section)
        print(f"wrote {DOCS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
