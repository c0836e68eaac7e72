"""Join smoothness and tracking across joins of compositions of real captures (the tables in
docs/compose.md).

Usage: python scripts/eval_compose.py [--one] [--two] [--no-smm] [--solo] [--seeds 0,1,2]
    [--dls] (no table flag: all; ingests into temporary stores)

One wrist: examples/captures ingested with the right wrist (the default).
Two wrists: examples/captures and the corpus's CMU 131_02 (``$MDB_CORPUS``, default
``../shared/data/captures``) ingested with ``--effector both``.

For each composition: per join (and wrist) the velocity jump of the plain placed
concatenation and of the smoothed composition against the two clips' own 99th-percentile
frame-to-frame velocity change, and the peak jerk; then each composition, smoothed and plain,
played on the SMM arms (learned inverse, ``controller="knn"``, seed 0), with each arm's
tracking error within ``NEAR`` seconds of a join against its error elsewhere.

``--solo`` prints, instead, what the join itself costs: each piece of each composition is
also played alone (its own placed targets, on the same frames, with the composition's
retargeting, so the same scale and place in the workspace), every piece after the first
with a warm start: up to ``LEAD`` seconds of its own first motion point-reflected about its
first target before it (C1, so the arm arrives moving as the clip moves, not from rest; cut
where it would leave the arm's workspace ball). The error within ``NEAR`` s of each join in
the composition, against the solo plays' error over the same stretches of the same clips,
is what the join adds; away from the joins and the blend windows the two play the same
path, so their difference there is the playback's own noise (the learned inverse's
experience differs). ``--seeds`` adds the comparison for several babbling seeds of the knn
controller, ``--dls`` with the exact-Jacobian controller (smoothed compositions only).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from mdb.compose import Composition, Piece, compose_items
from mdb.compose.core import compose_pieces
from mdb.compose.items import resolve
from mdb.ingest import IngestOptions, ingest
from mdb.items import parse_item
from mdb.store import Store
from mdb.targets import excerpt, path_at

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "captures"
CORPUS = Path(os.environ.get("MDB_CORPUS", ROOT.parent / "shared" / "data" / "captures"))
#: Seconds either side of a join that count as "across the join".
NEAR = 0.5
#: Seconds of a piece's own first motion, point-reflected, played before it alone (less
#: where the reflection would leave the arm's workspace ball).
LEAD = 0.5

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
        "| items | join | wrist | uncut gap (mm) | cut (s) | gap (mm) | corner (m/s) "
        "| dv plain (m/s) | dv smoothed (m/s) "
        "| clips' p99 dv (m/s) | jerk plain | jerk smoothed | clips' p99 jerk (m/s^3) "
        "| window (s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    worst = 0.0
    for items, rotate in combos:
        comp = compose_items(s, [parse_item(i) for i in items], rotate=rotate)
        for j in sorted((j for side in comp.sides for j in side.joins), key=lambda j: j.index):
            worst = max(worst, j.velocity_jump_after / j.clip_dv_p99)
            print(
                f"| {_label(items, rotate)} | {j.index} | {j.side} | {j.gap_whole * 1000:.0f} "
                f"| {j.trim_before:.2f} + {j.trim_after:.2f} | {j.gap_after * 1000:.0f} "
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
            comp = compose_items(s, [parse_item(i) for i in items], smooth=smooth, rotate=rotate)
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


@dataclass(frozen=True)
class Joined:
    """One arm's playback of a composition and of its pieces alone, on the composition's
    samples: ``times`` ``(n,)`` s, ``composed`` and ``alone`` ``(n,)`` errors in mm."""

    side: str
    scale: float
    times: np.ndarray
    composed: np.ndarray
    alone: np.ndarray


def play_joined(
    s: Store, items: list[str], rotate: bool, *, smooth: bool = True, **options: Any
) -> tuple[Composition, list[Joined]]:
    """Play a composition, and each of its pieces alone with the composition's retargeting
    (options of :func:`mdb.smm.play_tracks`)."""
    from mdb.compose.figure import play_composition
    from mdb.smm import ArmTrack, player
    from mdb.smm.model import find_arms, humanoid_xml, load_model

    comp = compose_items(s, [parse_item(i) for i in items], smooth=smooth, rotate=rotate)
    plain = compose_items(s, [parse_item(i) for i in items], smooth=False, rotate=rotate)
    result = play_composition(comp, **options)
    fixed = [a.retargeting for a in result.arms]
    arms = find_arms(load_model(humanoid_xml()))
    alone = [np.full(len(a.times), np.nan) for a in result.arms]
    names = set(s.names())
    for k, (start, end) in enumerate(comp.spans):
        pieces = _placed_piece(s, plain, items[k], k, names)
        tracks = []
        for i, side in enumerate(comp.sides):
            t, c = pieces[side.side]
            if k:  # a warm start: the piece's own first motion, point-reflected, before it,
                # cut where it would leave the arm's workspace ball
                ball = arms[side.side.lower()]
                n = int(np.sum(t[1:] - t[0] <= LEAD + 1e-9))
                back = 2 * c[0] - c[1 : n + 1]
                out = np.linalg.norm(fixed[i].apply(back) - ball.centre, axis=1) > ball.radius
                n = int(np.argmax(out)) if out.any() else n
                t = np.concatenate([2 * t[0] - t[n:0:-1], t])
                c = np.concatenate([back[:n][::-1], c])
            frames = np.rint(t * comp.rate).astype(np.int64)
            keep = np.concatenate([[True], np.diff(frames) > 0])
            frames, c = frames[keep], c[keep]
            grid = np.arange(frames[0], frames[-1] + 1, dtype=np.float64) / comp.rate
            tracks.append(
                ArmTrack(
                    side.side.lower(),
                    grid,
                    path_at(grid[frames - frames[0]], c, grid),
                    frames - frames[0],
                )
            )
        solo = player.play_tracks(tracks, up=comp.up, retargeting=fixed, **options)
        for i, (arm, arm_alone) in enumerate(zip(result.arms, solo.arms, strict=True)):
            last = k == len(comp.spans) - 1  # the grid may end a fraction of a frame late
            mine = ((arm.times <= end + 1e-9) | last) & ((arm.times > start + 1e-9) if k else True)
            alone[i][mine] = np.interp(arm.times[mine], arm_alone.times, arm_alone.error * 1000)
    return comp, [
        Joined(a.side, a.retargeting.scale, a.times, a.error * 1000, e)
        for a, e in zip(result.arms, alone, strict=True)
    ]


def _trimmed(piece: Piece, head: float, tail: float) -> Piece:
    """The piece less ``head`` seconds at its start and ``tail`` at its end (both wrists)."""
    if not (head or tail):
        return piece
    partner = piece.partner
    clocks = [piece.times] + ([partner.times] if partner is not None else [])
    start = max(float(t[0]) for t in clocks) + head  # the span both wrists cover, cut
    end = min(float(t[-1]) for t in clocks) - tail
    t, c = excerpt(piece.times, piece.coords, start, end)
    if partner is not None:
        partner = replace(partner, **excerpt(partner.times, partner.coords, start, end)._asdict())
    return replace(piece, times=t, coords=c, partner=partner)


def _placed_piece(
    s: Store, plain: Composition, item: str, k: int, names: set[str]
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Piece ``k`` of the plain composition as placed, per side: ``(K,)`` s, ``(K, 3)`` m,
    with the first target the plain chain drops (the placement's rigid motion, fitted on the
    rest of the piece, applied to the piece's own first target)."""
    start, end = plain.spans[k]
    piece = resolve(s, parse_item(item), names=names)
    joins = {j.index: j for j in plain.joins}  # the cuts are the same on every side
    head = joins[k].trim_after if k in joins else 0.0
    tail = joins[k + 1].trim_before if k + 1 in joins else 0.0
    own = compose_pieces([_trimmed(piece, head, tail)], smooth=False, up=plain.up)
    src, dst, out = [], [], {}
    for side in plain.sides:
        t, c = side.times, side.coords
        mine = (t <= end + 1e-9) & ((t > start + 1e-9) if k else True)
        ot, oc = own.side(side.side).times, own.side(side.side).coords
        if k:
            src.append(oc[1:])
        else:
            src.append(oc)
        dst.append(c[mine])
        out[side.side] = (t[mine], c[mine], oc[0])
        assert np.allclose(ot[-len(t[mine]) :] + start, t[mine]), (item, k)
    a, b = np.concatenate(src), np.concatenate(dst)
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rot = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    fit = float(np.max(np.linalg.norm((a - ca) @ rot.T + cb - b, axis=1)))
    assert fit < 1e-6, f"{item}: piece {k} is not a rigid placement ({fit} m)"
    placed = {}
    for label, (t, c, first) in out.items():
        if k:
            t = np.concatenate([[start], t])
            c = np.concatenate([((first - ca) @ rot.T + cb)[None], c])
        placed[label] = (t, c)
    return placed


def solo_table(s: Store, combos: list[tuple[list[str], bool]]) -> None:
    """Per join and arm: the error within ``NEAR`` s of the join, composed against the
    pieces played alone over the same stretches (knn, seed 0), smoothed and plain; then
    per arm over all joins, with the composed and alone plays' difference away from the
    joins and every blend window, where both play the same path (the playback's own noise)."""
    rows: list[str] = []
    summary: list[str] = []
    costs: dict[bool, list[float]] = {True: [], False: []}
    noise: list[float] = []
    for items, rotate in combos:
        for smooth in (True, False):
            comp, joined = play_joined(s, items, rotate, smooth=smooth, controller="knn")
            label = f"| {_label(items, rotate)} "
            how = "C1 blend" if smooth else "none"
            for j in joined:
                for index, (start, _) in enumerate(comp.spans[1:], start=1):
                    w = np.abs(j.times - start) <= NEAR
                    c, a = _rms(j.composed[w]), _rms(j.alone[w])
                    costs[smooth].append(c - a)
                    rows.append(
                        f"{label}| {index} | {how} | {j.side} | {c:.3f} | {a:.3f} "
                        f"| {c - a:+.3f} | {j.composed[w].max():.2f} | {j.alone[w].max():.2f} |"
                    )
                near = _near(comp, j.times)
                c, a = _rms(j.composed[near]), _rms(j.alone[near])
                away = ~near & ~_windows(comp, j.times)
                diff = _rms(j.composed[away]) - _rms(j.alone[away])
                if smooth:
                    noise.append(abs(diff))
                summary.append(
                    f"{label}| {how} | {j.side} | {j.scale:.3f} | {c:.3f} | {a:.3f} "
                    f"| {c - a:+.3f} | {_rms(j.composed[~near]):.3f} | {diff:+.3f} |"
                )
    print(
        "| items | join | smoothing | arm | RMS near, composed (mm) | RMS near, alone (mm) "
        "| join cost (mm) | max near, composed (mm) | max near, alone (mm) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    print(
        "\n| items | smoothing | arm | scale | RMS near, composed | RMS near, alone "
        "| join cost | RMS elsewhere, composed | composed - alone, away from joins and windows |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    print("\n".join(summary))
    for smooth, cs in costs.items():
        arr = np.array(cs)
        print(
            f"\n{'smoothed' if smooth else 'plain'}: join cost <= 0 at {int(np.sum(arr <= 0))} "
            f"of {arr.size} joins (arm by arm), <= 0.01 mm at {int(np.sum(arr <= 0.01))}, "
            f"median {np.median(arr):+.3f} mm, largest {arr.max():+.3f} mm",
            end="",
        )
    print(
        f"\nsmoothed: |composed - alone| away from the joins and windows up to "
        f"{max(noise):.3f} mm (median {np.median(noise):.3f})\n"
    )


def seeds_table(s: Store, combos: list[tuple[list[str], bool]], runs: list[dict[str, Any]]) -> None:
    """Smoothed compositions, per arm and run (controller, seed): RMS near joins minus RMS
    elsewhere in the composition, and the join cost (RMS near, composed minus alone)."""
    names = [
        f"{r['controller']}" + (f" seed {r['seed']}" if r["controller"] == "knn" else "")
        for r in runs
    ]
    print("| items | arm | " + " | ".join(names) + " |")
    print("|---|---|" + "---|" * len(runs))
    cells: dict[tuple[str, str], list[str]] = {}
    signs: list[list[tuple[float, float]]] = [[] for _ in runs]
    for items, rotate in combos:
        for r, run in enumerate(runs):
            comp, joined = play_joined(s, items, rotate, **run)
            for j in joined:
                near = _near(comp, j.times)
                gap = _rms(j.composed[near]) - _rms(j.composed[~near])
                cost = _rms(j.composed[near]) - _rms(j.alone[near])
                signs[r].append((gap, cost))
                cells.setdefault((_label(items, rotate), j.side), []).append(
                    f"{gap:+.3f} / {cost:+.3f}"
                )
    for (label, side), row in cells.items():
        print(f"| {label} | {side} | " + " | ".join(row) + " |")
    for name, got in zip(names, signs, strict=True):
        arr = np.array(got)
        print(
            f"\n{name}: near <= elsewhere for {int(np.sum(arr[:, 0] <= 0))} of {len(arr)}, "
            f"join cost <= 0 for {int(np.sum(arr[:, 1] <= 0))}, <= 0.01 mm for "
            f"{int(np.sum(arr[:, 1] <= 0.01))}, largest cost {arr[:, 1].max():+.3f} mm",
            end="",
        )
    print("\n")


def _windows(comp: Composition, times: np.ndarray) -> np.ndarray:
    """Times inside any side's blend window."""
    inside = np.zeros(len(times), bool)
    for side in comp.sides:
        for j in side.joins:
            inside |= (times >= j.window[0] - 1e-9) & (times <= j.window[1] + 1e-9)
    return inside


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e**2)))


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
    parser.add_argument(
        "--solo", action="store_true", help="only the join cost: pieces played alone"
    )
    parser.add_argument(
        "--seeds", default="", help="(implies --solo) knn babbling seeds to compare, e.g. 0,1,2"
    )
    parser.add_argument(
        "--dls", action="store_true", help="(implies --solo) also the dls controller"
    )
    args = parser.parse_args()
    both = not (args.one or args.two)
    runs: list[dict[str, Any]] = [
        {"controller": "knn", "seed": int(x)} for x in args.seeds.split(",") if x.strip()
    ] + ([{"controller": "dls"}] if args.dls else [])

    def tables(s: Store, combos: list[tuple[list[str], bool]]) -> None:
        if args.solo or runs:
            solo_table(s, combos)
            if runs:
                seeds_table(s, combos, runs)
            return
        join_table(s, combos)
        if not args.no_smm:
            smm_table(s, combos)

    with tempfile.TemporaryDirectory() as tmp:
        if args.one or both:
            with Store(Path(tmp) / "one.sqlite") as s:
                ingest(s, [EXAMPLES], IngestOptions(workers=1))
                print("## One wrist (examples/captures, right wrist)\n")
                tables(s, [(items, False) for items in ONE])
        if args.two or both:
            with Store(Path(tmp) / "two.sqlite") as s:
                paths = [EXAMPLES, CORPUS / "bvh11-cmu131" / "131_02.bvh"]
                ingest(s, paths, IngestOptions(workers=1, effector="both"))
                print("\n## Two wrists (--effector both)\n")
                tables(s, TWO)


if __name__ == "__main__":
    main()
