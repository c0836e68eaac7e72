"""Join smoothness of compositions of the sample captures (the tables in docs/compose.md).

Usage: python scripts/eval_compose.py   (ingests examples/captures into a temporary store)

The first table measures the composed target paths at the joins; the second plays each
composition on the SMM arm (learned inverse) smoothed and as a plain translated
concatenation, and compares the wrist's tracking error within 0.5 s of the joins with its
error elsewhere.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from mdb.compose import compose
from mdb.compose.output import on_grid
from mdb.ingest import IngestOptions, ingest
from mdb.store import Store

ROOT = Path(__file__).resolve().parents[1]
COMBOS = [
    ["131_01", "131_03"],
    ["131_03", "131_01"],
    ["tennis_serve", "gait"],
    ["gait", "tennis_serve"],
    ["131_01", "tennis_serve", "gait"],
    ["gait", "gait", "gait"],
    ["131_01", "like:131_01", "like:131_01"],
]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp, Store(Path(tmp) / "mdb.sqlite") as s:
        ingest(s, [ROOT / "examples" / "captures"], IngestOptions(workers=1))
        print(
            "| items | join | corner (m/s) | dv plain (m/s) | dv smoothed (m/s) "
            "| clips' p99 dv (m/s) | jerk plain | jerk smoothed | clips' p99 jerk (m/s^3) "
            "| window (s) |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|")
        for items in COMBOS:
            comp = compose(s, items)
            for k, j in enumerate(comp.joins, 1):
                print(
                    f"| {' '.join(items)} | {k} | {j.corner:.3f} | {j.velocity_jump_before:.3f} "
                    f"| {j.velocity_jump_after:.3f} | {j.clip_dv_p99:.3f} | {j.jerk_before:.0f} "
                    f"| {j.jerk_after:.0f} | {j.clip_jerk_p99:.0f} "
                    f"| {j.window[1] - j.window[0]:.3f} |"
                )
        smm_table(s)


#: Seconds either side of a join that count as "across the join".
NEAR = 0.5


def smm_table(s: Store) -> None:
    """Tracking RMS (mm) near the joins and elsewhere, smoothed vs plain concatenation."""
    from mdb.smm import play

    print()
    print(
        "| items | joins | smoothing | RMS near joins (mm) | RMS elsewhere (mm) | max near (mm) |"
    )
    print("|---|---|---|---|---|---|")
    for items in COMBOS:
        for smooth in (True, False):
            comp = compose(s, items, smooth=smooth)
            times, samples, frames = on_grid(comp)
            arm = play(times, samples, target_frames=frames, controller="knn").arms[0]
            near = np.zeros(len(arm.times), bool)
            for j in comp.joins:
                near |= np.abs(arm.times - (times[0] + j.time)) <= NEAR
            err = arm.error * 1000
            print(
                f"| {' '.join(items)} | {len(comp.joins)} | {'C1 blend' if smooth else 'none'} "
                f"| {np.sqrt(np.mean(err[near] ** 2)):.2f} "
                f"| {np.sqrt(np.mean(err[~near] ** 2)):.2f} | {err[near].max():.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
