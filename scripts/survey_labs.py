"""Survey: do real captures from other labs go in with default options?

Reads ``MANIFEST.tsv`` in a collection folder (a copy is kept as
``tests/data/survey/MANIFEST.tsv``; columns: ``path`` relative to the folder, absolute, or
under ``$MDB_CORPUS`` (the shared corpus), ``source``, ``licence``, ``right_wrist``: the
right-wrist label(s) a person reads in the file, ``A+B`` for a midpoint, ``-`` when the file
holds none), ingests every file into a temporary database of its own with default options,
and reports:

* the share of the files holding a right wrist that ingest, with the expected wrist chosen,
  in plausible units (the median wrist-to-shoulder distance 0.2-0.9 m where a shoulder is
  found, else a median body extent of 0.3-3 m; the 99th-percentile wrist speed under 20 m/s);
* each refusal's one-line error and each implausible file's numbers.

The collection stays outside the repository (a folder given as the argument; its manifest gives
sources and licences). Writes the table to stdout as Markdown; ``--docs`` also replaces the
section between the survey markers of ``docs/capture.md``.

    .venv/bin/python scripts/survey_labs.py FOLDER [--docs]
"""

from __future__ import annotations

import argparse
import csv
import tempfile
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from harness import ROOT, write_section
from mdb.capture import find_landmarks, read_capture
from mdb.ingest import IngestOptions, ingest
from mdb.store import Store


def plausible(path: Path, clip_samples: np.ndarray, rate: float) -> tuple[bool, str]:
    """Whether the stored wrist path is at human size and speed; and the numbers."""
    capture = read_capture(path)
    marks = find_landmarks(capture, "R")
    speed = np.linalg.norm(np.diff(clip_samples, axis=0), axis=1) * rate
    fast = float(np.percentile(speed, 99)) if speed.size else 0.0
    if marks.shoulder and marks.wrist:
        arm = capture.positions[:, list(marks.wrist.indices)].mean(axis=1)
        arm = arm - capture.positions[:, list(marks.shoulder.indices)].mean(axis=1)
        reach = float(np.nanmedian(np.linalg.norm(arm, axis=1)))
        ok = 0.2 <= reach <= 0.9 and fast < 20.0
        return ok, f"wrist-shoulder {reach:.2f} m, wrist speed p99 {fast:.1f} m/s"
    spread = np.nanmax(capture.positions, axis=1) - np.nanmin(capture.positions, axis=1)
    extent = float(np.nanmedian(np.linalg.norm(spread, axis=1)))
    ok = 0.3 <= extent <= 3.0 and fast < 20.0
    return ok, f"body extent {extent:.2f} m, wrist speed p99 {fast:.1f} m/s"


def survey(folder: Path) -> str:
    import os

    corpus = Path(os.environ.get("MDB_CORPUS", ROOT.parent / "shared" / "data" / "captures"))
    with (folder / "MANIFEST.tsv").open(newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    out = [
        f"Survey of {len(rows)} public captures from "
        f"{len({r['source'].split(' @')[0] for r in rows})} sources, default options "
        f"({datetime.now(UTC):%Y-%m-%d}, `scripts/survey_labs.py`):",
        "",
        "| file | format | expected right wrist | result |",
        "|---|---|---|---|",
    ]
    holding = good = 0
    with tempfile.TemporaryDirectory() as tmp:
        for k, row in enumerate(rows):
            store = Store(Path(tmp) / f"survey{k}.sqlite")  # one each: copies are not "unchanged"
            text = row["path"].replace("$MDB_CORPUS", str(corpus))
            path = Path(text) if Path(text).is_absolute() else folder / text
            expected = row["right_wrist"].strip()
            summary = ingest(store, [path], IngestOptions(workers=1))
            name = path.name
            has_wrist = expected != "-"
            holding += has_wrist
            if summary.failed:
                error = summary.failed[0].error.replace(str(path), name)
                verdict = "refused" if has_wrist else "refused (no right wrist: right)"
                result = f"{verdict}: `{error[:220]}`"
            elif not summary.tracks:
                result = "nothing stored"
            else:
                track = summary.tracks[0]
                chosen = "+".join(track.points)
                data = store.clip_data(track.clip)
                ok, numbers = plausible(path, data.samples[:, :3], data.clip.rate)
                fmt = data.clip.format
                if not has_wrist:
                    result = f"stored {chosen} where none was expected ({numbers})"
                elif chosen != expected:
                    result = f"WRONG point {chosen} ({track.found})"
                elif not ok:
                    result = f"implausible units: {numbers}"
                else:
                    good += 1
                    result = f"ok, {track.found} ({numbers})"
                out.append(f"| `{name}` | {fmt} | {expected} | {result} |")
                store.close()
                continue
            out.append(f"| `{name}` | {path.suffix.lower()[1:]} | {expected} | {result} |")
            store.close()
    share = 100.0 * good / holding if holding else 0.0
    out += [
        "",
        f"**{good} of {holding} files holding a right wrist ({share:.0f} %) ingest with default "
        f"options, the expected wrist and plausible units.**",
    ]
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "folder", type=Path, help="the collection (tests/data/survey/MANIFEST.tsv lists it)"
    )
    parser.add_argument("--docs", action="store_true", help="write the table into docs")
    args = parser.parse_args()
    table = survey(args.folder)
    print(table)
    if args.docs:
        write_section(ROOT / "docs" / "capture.md", "survey_labs", table)


if __name__ == "__main__":
    main()
