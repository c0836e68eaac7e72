"""Join smoothness of compositions of the sample captures (the table in docs/compose.md).

Usage: python scripts/eval_compose.py   (ingests examples/captures into a temporary store)
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from mdb.compose import compose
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


if __name__ == "__main__":
    main()
