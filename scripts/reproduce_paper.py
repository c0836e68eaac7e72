"""Recompute the paper's Table 1 and power laws on the corpus, and write docs/paper-results.md.

    .venv/bin/python scripts/reproduce_paper.py [--corpus DIR] [--out docs/paper-results.md]

Every capture of the corpus (``$MDB_CORPUS``, default ``../shared/data/captures``) is read with
``read_capture`` and ``extract_tracks``; files that fail (some are broken on purpose) are
counted and skipped, and so are tracks shorter than 200 frames and exact duplicates. Wrist
tracks and handwriting pen traces (``.svc``) are reported apart, next to a synthetic ellipse
drawn with two-thirds-law kinematics. Deterministic; a few minutes on two cores.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import platform
import statistics
import sys
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from mdb.analysis import PAPER_RATES, ClipAnalysis, Settings, analyze_track
from mdb.capture import SUFFIXES, extract_tracks, read_capture
from mdb.datasets import ellipse
from mdb.errors import InvalidInputError, MdbError

ROOT = Path(__file__).resolve().parents[1]
MIN_FRAMES = 200
PAPER_R = {0.65: 0.90, 0.75: 0.88, 0.85: 0.84}
PAPER_GAMMA = 1.2
HUMAN_BETA = 1 / 3


@dataclass
class Row:
    """One analysed track with the estimator variants the discussion needs."""

    name: str
    kind: str  # "wrist", "pen" or "synthetic"
    result: ClipAnalysis
    r_accel: dict[float, float]  # r(density, |x''|**(2/5)) per rate
    gamma_bw1: float
    gamma_spacing: float


def _accel_r(result: ClipAnalysis) -> dict[float, float]:
    """Pearson r of each rate's density with |x''|**(2/5), DPPLA's optimal density shape."""
    shape = np.linalg.norm(result.kinematics.acceleration, axis=1) ** 0.4
    return {r.rate: float(np.corrcoef(r.density, shape)[0, 1]) for r in result.rates}


def analyse(name: str, kind: str, samples: np.ndarray, rate: float) -> Row:
    result = analyze_track(samples, rate, name=name, rates=PAPER_RATES)
    top = max(PAPER_RATES)
    bw1 = analyze_track(samples, rate, rates=(top,), settings=Settings(bandwidth=1.0))
    spacing = analyze_track(samples, rate, rates=(top,), settings=Settings(method="spacing"))
    return Row(name, kind, result, _accel_r(result), bw1.gamma.exponent, spacing.gamma.exponent)


def corpus_rows(corpus: Path) -> tuple[list[Row], dict[str, int]]:
    counts = {"files": 0, "unreadable": 0, "short": 0, "duplicate": 0, "still": 0}
    seen: set[str] = set()
    rows: list[Row] = []
    for path in sorted(p for p in corpus.rglob("*") if p.suffix.lower() in SUFFIXES):
        counts["files"] += 1
        try:
            tracks = extract_tracks(read_capture(path))
        except MdbError:
            counts["unreadable"] += 1
            continue
        for track in tracks:
            if track.n_frames < MIN_FRAMES:
                counts["short"] += 1
                continue
            digest = hashlib.sha256(track.samples.tobytes()).hexdigest()
            if digest in seen:
                counts["duplicate"] += 1
                continue
            seen.add(digest)
            name = str(path.relative_to(corpus)) + track.suffix
            kind = "pen" if path.suffix.lower() == ".svc" else "wrist"
            try:
                rows.append(analyse(name, kind, track.samples, track.rate))
            except InvalidInputError:
                counts["still"] += 1
    return rows, counts


def synthetic_rows() -> list[Row]:
    out = []
    for n, rate in ((600, 100.0), (3000, 200.0)):
        _, X = ellipse(n, rate=rate)
        out.append(analyse(f"ellipse n={n} @ {rate:g} Hz", "synthetic", X, rate))
    return out


def _f(x: float, digits: int = 2) -> str:
    return "n/a" if not np.isfinite(x) else f"{x:.{digits}f}"


def _ci(law_exponent: float, ci: tuple[float, float], digits: int = 2) -> str:
    return f"{_f(law_exponent, digits)} [{_f(ci[0], digits)}, {_f(ci[1], digits)}]"


def _median(values: list[float]) -> str:
    vals = [v for v in values if np.isfinite(v)]
    if not vals:
        return "n/a"
    return f"{statistics.median(vals):.2f} ({min(vals):.2f} to {max(vals):.2f})"


def _rate_r(row: Row, rate: float) -> float:
    return next(r.correlation.r for r in row.result.rates if r.rate == rate)


def render(rows: list[Row], counts: dict[str, int], seconds: float, command: str) -> str:
    wrist = [r for r in rows if r.kind == "wrist"]
    pen = [r for r in rows if r.kind == "pen"]
    synth = [r for r in rows if r.kind == "synthetic"]
    e600 = synth[0]
    lines = [
        "# The paper's results, recomputed",
        "",
        "Written by `scripts/reproduce_paper.py`; do not edit by hand. Method: `docs/analysis.md`.",
        "",
        f"- date: {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}",
        f"- command: `{command}`",
        f"- machine: {platform.platform()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}; run time {seconds:.0f} s",
        f"- corpus: {counts['files']} capture files; {counts['unreadable']} unreadable or "
        f"without a wrist (skipped), {counts['short']} tracks under {MIN_FRAMES} frames, "
        f"{counts['duplicate']} exact duplicates, {counts['still']} too still to fit; "
        f"{len(wrist)} wrist tracks and {len(pen)} handwriting pen traces analysed",
        "- estimators (defaults of `mdb analyze`): Savitzky-Golay derivatives (cubic, 0.1 s); "
        "curvature masked below 5 % of the median speed; Gaussian kernel density over the "
        "target times, bandwidth 2 mean spacings, mirrored at the ends; laws fitted by least "
        "squares in log-log space on samples above 10 % of the median speed and curvature; "
        "95 % intervals from the regression's standard error",
        "",
        "## Table 1: correlation of target density with curvature (Pearson r)",
        "",
        "| rho | paper | ellipse (600 @ 100 Hz) | wrist tracks, median (range) "
        "| handwriting, median (range) |",
        "|---|---|---|---|---|",
    ]
    for rate in PAPER_RATES:
        lines.append(
            f"| {rate:.0%} | {PAPER_R[rate]:.2f} | {_f(_rate_r(e600, rate))} "
            f"| {_median([_rate_r(r, rate) for r in wrist])} "
            f"| {_median([_rate_r(r, rate) for r in pen])} |"
        )
    lines += [
        "",
        "The same densities against `|x''|^(2/5)`, the shape DPPLA's optimum predicts "
        "(see the discussion):",
        "",
        "| rho | ellipse | wrist tracks, median (range) | handwriting, median (range) |",
        "|---|---|---|---|",
    ]
    for rate in PAPER_RATES:
        lines.append(
            f"| {rate:.0%} | {_f(e600.r_accel[rate])} "
            f"| {_median([r.r_accel[rate] for r in wrist])} "
            f"| {_median([r.r_accel[rate] for r in pen])} |"
        )
    lines += [
        "",
        "## Power laws",
        "",
        "beta: `v = k r^beta` on the samples; gamma: `v_T = k (1/D_s)^gamma` on the segments "
        "at rho = 85 %, with the default density (kernel, 2 spacings), a 1-spacing kernel, "
        "and the segment durations themselves (`spacing`).",
        "",
        "| | beta [95 % CI] | gamma [95 % CI] | gamma, 1-spacing kernel | gamma, spacing |",
        "|---|---|---|---|---|",
        f"| paper | ~1/3 (human drawing) | ~{PAPER_GAMMA} (ellipse) | | |",
    ]
    for r in synth:
        b, g = r.result.beta, r.result.gamma
        lines.append(
            f"| {r.name} | {_ci(b.exponent, b.ci, 3)} | {_ci(g.exponent, g.ci)} "
            f"| {_f(r.gamma_bw1)} | {_f(r.gamma_spacing)} |"
        )
    for label, group in (("wrist tracks, median", wrist), ("handwriting, median", pen)):
        lines.append(
            f"| {label} | {_median([r.result.beta.exponent for r in group])} "
            f"| {_median([r.result.gamma.exponent for r in group])} "
            f"| {_median([r.gamma_bw1 for r in group])} "
            f"| {_median([r.gamma_spacing for r in group])} |"
        )
    lines += [
        "",
        "## Per track",
        "",
        "| track | kind | frames | Hz | r 65 % | r 75 % | r 85 % | beta [95 % CI] "
        "| gamma 85 % [95 % CI] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        res = r.result
        b, g = res.beta, res.gamma
        rs = " | ".join(_f(_rate_r(r, rate)) for rate in PAPER_RATES)
        lines.append(
            f"| {r.name} | {r.kind} | {res.n_frames} | {res.rate_hz:g} | {rs} "
            f"| {_ci(b.exponent, b.ci, 3)} | {_ci(g.exponent, g.ci)} |"
        )
    lines += ["", DISCUSSION]
    return "\n".join(lines) + "\n"


DISCUSSION = """## Discussion: where and why the numbers differ

**Table 1 holds on the ellipse, not on real motion.** On the ellipse at constant phase speed the
density follows curvature closely at 65 and 85 % (r about 0.9, as the paper reports). On the
wrist tracks and the pen traces the correlation with curvature is near zero or slightly
negative at every rate. The reason is what DPPLA optimises. The squared error of a chord over
a segment of duration dt is about `|x''|^2 dt^5 / 120`, so for K targets the optimum spacing is
`dt ~ |x''|^(-2/5)`: targets crowd where *acceleration* is high, not where the path bends. On
the ellipse the two coincide: acceleration `w^2 R` and curvature both peak at the ends of the
major axis, and both are monotone functions of the position on the ellipse. In human motion
curvature peaks where the hand slows down to turn (the two-thirds law: `v ~ kappa^(-1/3)`),
acceleration there is moderate, and a few samples of very high curvature near stops dominate
Pearson's r. The second table shows the same densities against
`|x''|^(2/5)`. On real data that correlation is clearly positive: a median of about 0.9 on
the wrist tracks and about 0.55 on the pen traces. Stated as the paper states it, the claim
does not survive on this corpus. What holds is the claim about acceleration.

**The ellipse at 75 % is a quantisation artefact.** At rho = 1 - K/n a segment spans on average
`1 / (1 - rho)` samples: 2.9, 4 and 6.7 at 65, 75 and 85 %, whatever the sampling rate. At 75 %
with n = 600 the mean spacing is exactly 4 samples, and the optimum is 146 gaps of 4 and 3 of 5:
a flat density, because a 25 % step (3 or 5 samples) costs more than it saves. The density
variation the ellipse calls for (about 30 % from `|x''|^(2/5)`) then cannot show up. At 65 and
85 % the optimum mixes two or three gap lengths, and where they fall follows the curvature.

**gamma depends on the estimator as much as on the motion.** For the ellipse the continuum
argument above predicts about 2.5 (`v` ranges over a/b, `dt` over `(a/b)^(2/5)`). The kernel
density with a 2-spacing bandwidth flattens the density variation, which inflates gamma. The
raw segment durations are quantised to whole samples, and that noise in x biases the slope
towards 0. The three variants (1.8 to 3.8 at 85 %) bracket the continuum value, and they move
with the sampling of the ellipse. We could not reproduce the paper's 1.2: it is below all of
them at 85 %. Only the raw durations at 75 % give 1.2, and that rate is degenerate (see
above). The paper may define `D_s` differently; its text is not specific enough to tell.
On real motion gamma is *negative*, because fast movement has high acceleration
and gets dense targets, the opposite of the ellipse at constant phase speed. So the paper's
target law is a property of its ellipse, not a general one.

**beta.** The estimator recovers 1/3 exactly on the synthetic ellipse, and 0, 0.2 or 0.5 on
re-timed ones (tests). On the two handwriting traces beta is about 0.39 to 0.40. That is a
little above 1/3, the usual range for real drawing, which runs at a varying gain and includes
pen-up hovering (kept here). Wrist tracks of gait and sport give a median of 0.42 (0.28 to
0.84). They are not drawing movements, and the law is not expected to hold there.

**Caveats.** The intervals come from the regressions' standard errors, which treat the samples
(or segments) as independent. Neighbouring samples of a smoothed track are strongly correlated,
so the true uncertainty is several times wider, roughly by the square root of the number of
samples in a smoothing window. Only two handwriting traces are in the corpus, so the
handwriting medians are medians of two. The corpus holds gait, sport and calibration
recordings, not the drawing and reaching motions the paper used, and some files are
near-copies of one another (the tennis serve as C3D, CSV and with gaps; a rescaled CMU walk).
Only exact copies were removed.
"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default_corpus = os.environ.get("MDB_CORPUS", str(ROOT.parent / "shared/data/captures"))
    parser.add_argument("--corpus", type=Path, default=Path(default_corpus))
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "paper-results.md")
    args = parser.parse_args()
    if not args.corpus.is_dir():
        parser.error(f"no corpus at {args.corpus} (set MDB_CORPUS or pass --corpus)")
    t0 = time.perf_counter()
    synth = synthetic_rows()
    rows, counts = corpus_rows(args.corpus)
    seconds = time.perf_counter() - t0
    command = "python scripts/reproduce_paper.py " + " ".join(sys.argv[1:])
    args.out.write_text(render(synth + rows, counts, seconds, command.strip()))
    print(f"wrote {args.out} ({len(rows)} tracks, {seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
