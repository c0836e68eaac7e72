"""Join smoothness and tracking across joins of compositions of real captures (the tables in
docs/compose.md).

Usage: python scripts/eval_compose.py [--one] [--two] [--no-smm]
    (no table flag: all; ingests into temporary stores)

One wrist: examples/captures ingested with the right wrist (the default).
Two wrists: examples/captures and the corpus's CMU 131_02 (``$MDB_CORPUS``, default
``../shared/data/captures``) ingested with ``--effector both``.

For each composition: per join (and wrist) the velocity jump of the plain placed
concatenation and of the smoothed composition against the two clips' own 99th-percentile
frame-to-frame velocity change, and the peak jerk; then each composition, smoothed and plain,
played on the SMM arms (learned inverse, ``controller="knn"``, seed 0), with each arm's
tracking error within ``NEAR`` seconds of a join against its error elsewhere.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np

from mdb.compose import Composition, compose_items
from mdb.ingest import IngestOptions, ingest
from mdb.store import Store

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "captures"
CORPUS = Path(os.environ.get("MDB_CORPUS", ROOT.parent / "shared" / "data" / "captures"))
#: Seconds either side of a join that count as "across the join".
NEAR = 0.5

ONE = [
    ["131_01", "131_03"],
    ["131_03", "131_01"],
    ["tennis_serve", "gait"],
    ["gait", "tennis_serve"],
    ["131_01", "tennis_serve", "gait"],
    ["gait", "gait", "gait"],
    ["131_01", "like:131_01", "like:131_01"],
]
#: (items, rotate): two-wrist compositions (one vertical axis each: BVH y-up, C3D z-up).
TWO = [
    (["131_01", "131_03"], False),
    (["131_03", "131_01"], False),
    (["131_01", "131_02", "131_03"], False),
    (["131_01", "like:131_01", "like:131_01"], False),
    (["gait", "pig_motion"], False),
    (["gait", "pig_motion"], True),
    (["pig_motion", "gait", "pig_motion"], True),
    (["tennis_serve", "gait"], False),
    (["gait", "gait", "gait"], False),
]


def join_table(s: Store, combos: list[tuple[list[str], bool]]) -> None:
    """The path at the joins: plain concatenation against the C1 blend, per side."""
    print(
        "| items | join | wrist | gap (mm) | corner (m/s) | dv plain (m/s) | dv smoothed (m/s) "
        "| clips' p99 dv (m/s) | jerk plain | jerk smoothed | clips' p99 jerk (m/s^3) "
        "| window (s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    worst = 0.0
    for items, rotate in combos:
        comp = compose_items(s, items, rotate=rotate)
        for j in sorted((j for side in comp.sides for j in side.joins), key=lambda j: j.index):
            worst = max(worst, j.velocity_jump_after / j.clip_dv_p99)
            print(
                f"| {_label(items, rotate)} | {j.index} | {j.side} | {j.gap_after * 1000:.0f} "
                f"| {j.corner:.3f} | {j.velocity_jump_before:.3f} | {j.velocity_jump_after:.3f} "
                f"| {j.clip_dv_p99:.3f} | {j.jerk_before:.0f} | {j.jerk_after:.0f} "
                f"| {j.clip_jerk_p99:.0f} | {j.window[1] - j.window[0]:.3f}"
                f"{' (cap)' if j.capped else ''} |",
                flush=True,
            )
    print(f"\nlargest smoothed jump / clips' p99: {worst:.2f}\n")


def smm_table(s: Store, combos: list[tuple[list[str], bool]]) -> None:
    """Tracking RMS (mm) near the joins and elsewhere, per arm, smoothed vs plain."""
    from mdb.compose.figure import play_composition

    print(
        "| items | joins | smoothing | arm | scale | RMS near joins (mm) | RMS elsewhere (mm) "
        "| max near (mm) | max elsewhere (mm) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    held = {True: [0, 0], False: [0, 0]}  # arms whose RMS near joins <= elsewhere, of all
    for items, rotate in combos:
        for smooth in (True, False):
            comp = compose_items(s, items, smooth=smooth, rotate=rotate)
            result = play_composition(comp, controller="knn")
            for arm in result.arms:
                near = _near(comp, arm.times)
                err = arm.error * 1000
                rms_near, rms_else = (np.sqrt(np.mean(e**2)) for e in (err[near], err[~near]))
                held[smooth][0] += int(rms_near <= rms_else)
                held[smooth][1] += 1
                print(
                    f"| {_label(items, rotate)} | {len(comp.spans) - 1} "
                    f"| {'C1 blend' if smooth else 'none'} | {arm.side} "
                    f"| {arm.retargeting.scale:.3f} | {rms_near:.2f} | {rms_else:.2f} "
                    f"| {err[near].max():.2f} | {err[~near].max():.2f} |",
                    flush=True,
                )
    for smooth, (ok, n) in held.items():
        print(
            f"\n{'smoothed' if smooth else 'plain'}: RMS near joins <= RMS elsewhere "
            f"for {ok} of {n} arm playbacks",
            end="",
        )
    print("\n")


def _near(comp: Composition, times: np.ndarray) -> np.ndarray:
    near = np.zeros(len(times), bool)
    for start, _ in comp.spans[1:]:
        near |= np.abs(times - start) <= NEAR
    return near


def _label(items: list[str], rotate: bool) -> str:
    return " ".join(items) + (" (--rotate)" if rotate else "")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--one", action="store_true", help="one-wrist tables only")
    parser.add_argument("--two", action="store_true", help="two-wrist tables only")
    parser.add_argument("--no-smm", action="store_true", help="skip the playbacks")
    args = parser.parse_args()
    both = not (args.one or args.two)
    with tempfile.TemporaryDirectory() as tmp:
        if args.one or both:
            with Store(Path(tmp) / "one.sqlite") as s:
                ingest(s, [EXAMPLES], IngestOptions(workers=1))
                print("## One wrist (examples/captures, right wrist)\n")
                combos = [(items, False) for items in ONE]
                join_table(s, combos)
                if not args.no_smm:
                    smm_table(s, combos)
        if args.two or both:
            with Store(Path(tmp) / "two.sqlite") as s:
                paths = [EXAMPLES, CORPUS / "bvh11-cmu131" / "131_02.bvh"]
                ingest(s, paths, IngestOptions(workers=1, effector="both"))
                print("\n## Two wrists (--effector both)\n")
                join_table(s, TWO)
                if not args.no_smm:
                    smm_table(s, TWO)


if __name__ == "__main__":
    main()
