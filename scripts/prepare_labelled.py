"""Assemble the labelled motion sets of ``scripts/eval_labelled.py`` from public git mirrors.

Each set is written to ``OUT/<set>/`` as capture files (BVH as published, or CSV converted
here), a ``labels.csv`` (``file,label``) and a ``MANIFEST.json`` (source, commit, licence,
how the labels were formed, markers to track). Nothing is written inside the repository.

    .venv/bin/python scripts/prepare_labelled.py --bandai GITDIR --dollar GITDIR \
        [--out ../data/retrieval]

``--bandai``: a git directory of BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset;
``--dollar``: one holding Wobbrock et al.'s $1 unistroke gesture logs under ``xml_logs/``
(e.g. ITT23/assignment-06-gesture-recognition-vairasza, which carries them unchanged).
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import subprocess
import xml.etree.ElementTree as ET
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np

BANDAI = "BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset"
#: $1 logs are screen pixels of an HP iPAQ Pocket PC (240 x 320 px, about 3.5 in diagonal):
#: about 0.22 mm a pixel; mdb's thresholds are in metres, so the size should be plausible.
MM_PER_PIXEL = 0.22
#: The irregular $1 samples are resampled to this rate (Hz) for the CSV reader.
DOLLAR_RATE = 100.0


def git(gitdir: Path, *args: str) -> bytes:
    return subprocess.run(
        ["git", f"--git-dir={gitdir}", *args], check=True, capture_output=True
    ).stdout


def head(gitdir: Path) -> str:
    return git(gitdir, "rev-parse", "HEAD").decode().strip()


def files(gitdir: Path, prefix: str) -> list[str]:
    args = ["ls-tree", "-r", "--name-only", "HEAD"] + ([prefix] if prefix else [])
    out = git(gitdir, *args).decode().splitlines()
    return sorted(out)


def write_set(root: Path, rows: Sequence[tuple[str, ...]], manifest: dict[str, object]) -> None:
    """``rows``: (file, label) or (file, label, group); each group is its own database."""
    with open(root / "labels.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["file", "label", "group"][: len(rows[0])])
        w.writerows(rows)
    (root / "MANIFEST.json").write_text(json.dumps(manifest, indent=2) + "\n")


def bandai(gitdir: Path, out: Path) -> None:
    commit = head(gitdir)
    pat = re.compile(
        r"dataset-(?P<d>[12])_(?P<content>[a-z-]+)_(?P<style>[a-z-]+)_(?P<n>\d+)\.bvh$"
    )
    # set 1: content label, one take per style; contents with a single style left out
    # set 2: content x style label, takes 1-5 (eval) and 6-10 (dev)
    groups: dict[str, dict[str, list[str]]] = defaultdict(lambda: defaultdict(list))
    for d in ("1", "2"):
        for path in files(gitdir, f"dataset/Bandai-Namco-Research-Motiondataset-{d}/data/"):
            m = pat.search(path)
            if m is None:
                continue
            key = m["content"] if d == "1" else f"{m['content']}/{m['style']}"
            groups[d][key].append(path)
    sets = {
        "bandai1": (
            groups["1"],
            slice(None),
            "content (walk, bow, kick, ...): its styles (up to 15) are the class members; "
            "contents with a single take left out",
        ),
        "bandai2": (
            groups["2"],
            slice(0, 5),
            "content x style (e.g. raise-up-both-hands/active): takes 001-005 of each",
        ),
        "bandai2-dev": (
            groups["2"],
            slice(5, 10),
            "content x style: takes 006-010 of each (development set)",
        ),
    }
    # bandai1's task (content across styles, one take per style) on set 2's development
    # takes: one database per take, so a query's relevant clips are its content's other styles
    by_content: dict[str, list[str]] = defaultdict(list)
    for key, paths in groups["2"].items():
        by_content[key.split("/")[0]].extend(sorted(paths)[5:10])
    sets["bandai1-dev"] = (
        by_content,
        slice(None),
        "content across styles, as bandai1, on set 2's takes 006-010 (development set): "
        "one database per take, its 7 styles the class members",
    )
    for name, (g, sl, how) in sets.items():
        root = out / name
        root.mkdir(parents=True, exist_ok=True)
        rows: list[tuple[str, ...]] = []
        for label, paths in sorted(g.items()):
            chosen = sorted(paths)[sl]
            if len(chosen) < 2:
                continue
            for p in chosen:
                dest = root / Path(p).name
                if not dest.exists():
                    dest.write_bytes(git(gitdir, "show", f"HEAD:{p}"))
                if name == "bandai1-dev":
                    rows.append((dest.name, label, "take" + dest.stem.rsplit("_", 1)[1]))
                else:
                    rows.append((dest.name, label))
        licence = "CC BY-NC 4.0 (dataset/Bandai-Namco-Research-Motiondataset-*/LICENSE)"
        write_set(
            root,
            rows,
            {
                "source": f"github:{BANDAI}",
                "commit": commit,
                "licence": licence,
                "labels": how,
                "markers": ["Hand_R"],
                "notes": "BVH, 30 fps; tracked at the right hand joint Hand_R "
                "(mdb has no wrist alias for it)",
            },
        )


def dollar(gitdir: Path, out: Path) -> None:
    commit = head(gitdir)
    sets = {"dollar": "medium", "dollar-dev": "fast"}
    paths = [p for p in files(gitdir, "") if "xml_logs/" in p and p.endswith(".xml")]
    for name, speed in sets.items():
        root = out / name
        root.mkdir(parents=True, exist_ok=True)
        rows = []
        for p in paths:
            parts = p.split("/")
            subject, sp, fname = parts[-3], parts[-2], parts[-1]
            if sp != speed or "pilot" in subject:
                continue
            gesture = re.sub(r"\d+\.xml$", "", fname)
            g = ET.fromstring(git(gitdir, "show", f"HEAD:{p}").decode("utf-8-sig"))
            pts = [
                (float(e.get("X", "nan")), float(e.get("Y", "nan")), float(e.get("T", "nan")))
                for e in g.iter("Point")
            ]
            A = np.array(pts)
            t = (A[:, 2] - A[0, 2]) / 1000.0
            keep = np.concatenate([[True], np.diff(t) > 0])
            t, xy = t[keep], A[keep, :2] * MM_PER_PIXEL
            xy[:, 1] = -xy[:, 1]  # screen y grows downwards
            grid = np.arange(0.0, t[-1] + 1e-9, 1.0 / DOLLAR_RATE)
            if len(grid) < 3:
                continue
            X = np.column_stack([np.interp(grid, t, xy[:, d]) for d in range(2)])
            dest = root / f"{subject}_{fname[:-4]}.csv"
            with open(dest, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(["time", "pen_x", "pen_y", "pen_z"])
                for ti, (x, y) in zip(grid, X, strict=True):
                    w.writerow([f"{ti:.3f}", f"{x:.3f}", f"{y:.3f}", "0"])
            rows.append((dest.name, gesture, subject))
        write_set(
            root,
            rows,
            {
                "source": "Wobbrock, Wilson and Li (2007), $1 unistroke gesture logs (xml_logs), "
                "as carried by github:ITT23/assignment-06-gesture-recognition-vairasza",
                "commit": commit,
                "licence": "none stated by the authors (published for research use); "
                "kept outside the repository",
                "labels": f"gesture (16 gestures, 10 takes each at speed '{speed}'), one "
                "database per subject (11 subjects s01-s11; writer-dependent retrieval as in "
                "the $1 paper)",
                "markers": ["pen"],
                "notes": f"stylus on a Pocket PC screen; pixels x {MM_PER_PIXEL} mm, y flipped, "
                f"resampled linearly to {DOLLAR_RATE:g} Hz from the logged times; "
                "written as CSV in mm",
            },
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bandai", type=Path)
    ap.add_argument("--dollar", type=Path)
    ap.add_argument(
        "--out", type=Path, default=Path(__file__).resolve().parents[2] / "data" / "retrieval"
    )
    a = ap.parse_args()
    if a.bandai:
        bandai(a.bandai, a.out)
    if a.dollar:
        dollar(a.dollar, a.out)


if __name__ == "__main__":
    main()
