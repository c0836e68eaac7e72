"""mdb's readers against independent readers on public test files, as a table in
docs/capture.md (#21 item 1).

Each C3D is read by mdb (crash-isolated), by ezc3d and by the ``c3d`` package (each in a child
process: some files crash a reader); each BVH is compared with a plain scipy forward
kinematics, each TRC and CSV with ``np.genfromtxt`` (``tests/capture/reference.py`` holds the
reference readings and the classification). Every disagreement is classified; one that no rule
explains is marked UNEXPLAINED. The folders are the corpus and suites fetched from public
repositories whose licences keep them out of the repository (ezc3d's test files are GPL-3).

    .venv/bin/python scripts/diff_readers.py [--source NAME=FOLDER ...] [--no-write]
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import datetime
import os
import sys
from collections import Counter
from collections.abc import Callable
from pathlib import Path

from harness import ROOT, write_section
from mdb.capture import UNIT_SCALE, read_capture_isolated
from mdb.capture.base import Capture
from mdb.errors import CaptureError

# The independent readers are the tests' own (tests/capture/reference.py): the script runs the
# same comparison on suites that cannot be committed, so it imports them from the checkout.
sys.path.insert(0, str(ROOT))
from tests.capture.reference import (  # noqa: E402
    Reference,
    bvh_reference,
    c3d_reference,
    classify,
    csv_reference,
    ezc3d_reference,
    trc_reference,
)

CORPUS = ROOT.parent / "shared" / "data" / "captures"
#: Fetched test suites, in the folder ``$MDB_EXTERNAL`` (default: ``data/`` beside the checkout);
#: a folder that is absent is skipped with a line.
EXTERNAL = Path(os.environ.get("MDB_EXTERNAL", ROOT.parent / "data"))
SOURCES = {
    "corpus (BTKData, kineticstoolkit, CMU, PyMO, bvh-python)": CORPUS,
    "pyomeca/ezc3d-testFiles @ e40a8f8e (GPL-3, not copied)": EXTERNAL / "ezc3d-testFiles",
    "pyomeca/pyomeca tests/data @ 3594512b (Apache-2.0)": EXTERNAL / "pyomeca+pyomeca",
    "Bandai-Namco-Research-Motiondataset @ 74ead3ba (CC BY-NC-ND, 21 files, not copied)": (
        EXTERNAL / "bandai"
    ),
}
SUFFIXES = (".c3d", ".bvh", ".trc", ".csv")

#: mdb refusals of files another reader reads, by a fragment of mdb's message.
REFUSAL_REASONS = {
    "header claims": "header claims more frames than present: read the frames present "
    "(fixed in c3d.py)",
    "holds only model outputs": "only model outputs (angles, forces...): no marker to read",
    "holds no 3D points": "no 3D points (analog or rotation data only)",
}


def _in_child(func: Callable[..., Reference], *args: object) -> Reference | str:
    """``func(*args)`` in a child process; the error text when it fails or crashes."""
    with cf.ProcessPoolExecutor(1) as pool:
        try:
            return pool.submit(func, *args).result(timeout=120)
        except cf.process.BrokenProcessPool:
            return "crashed"
        except Exception as exc:  # noqa: BLE001  (any reader failure is a table entry)
            text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            return f"{type(exc).__name__}: {text[:70]}"


def _shape(ref: Reference | str) -> str:
    if isinstance(ref, str):
        return f"refuses ({ref})"
    return f"{ref.positions.shape[1]} points x {ref.positions.shape[0]} frames"


def _verdict(capture: Capture | str, ref: Reference | str) -> tuple[str, ...] | None:
    """Tags of the differences, () for agreement, None where the reference refused."""
    if isinstance(ref, str) or isinstance(capture, str):
        return None
    return classify(capture, ref)


def compare_c3d(path: Path) -> tuple[str, str, str, str]:
    """``(mdb, ezc3d, c3d package, classification)`` of one C3D."""
    try:
        capture: Capture | str = read_capture_isolated(path)
    except CaptureError as exc:
        capture = str(exc).split(": ", 1)[-1]
    ez = _in_child(ezc3d_reference, path)
    pc = _in_child(c3d_reference, path)
    mdb_text = (
        f"refuses: {capture[:90]}"
        if isinstance(capture, str)
        else f"{capture.n_points} points x {capture.n_frames} frames"
    )
    ez_tags, pc_tags = _verdict(capture, ez), _verdict(capture, pc)
    ez_text = _shape(ez) if ez_tags is None else (", ".join(ez_tags) or "agrees")
    pc_text = _shape(pc) if pc_tags is None else (", ".join(pc_tags) or "agrees")
    if isinstance(capture, str):
        readers = [r for r in (ez, pc) if not isinstance(r, str) and r.positions.shape[1]]
        if not readers:
            verdict = "refused by every reader"
        else:
            reason = next((v for k, v in REFUSAL_REASONS.items() if k in capture), None)
            if reason is None and not isinstance(ez, str):
                verdict = "UNEXPLAINED: mdb refuses what ezc3d reads"
            elif reason is None:
                verdict = "ezc3d refuses it; only the c3d package reads it (mdb follows ezc3d)"
            else:
                verdict = reason
    elif ez_tags is not None:
        known = {"model outputs dropped", "0 0 0 read as gaps"}
        verdict = (
            "agree"
            if not ez_tags
            else ("classified: " + ", ".join(ez_tags))
            if set(ez_tags) <= known
            else "UNEXPLAINED: " + ", ".join(ez_tags)
        )
        if pc_tags is not None and pc_tags != ez_tags:
            verdict += "; the c3d package differs from both (ezc3d and mdb agree)"
    elif pc_tags is not None:
        verdict = "agree (ezc3d refuses; the c3d package)" if not pc_tags else "UNEXPLAINED"
    else:  # classified like tests/capture/test_differential.py's C3D_UNREFERENCED
        verdict = (
            "no reference: mdb's numpy reader reads what neither ezc3d nor the c3d package reads"
        )
    return mdb_text, ez_text, pc_text, verdict


def compare_text(path: Path) -> tuple[str, str, str, str]:
    """``(mdb, reference, "", classification)`` of one BVH, TRC or CSV."""
    try:
        capture = read_capture_isolated(path)
    except CaptureError as exc:
        return f"refuses: {str(exc).split(': ', 1)[-1][:90]}", "", "", "refused"
    suffix = path.suffix.lower()
    scale = UNIT_SCALE[capture.units]
    func = {".bvh": bvh_reference, ".trc": trc_reference, ".csv": csv_reference}[suffix]
    ref = _in_child(func, path, scale)
    mdb_text = f"{capture.n_points} points x {capture.n_frames} frames, {capture.units}"
    if isinstance(ref, str):
        return mdb_text, f"refuses ({ref})", "", "reference cannot read it"
    dropped = ref.positions.shape[0] - capture.n_frames
    if suffix == ".bvh" and dropped == 1:
        ref = Reference(ref.reader, ref.labels, ref.positions[1:], ref.rate)
    tags = classify(capture, ref)
    return mdb_text, ", ".join(tags) or "agrees", "", "agree" if not tags else "UNEXPLAINED"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", action="append", default=[], help="NAME=FOLDER")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    sources = dict(SOURCES)
    for item in args.source:
        name, _, folder = item.partition("=")
        sources[name] = Path(folder)
    summary: list[str] = []
    details: list[str] = []
    for name, folder in sources.items():
        if not folder.is_dir():
            summary.append(f"| {name} | missing here | | | |")
            continue
        files = sorted(p for p in folder.rglob("*") if p.suffix.lower() in SUFFIXES)
        counts: Counter[str] = Counter()
        for path in files:
            if path.suffix.lower() == ".c3d":
                mdb_text, ref_text, pc_text, verdict = compare_c3d(path)
            else:
                mdb_text, ref_text, pc_text, verdict = compare_text(path)
            kind = verdict.split(":")[0].split(" (")[0]
            counts[
                "agree"
                if kind == "agree"
                else "UNEXPLAINED"
                if kind == "UNEXPLAINED"
                else "refused"
                if "refuse" in kind
                else "classified"
            ] += 1
            print(f"{path.name}: {verdict}", flush=True)
            if verdict != "agree":
                rel = path.relative_to(folder).as_posix()
                details.append(
                    f"| {name.split(' ')[0]} | `{rel}` | {mdb_text} | {ref_text} | {pc_text} | "
                    f"{verdict} |"
                )
        summary.append(
            f"| {name} | {len(files)} | {counts['agree']} | {counts['classified']} | "
            f"{counts['refused']} | {counts['UNEXPLAINED']} |"
        )
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d")
    out = [
        "## Differential table: mdb against independent readers",
        "",
        f"Generated by `scripts/diff_readers.py` on {now}. C3D: ezc3d and the `c3d` package "
        "(PyPI) read each file in a child process; positions are compared by label in metres "
        "(agreement: within float32 rounding of the largest coordinate), with gaps, frame "
        "counts, labels and rate. BVH: a per-joint scipy forward kinematics; TRC, CSV: "
        "`np.genfromtxt` of the same columns (`tests/capture/reference.py`). "
        "The corpus rows are also a test (`tests/capture/test_differential.py`), which fails on "
        "a difference not classified there.",
        "",
        "| source | files | agree | classified differences | refused | unexplained |",
        "|---|---:|---:|---:|---:|---:|",
        *summary,
        "",
        "Classified: *model outputs dropped* (Plug-in-Gait angles, forces, moments, powers "
        "listed in `POINT:ANGLES`... are not positions); *0 0 0 read as gaps* (the C3D "
        "convention that a point exactly at the origin is missing; ezc3d returns the zeros).",
        "",
        "| source | file | mdb | ezc3d (or reference) | c3d package | classification |",
        "|---|---|---|---|---|---|",
        *details,
    ]
    text = "\n".join(out)
    print(text)
    if not args.no_write:
        write_section(ROOT / "docs" / "capture.md", "differential", text)


if __name__ == "__main__":
    main()
