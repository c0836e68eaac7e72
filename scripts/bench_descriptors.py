"""Descriptor speed: ``track_descriptors`` with the segment windows batched
(``describe_windows``) against one ``describe`` call per window, as ingest did before.

The tracks are what ingest describes: each file's end-effector tracks, DPPLA-compressed with
the ingest's default options, from the bundled ``examples/captures`` and, where the corpus is
present (``--corpus``, default ``../shared/data/captures``), the 11 wrist-bearing C3D files of
issue 19 (:data:`bench_ingest.WRIST_C3D`). For each track and each options variant, one
process times the whole ``track_descriptors`` (the clip descriptor, the windows, the
segments) both ways, median of ``--repeats`` runs after a warm-up, and checks that the two
give the same vectors bit for bit. Writes a section of ``docs/benchmarks.md``.

    .venv/bin/python scripts/bench_descriptors.py [--corpus PATH] [--repeats 30] [--no-write]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from bench_ingest import WRIST_C3D
from numpy.typing import NDArray

from harness import BENCHMARKS, ROOT, median, repeat, stamp, table, write_section
from mdb.capture import extract_tracks, read_capture
from mdb.errors import MdbError
from mdb.ingest import IngestOptions
from mdb.retrieval.descriptors import (
    DescriptorOptions,
    describe,
    describe_clip,
    segments,
    track_descriptors,
)
from mdb.targets import target_times

VARIANTS = {
    "defaults (what ingest stores)": DescriptorOptions(),
    "rotation + scale": DescriptorOptions(rotation=True, scale=True, size_weight=0.1),
}


def per_window(
    times: NDArray[np.float64], coords: NDArray[np.float64], options: DescriptorOptions
) -> list[NDArray[np.float32]]:
    """``track_descriptors``'s vectors as it computed them before: one ``describe`` each."""
    out = [describe_clip(times, coords, options)[0]]
    for s in segments(times):
        sl = slice(s.first, s.last + 1)
        out.append(describe(times[sl], coords[sl], options))
    return out


def tracks(files: list[Path]) -> list[tuple[str, NDArray[np.float64], NDArray[np.float64]]]:
    """Every track of ``files`` as ingest describes it: (file name, target times, targets)."""
    options = IngestOptions()
    out = []
    for path in files:
        try:
            found = extract_tracks(read_capture(path))
        except MdbError:
            continue  # FunctionalWalk: no wrist in any frame
        for tr in found:
            a = options.approximate(tr.samples)
            out.append((path.name, target_times(float(tr.times[0]), a.indices, tr.rate), a.points))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--corpus", type=Path, default=ROOT.parent / "shared" / "data" / "captures")
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    examples = sorted(
        p for p in (ROOT / "examples" / "captures").iterdir() if p.suffix in (".c3d", ".bvh")
    )
    sets = {"examples/captures": tracks(examples)}
    if args.corpus.is_dir():
        sets["issue 19's wrist C3D files"] = tracks([args.corpus / rel for rel in WRIST_C3D])

    rows = []
    same = True
    for set_name, found in sets.items():
        for variant, options in VARIANTS.items():
            old_s = new_s = 0.0
            windows = targets = 0
            for _, t, X in found:
                new = [d.vector for d in track_descriptors(t, X, options)]
                old = per_window(t, X, options)
                same &= all(np.array_equal(a, b) for a, b in zip(new, old, strict=True))
                old_s += median(repeat(lambda: per_window(t, X, options), runs=args.repeats))  # noqa: B023
                new_s += median(
                    repeat(lambda: track_descriptors(t, X, options), runs=args.repeats)  # noqa: B023
                )
                windows += len(new) - 1
                targets += len(t)
            rows.append(
                (
                    set_name,
                    variant,
                    len(found),
                    f"{targets:,}",
                    f"{windows:,}",
                    f"{1e3 * old_s:.2f}",
                    f"{1e3 * new_s:.2f}",
                    f"{old_s / new_s:.1f}x",
                )
            )

    command = f".venv/bin/python scripts/bench_descriptors.py --repeats {args.repeats}"
    text = "\n".join(
        [
            "## Descriptors (`scripts/bench_descriptors.py`)",
            "",
            stamp(command),
            "",
            "`track_descriptors` on every track ingest stores from each set (DPPLA with the "
            "ingest's defaults), the clip descriptor and all segment windows: *per window* is "
            "one `describe` call per window (what ingest did before), *batched* the windows "
            "through `describe_windows` at once. Milliseconds summed over the set's tracks, "
            f"each the median of {args.repeats} runs after a warm-up, in one process.",
            "",
            table(
                [
                    "set",
                    "options",
                    "tracks",
                    "targets",
                    "segment windows",
                    "per window, ms",
                    "batched, ms",
                    "per window / batched",
                ],
                rows,
            ),
            "",
            f"The batched vectors equal the per-window ones bit for bit on every track: {same}.",
        ]
    )
    print(text)
    if not same:
        raise SystemExit("the batched descriptors differ from describe's")
    if not args.no_write:
        write_section(BENCHMARKS, "bench_descriptors", text)


if __name__ == "__main__":
    main()
