"""Settle the paper's claims: every reading of target density, each with its control, on
ellipses, handwriting and wrist tracks; write docs/paper-results.md and docs/figures/.

    .venv/bin/python scripts/reproduce_paper.py [--corpus DIR] [--handwriting DIR]
        [--out docs/paper-results.md] [--figures docs/figures] [--resamples 200]

Three kinds of data:

- (a) ellipses traced under the two-thirds law (constant phase speed), 4 laps at 100, 110
  and 200 Hz (``mdb.datasets.ellipse``);
- (b) real handwriting: the corpus' pen traces (``BDALab-handwriting/*.svc``) and the PaHaW
  sample of BDALab's ``handwriting-features`` repository (MIT), fetched outside the repo; pass
  its ``examples/data`` folder as ``--handwriting`` (or ``$MDB_HANDWRITING``); the part is
  skipped, with a line saying so, when the folder is absent;
- (c) real 3-D wrist tracks of the corpus (C3D, TRC, BVH, CSV with a wrist), in the world
  frame, and those that have one again in the body frame (the wrist relative to its
  shoulder in the torso's axes, ``mdb.capture.body``).

Every capture is read with ``read_capture`` and ``extract_tracks``; files that fail (some are
broken on purpose) are counted and skipped, and so are tracks under 200 frames and exact
duplicates. Deterministic (seeded bootstrap); a few minutes on two cores.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import platform
import statistics
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from mdb.analysis import PAPER_RATES, ClipAnalysis, Settings, Uncertainty, analyze_track
from mdb.analysis.figures import plot_reading
from mdb.capture import SUFFIXES, extract_tracks, read_capture
from mdb.datasets import ellipse
from mdb.errors import InvalidInputError, MdbError

ROOT = Path(__file__).resolve().parents[1]
MIN_FRAMES = 200
PAPER_R = {0.65: 0.90, 0.75: 0.88, 0.85: 0.84}
PAPER_GAMMA = 1.2
READINGS = ("time", "length", "spacing", "at-targets")
ELLIPSES = ((100.0, 600), (110.0, 660), (200.0, 1200))  # 4 laps of 1.5 s
#: the PaHaW sample's folder (BDALab/handwriting-features, examples/data): ``--handwriting`` or
#: ``$MDB_HANDWRITING``; absent, that part is skipped with a line saying so
DEFAULT_HANDWRITING = Path(os.environ.get("MDB_HANDWRITING", "handwriting-features/examples/data"))
FIGURE_RATE = 0.85

#: (key, label, reading, statistic) of the rows of the settled table, per rate.
ROWS: tuple[tuple[str, str, str, str], ...] = (
    ("cv", "density variation (std / mean)", "time", ""),
    ("cv", "density variation (std / mean)", "length", ""),
    ("r", "Table 1: Pearson r(density, curvature)", "time", "pearson"),
    ("r", "Table 1: Pearson r(density, curvature)", "length", "pearson"),
    ("r", "Table 1: Pearson r(density, curvature)", "spacing", "pearson"),
    ("r", "Table 1: Pearson r(density, curvature)", "at-targets", "pearson"),
    ("r", "Spearman r(density, curvature)", "time", "spearman"),
    ("r", "Spearman r(density, curvature)", "length", "spearman"),
    ("rs", "Pearson r(density, smoothed curvature)", "time", "pearson"),
    ("rs", "Pearson r(density, smoothed curvature)", "length", "pearson"),
    ("rs", "log-log r(density, smoothed curvature)", "time", "loglog"),
    ("rs", "log-log r(density, smoothed curvature)", "length", "loglog"),
    ("acc", "Pearson r(density, abs(x'')^(2/5))", "time", "pearson"),
    ("acc", "Pearson r(density, abs(x'')^(2/5))", "length", "pearson"),
    ("alpha", "alpha of density ~ abs(x'')^alpha (theory per time: 0.40)", "time", ""),
    ("gamma", "gamma, 1/D_s = segment duration", "time", ""),
    ("gamma", "gamma, 1/D_s = chord length", "length", ""),
)


@dataclass
class Row:
    """One analysed track: its numbers (DPPLA and control) by (key, reading, stat, rate)."""

    name: str
    kind: str  # "ellipse", "pen", "wrist" (the room's frame) or "body" (the body frame)
    frames: int
    rate_hz: float
    beta: float
    beta_ci: tuple[float, float]
    values: dict[tuple[str, str, str, float, str], float] = field(default_factory=dict)
    cis: dict[tuple[str, str, str, float, str], tuple[float, float]] = field(default_factory=dict)

    def get(self, key: str, reading: str, stat: str, rate: float, who: str) -> float:
        return self.values.get((key, reading, stat, rate, who), float("nan"))


def summarise(name: str, kind: str, result: ClipAnalysis, smoothed: ClipAnalysis) -> Row:
    """The numbers of a track; ``smoothed`` is its analysis against smoothed curvature, kept
    under the key ``"rs"``."""
    row = Row(
        name,
        kind,
        result.n_frames,
        result.rate_hz,
        result.beta.exponent,
        result.beta_interval.ci,
    )
    for r in result.rates:
        for reading, res in r.readings.items():
            for who, stats in (("dppla", res.dppla), ("control", res.control)):
                entries = [("r", k, s) for k, s in stats.curvature.items()]
                entries += [("acc", k, s) for k, s in stats.acceleration.items()]
                entries += [("alpha", "", stats.alpha), ("gamma", "", stats.gamma)]
                row.values[("cv", reading, "", r.rate, who)] = stats.variation
                for key, stat, s in entries:
                    row.values[(key, reading, stat, r.rate, who)] = s.value
                    row.cis[(key, reading, stat, r.rate, who)] = s.interval.ci
    for r in smoothed.rates:
        for reading, res in r.readings.items():
            for who, stats in (("dppla", res.dppla), ("control", res.control)):
                for stat, s in stats.curvature.items():
                    row.values[("rs", reading, stat, r.rate, who)] = s.value
    return row


def analyse(
    samples: np.ndarray, rate: float, name: str, resamples: int
) -> tuple[ClipAnalysis, ClipAnalysis]:
    """The analysis with every reading, and the one against smoothed curvature (no
    intervals: the table shows its values only)."""
    full = analyze_track(
        samples,
        rate,
        name=name,
        rates=PAPER_RATES,
        settings=Settings(readings=READINGS),  # type: ignore[arg-type]
        uncertainty=Uncertainty(resamples=resamples, seed=0),
    )
    smoothed = analyze_track(
        samples,
        rate,
        name=name,
        rates=PAPER_RATES,
        settings=Settings(curvature="smoothed", correlations=("pearson", "loglog")),
        uncertainty=Uncertainty(resamples=0),
    )
    return full, smoothed


@dataclass
class Counts:
    files: int = 0
    unreadable: int = 0
    short: int = 0
    duplicate: int = 0
    still: int = 0

    def line(self) -> str:
        return (
            f"{self.files} capture files; {self.unreadable} unreadable or without a wrist "
            f"(skipped), {self.short} tracks under {MIN_FRAMES} frames, {self.duplicate} exact "
            f"duplicates, {self.still} too still to fit"
        )


def capture_rows(
    paths: Iterable[Path], base: Path, prefix: str, resamples: int, keep: dict[str, ClipAnalysis]
) -> tuple[list[Row], Counts]:
    counts = Counts()
    seen: set[str] = set()
    rows: list[Row] = []
    for path in paths:
        counts.files += 1
        try:
            capture = read_capture(path)
            tracks = extract_tracks(capture, frame="world")
            body = [t for t in extract_tracks(capture) if t.frame == "body"]
        except MdbError:
            counts.unreadable += 1
            continue
        for track in [*tracks, *body]:
            if track.n_frames < MIN_FRAMES:
                counts.short += 1
                continue
            digest = hashlib.sha256(track.frame.encode() + track.samples.tobytes()).hexdigest()
            if digest in seen:
                counts.duplicate += 1
                continue
            seen.add(digest)
            name = prefix + str(path.relative_to(base)) + track.suffix
            kind = "pen" if path.suffix.lower() == ".svc" else "wrist"
            if track.frame == "body":
                kind, name = "body", name + " (body)"
            try:
                result, smoothed = analyse(track.samples, track.rate, name, resamples)
            except InvalidInputError:
                counts.still += 1
                continue
            rows.append(summarise(name, kind, result, smoothed))
            if name in FIGURE_TRACKS or (
                kind == "pen" and "pen" not in keep and name.endswith(".1_1.svc")
            ):
                keep.setdefault(kind, result)
            if name in FIGURE_TRACKS:
                keep[kind] = result
    return rows, counts


#: The real tracks drawn in the figures (and the first PaHaW spiral, task 1, if present).
FIGURE_TRACKS = ("kineticstoolkit/kinematics_tennis_serve.c3d",)


def _f(x: float, digits: int = 2) -> str:
    return "n/a" if not np.isfinite(x) else f"{x:.{digits}f}"


def _median(values: list[float]) -> float:
    vals = [v for v in values if np.isfinite(v)]
    return statistics.median(vals) if vals else float("nan")


def _pair(a: float, b: float) -> str:
    return f"{_f(a)} / {_f(b)}"


def _group_cell(group: list[Row], key: str, reading: str, stat: str, rate: float) -> str:
    if not group:
        return "absent"
    d = _median([r.get(key, reading, stat, rate, "dppla") for r in group])
    c = _median([r.get(key, reading, stat, rate, "control") for r in group])
    return _pair(d, c)


def settled_table(
    ellipses: list[Row], pen: list[Row], wrist: list[Row], body: list[Row]
) -> list[str]:
    head = (
        "| claim | reading | rho | paper | "
        + " | ".join(f"ellipse {r.rate_hz:g} Hz" for r in ellipses)
        + f" | handwriting, median of {len(pen)} | wrist (world), median of {len(wrist)} "
        f"| wrist (body frame), median of {len(body)} |"
    )
    lines = [head, "|" + "---|" * (8 + len(ellipses) - 1)]
    for key, label, reading, stat in ROWS:
        for rate in PAPER_RATES:
            paper = ""
            if key == "r" and stat == "pearson":
                paper = f"{PAPER_R[rate]:.2f}"
            if key == "gamma":
                paper = f"~{PAPER_GAMMA} (ellipse)"
            cells = [
                _pair(
                    e.get(key, reading, stat, rate, "dppla"),
                    e.get(key, reading, stat, rate, "control"),
                )
                for e in ellipses
            ]
            lines.append(
                f"| {label} | {reading} | {rate:.0%} | {paper} | "
                + " | ".join(cells)
                + f" | {_group_cell(pen, key, reading, stat, rate)} "
                f"| {_group_cell(wrist, key, reading, stat, rate)} "
                f"| {_group_cell(body, key, reading, stat, rate)} |"
            )
    beta_e = " | ".join(
        f"{_f(e.beta, 3)} [{_f(e.beta_ci[0], 3)}, {_f(e.beta_ci[1], 3)}]" for e in ellipses
    )
    lines.append(
        f"| beta of v = k r^beta (samples) | - | - | ~1/3 (drawing) | {beta_e} "
        f"| {_f(_median([r.beta for r in pen]), 3)} | {_f(_median([r.beta for r in wrist]), 3)} "
        f"| {_f(_median([r.beta for r in body]), 3)} |"
    )
    return lines


def doing_table(groups: dict[str, list[Row]]) -> list[str]:
    """Per data set and reading: the median of DPPLA minus control, and how often DPPLA's
    number is the larger, at each rate."""
    lines = [
        "| data | statistic | reading | "
        + " | ".join(f"{rate:.0%}: median DPPLA - control (DPPLA larger)" for rate in PAPER_RATES)
        + " |",
        "|---|---|---|" + "---|" * len(PAPER_RATES),
    ]
    for gname, group in groups.items():
        if not group:
            continue
        for key, stat, reading, label in (
            ("r", "pearson", "time", "Pearson r(curvature)"),
            ("r", "pearson", "length", "Pearson r(curvature)"),
            ("r", "spearman", "length", "Spearman r(curvature)"),
            ("acc", "pearson", "time", "Pearson r(abs(x'')^(2/5))"),
        ):
            cells = []
            for rate in PAPER_RATES:
                diffs = [
                    r.get(key, reading, stat, rate, "dppla")
                    - r.get(key, reading, stat, rate, "control")
                    for r in group
                ]
                diffs = [d for d in diffs if np.isfinite(d)]
                share = sum(d > 0 for d in diffs)
                cells.append(f"{_f(_median(diffs))} ({share}/{len(diffs)})")
            lines.append(f"| {gname} | {label} | {reading} | " + " | ".join(cells) + " |")
    return lines


def _ci_cell(r: Row, reading: str, rate: float) -> str:
    key = ("r", reading, "pearson", rate, "dppla")
    lo, hi = r.cis.get(key, (float("nan"), float("nan")))
    control = r.get("r", reading, "pearson", rate, "control")
    return f"{_f(r.values.get(key, float('nan')))} [{_f(lo)}, {_f(hi)}] / {_f(control)}"


def track_table(rows: list[Row]) -> list[str]:
    rate = FIGURE_RATE
    lines = [
        f"| track | kind | frames | Hz | beta [95 % CI] | r time {rate:.0%} [CI] / control "
        f"| r length {rate:.0%} [CI] / control | gamma time / control | gamma length / control |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        gt = _pair(
            r.get("gamma", "time", "", rate, "dppla"), r.get("gamma", "time", "", rate, "control")
        )
        gl = _pair(
            r.get("gamma", "length", "", rate, "dppla"),
            r.get("gamma", "length", "", rate, "control"),
        )
        lines.append(
            f"| {r.name} | {r.kind} | {r.frames} | {r.rate_hz:g} "
            f"| {_f(r.beta, 3)} [{_f(r.beta_ci[0], 3)}, {_f(r.beta_ci[1], 3)}] "
            f"| {_ci_cell(r, 'time', rate)} | {_ci_cell(r, 'length', rate)} | {gt} | {gl} |"
        )
    return lines


def draw_figures(keep: dict[str, ClipAnalysis], folder: Path) -> list[str]:
    folder.mkdir(parents=True, exist_ok=True)
    analyses = [keep[k] for k in ("ellipse", "pen", "wrist") if k in keep]
    names = []
    for reading in READINGS:
        path = folder / f"fig4-5-{reading}.png"
        plot_reading(path, analyses, reading, FIGURE_RATE)
        names.append(path.name)
    return names


def render(
    rows: list[Row],
    notes: list[str],
    figures: list[str],
    seconds: float,
    command: str,
    resamples: int,
) -> str:
    ellipses = [r for r in rows if r.kind == "ellipse"]
    pen = [r for r in rows if r.kind == "pen"]
    wrist = [r for r in rows if r.kind == "wrist"]
    body = [r for r in rows if r.kind == "body"]
    lines = [
        "# The paper's claims, settled: every reading, each with its control",
        "",
        "Written by `scripts/reproduce_paper.py`; do not edit by hand. Definitions and formulas: "
        "`docs/analysis.md`.",
        "",
        f"- date: {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}",
        f"- command: `{command}`",
        f"- machine: {platform.platform()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}; run time {seconds:.0f} s",
        *[f"- {n}" for n in notes],
        "- estimators (defaults of `mdb analyze`): Savitzky-Golay derivatives (cubic, 0.1 s); "
        "samples slower than 5 % of the median speed left out; kernel densities with a "
        "bandwidth of 2 mean target spacings, mirrored at the ends; intervals: 95 %, "
        f"moving-block bootstrap, {resamples} resamples, Politis-White blocks, seed 0",
        "- control: evenly timed targets of the same K, `round(j (n - 1) / (K - 1))`",
        "",
        "## The settled table",
        "",
        "Each cell is **DPPLA / control** (the control: evenly timed targets of the same "
        "count). Medians over tracks for the real data. At rho = 75 % a segment spans exactly "
        "`1 / (1 - rho)` = 4 samples and DPPLA's optimum is nearly a regular grid (`mdb "
        "analyze` warns). The last column is the same wrist tracks in the body frame (the "
        "wrist relative to its shoulder in the torso's axes), where a capture has one.",
        "",
        *settled_table(ellipses, pen, wrist, body),
        "",
        "## Is it DPPLA's doing?",
        "",
        "Median over tracks of DPPLA's statistic minus the control's, and in how many tracks "
        "DPPLA's is the larger. A statistic that the control matches is not made by DPPLA.",
        "",
        *doing_table({"handwriting": pen, "wrist (world)": wrist, "wrist (body)": body}),
        "",
        "## Figures",
        "",
        f"Figs. 4 and 5 for each reading at rho = {FIGURE_RATE:.0%}: one row per track "
        "(the ellipse at 100 Hz, a handwriting trace, a wrist track); left, curvature and the "
        "density of DPPLA's targets and of the control (dashed), each divided by its maximum; "
        "right, `v_T` against `1/D_s` in log-log axes with gamma for both target sets.",
        "",
        *[f"![{f}](figures/{f})" for f in figures],
        "",
        "## Per track (rho = 85 %)",
        "",
        *track_table(rows),
        "",
        conclusion(ellipses, pen, wrist),
    ]
    return "\n".join(lines) + "\n"


def _m(group: list[Row], key: str, reading: str, stat: str, rate: float, who: str) -> str:
    return _f(_median([r.get(key, reading, stat, rate, who) for r in group]))


def _share_above(group: list[Row], key: str, reading: str, stat: str, rate: float) -> str:
    diffs = [
        r.get(key, reading, stat, rate, "dppla") - r.get(key, reading, stat, rate, "control")
        for r in group
    ]
    diffs = [d for d in diffs if np.isfinite(d)]
    return f"{sum(d > 0 for d in diffs)}/{len(diffs)}"


def conclusion(ellipses: list[Row], pen: list[Row], wrist: list[Row]) -> str:
    """The conclusion, with the numbers this run measured."""
    e = ellipses[0]

    def ev(key: str, reading: str, stat: str, rate: float, who: str = "dppla") -> str:
        return _f(e.get(key, reading, stat, rate, who))

    hi = max(PAPER_RATES)
    lo = min(PAPER_RATES)
    span = " / ".join(ev("gamma", "time", "", rate) for rate in PAPER_RATES)
    span_c = " / ".join(ev("gamma", "time", "", rate, "control") for rate in PAPER_RATES)
    span_l = " / ".join(ev("gamma", "length", "", rate) for rate in PAPER_RATES)
    span_lc = " / ".join(ev("gamma", "length", "", rate, "control") for rate in PAPER_RATES)
    real = [("handwriting", pen), ("wrist tracks", wrist)]

    def both(key: str, reading: str, stat: str, rate: float, who: str = "dppla") -> str:
        return ", ".join(f"{_m(g, key, reading, stat, rate, who)} ({n})" for n, g in real if g)

    def both_diff(key: str, reading: str, stat: str, rate: float) -> str:
        out = []
        for n, g in real:
            d = [
                r.get(key, reading, stat, rate, "dppla")
                - r.get(key, reading, stat, rate, "control")
                for r in g
            ]
            out.append(f"{_f(_median(d))} ({n})")
        return ", ".join(out)

    return f"""## Conclusion

Numbers are medians over tracks (handwriting, wrist tracks in the world frame) at rho = {hi:.0%}
unless said otherwise; "control" is evenly timed targets of the same K.

**Table 1, read per time (targets per second).** It holds on the ellipse at {lo:.0%} and
{hi:.0%} (r = {ev("r", "time", "pearson", lo)} and {ev("r", "time", "pearson", hi)}, paper 0.90
and 0.84), and the control is near 0 there ({ev("r", "time", "pearson", lo, "control")},
{ev("r", "time", "pearson", hi, "control")}): on the ellipse it is DPPLA's doing. It fails at
75 % (r = {ev("r", "time", "pearson", 0.75)}), where a segment spans exactly 4 samples and the
optimum is nearly a regular grid. It does not hold on real motion: r = {
        both("r", "time", "pearson", hi)
    }, no higher than the control's {both("r", "time", "pearson", hi, "control")}.
Spearman's r and the other per-time readings (`spacing`, `at-targets`) say the same.

**Table 1, read per length (targets per metre, the paper's words).** The correlation is high on
the ellipse (r = {ev("r", "length", "pearson", hi)}, Spearman
{ev("r", "length", "spearman", hi)}) and positive on real motion (Pearson {
        both("r", "length", "pearson", hi)
    }; Spearman {both("r", "length", "spearman", hi)}; against smoothed curvature
{both("rs", "length", "pearson", hi)}). But evenly timed targets score almost the same: on the
ellipse {ev("r", "length", "pearson", hi, "control")}, on real motion Pearson {
        both("r", "length", "pearson", hi, "control")
    }, Spearman {both("r", "length", "spearman", hi, "control")}. DPPLA adds {
        both_diff("r", "length", "pearson", hi)
    } to Pearson's r at the median (it is
larger than the control's in
{_share_above(pen, "r", "length", "pearson", hi)} handwriting and
{_share_above(wrist, "r", "length", "pearson", hi)} wrist tracks). This number is **the
two-thirds law's doing, not DPPLA's**: targets per metre are targets per second divided by
speed, and speed falls where curvature rises, whoever places the targets.

**What DPPLA does.** Its per-time density follows `|x''|^(2/5)`, the density of the
error-optimal piecewise-linear interpolant: r = {both("acc", "time", "pearson", hi)}, against
{both("acc", "time", "pearson", hi, "control")} for the control, and higher than the control on
every track ({_share_above(pen, "acc", "time", "pearson", hi)} handwriting,
{_share_above(wrist, "acc", "time", "pearson", hi)} wrist). The fitted exponent alpha is 0.40 on
a path where the optimum is known in closed form (a test), but {both("alpha", "time", "", hi)}
on real tracks and {ev("alpha", "time", "", hi)} on the ellipse: at these rates a segment spans
3 to 7 samples, the rounding of the gaps to whole samples and the kernel's 2-spacing smoothing
flatten the density. On the ellipse curvature and acceleration peak together, which is why
Table 1 holds there per time and nowhere else.

**gamma.** Per time (`1/D_s` = segment duration) the ellipse gives {span} at 65 / 75 / 85 %
(control {span_c}): the paper's 1.2 appears at 75 % only, the rate whose optimum is a near
regular grid, and moves with the rate, so it is not a constant of the motion. Per length
(`1/D_s` = chord) gamma is {span_l} and evenly timed targets give {span_lc} (exactly 1 when all
their gaps are equal, since then `v_T` is proportional to the chord): that value comes from
the definition. On real motion per-time gamma is negative ({both("gamma", "time", "", hi)}):
fast movement has high acceleration and gets short segments, the opposite of the ellipse at
constant phase speed.

**beta.** 0.333 on the ellipse (by construction, and recovered), {
        _f(_median([r.beta for r in pen]), 3)
    } on handwriting, {_f(_median([r.beta for r in wrist]), 3)} on wrist tracks (gait and
sport, where the law is not expected to hold).

**In one sentence.** DPPLA's targets per second follow curvature only on the paper's ellipse;
targets per metre follow curvature on real handwriting and wrists too, but evenly timed targets
do it equally well, so that is the two-thirds law's doing; what DPPLA itself does is crowd its
targets where `|x''|^(2/5)` is high, and gamma of about 1.2 appears only on the ellipse at 75 %,
per time.

**Caveats.** The wrist tracks are in the room's frame in the conclusion's numbers; the last
column of the table has the same statistics in the body frame (where a capture has both
shoulders). The corpus holds gait, sport and calibration recordings, not the drawing and
reaching motions the paper used; some files are near-copies (the tennis serve as C3D, CSV and
with gaps; a rescaled CMU walk), and only exact copies were removed. The handwriting is 2 corpus
traces and the PaHaW sample (4 writers, 2 of them with Parkinson's disease, spiral and writing
tasks; pen-up hovering kept). Intervals are moving-block bootstrap intervals; on the periodic
ellipse they only say how much a statistic varies between stretches of the path.
"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default_corpus = os.environ.get("MDB_CORPUS", str(ROOT.parent / "shared/data/captures"))
    parser.add_argument("--corpus", type=Path, default=Path(default_corpus))
    parser.add_argument("--handwriting", type=Path, default=DEFAULT_HANDWRITING)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "paper-results.md")
    parser.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    parser.add_argument("--resamples", type=int, default=200)
    args = parser.parse_args()
    if not args.corpus.is_dir():
        parser.error(f"no corpus at {args.corpus} (set MDB_CORPUS or pass --corpus)")
    t0 = time.perf_counter()
    keep: dict[str, ClipAnalysis] = {}
    rows: list[Row] = []
    for rate, n in ELLIPSES:
        _, X = ellipse(n, rate=rate)
        result, smoothed = analyse(X, rate, f"ellipse {n} @ {rate:g} Hz", args.resamples)
        keep.setdefault("ellipse", result)
        rows.append(summarise(result.name, "ellipse", result, smoothed))
    paths = sorted(p for p in args.corpus.rglob("*") if p.suffix.lower() in SUFFIXES)
    corpus, counts = capture_rows(paths, args.corpus, "", args.resamples, keep)
    notes = [f"corpus ({args.corpus.name}): {counts.line()}"]
    if args.handwriting.is_dir():
        svc = sorted(args.handwriting.rglob("*.svc"))
        hand, hcounts = capture_rows(svc, args.handwriting, "PaHaW/", args.resamples, keep)
        notes.append(
            f"handwriting (PaHaW sample of BDALab/handwriting-features, MIT, from "
            f"{args.handwriting}): {hcounts.line()}"
        )
    else:
        hand = []
        line = f"handwriting folder {args.handwriting} absent: PaHaW part skipped"
        notes.append(line)
        print(line)
    rows += corpus + hand
    n_pen = sum(r.kind == "pen" for r in rows)
    n_wrist = sum(r.kind == "wrist" for r in rows)
    notes.append(f"analysed: {len(ELLIPSES)} ellipses, {n_pen} pen traces, {n_wrist} wrist tracks")
    figures = draw_figures(keep, args.figures)
    seconds = time.perf_counter() - t0
    command = "python scripts/reproduce_paper.py " + " ".join(sys.argv[1:])
    args.out.write_text(render(rows, notes, figures, seconds, command.strip(), args.resamples))
    print(f"wrote {args.out} and {len(figures)} figures ({len(rows)} tracks, {seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
