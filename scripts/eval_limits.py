"""Which limit binds on the tennis serve at real size: joint ranges, joint clamping, torques.

Ingests the bundled captures (default options, body frame), takes the serve's right wrist
(the first 20 s, as ``eval_body.py``) and prints, in mm at the capture's size:

* the floor the joint ranges set: per sample, the closest the wrist can come to the desired
  path with the position joints within their ranges (bounded least squares on the model's
  kinematics, warm-started from the previous sample's posture and, every 5th sample, from 6
  random postures), RMS and max, and that floor where the played arm errs by over 50 mm;
* the serve (and the CMU walks 131_01 and 131_03) played with the exact Jacobian (dls) and
  the learned inverse (knn, ``--seeds``) under variants of the model's torque limits, with
  and without joint clamping (``KinematicGains.clamp``).

    .venv/bin/python scripts/eval_limits.py [--seeds 0 1 2] [--no-floor] [--no-write]

writes the table into docs/smm.md (section ``eval_limits``, under "Which limit binds").
"""

from __future__ import annotations

import argparse
import re
import statistics
import tempfile
from pathlib import Path

import numpy as np
from eval_body import FILES, first

from harness import ROOT, stamp, table, write_section
from mdb.ingest import IngestOptions, ingest
from mdb.smm.controllers import KinematicGains
from mdb.smm.model import find_arms, humanoid_xml, load_model
from mdb.smm.player import ArmTrack, PlayResult, clip_tracks, play_tracks
from mdb.store import Store

CLIPS = ("tennis_serve", "131_01", "131_03")
#: the shoulder's limits before 2026-12-22: the same torque in both directions, N m
SYMMETRIC = {
    "shoulder_flex": (60.0, 60.0),
    "shoulder_abd": (55.0, 55.0),
    "shoulder_rot": (35.0, 35.0),
}
LARGE_MM = 50.0
#: the first seconds of each clip played, as eval_body.py
SECONDS = 20.0


def with_limits(xml: str, limits: dict[str, tuple[float, float]]) -> str:
    """The model with these ``{joint role: (negative, positive)}`` torque limits, N m, on
    both arms."""
    for role, (neg, pos) in limits.items():
        xml, n = re.subn(
            rf'(<motor name="[rl]_{role}" joint="[rl]_{role}" ctrlrange=)"[^"]*"',
            rf'\1"-{neg:g} {pos:g}"',
            xml,
        )
        assert n == 2, role
    return xml


def scaled(limits: dict[str, tuple[float, float]], k: float) -> dict[str, tuple[float, float]]:
    return {role: (k * a, k * b) for role, (a, b) in limits.items()} | {"elbow": (60 * k, 60 * k)}


def played(track: ArmTrack, controller: str, xml: str, clamp: bool, seed: int = 0) -> float:
    """RMS error (mm at the capture's size) of ``track`` played on the model ``xml``, with
    joint clamping on or off."""
    gains = KinematicGains(clamp=clamp)
    r = play_tracks([track], controller=controller, seed=seed, xml=xml, up="z", gains=gains)
    return rms_mm(r)


def rms_mm(r: PlayResult) -> float:
    a = r.arms[0]
    return float(np.sqrt(np.mean((a.error / a.retargeting.scale * 1000) ** 2)))


def floor(r: PlayResult) -> tuple[float, float, float]:
    """The joint ranges' floor on the played desired path: RMS, max, and median where the
    arm erred by over ``LARGE_MM`` (mm at the capture's size)."""
    import mujoco
    from scipy.optimize import least_squares

    a = r.arms[0]
    model = load_model(r.xml)
    data = mujoco.MjData(model)
    arm = find_arms(model)[a.side]
    cols = arm.qpos[arm.position]
    lo, hi = arm.lower[arm.position], arm.upper[arm.position]
    target = a.desired if a.reachable is None else a.reachable

    def wrist(q: np.ndarray) -> np.ndarray:
        data.qpos[arm.qpos] = arm.rest
        data.qpos[cols] = q
        mujoco.mj_kinematics(model, data)
        return np.array(data.site_xpos[arm.site])

    rng = np.random.default_rng(0)
    q = np.clip(arm.rest[arm.position], lo, hi)
    best = np.empty(len(target))
    for i, x in enumerate(target):
        starts = [q] + ([rng.uniform(lo, hi) for _ in range(6)] if i % 5 == 0 else [])
        fits = [least_squares(lambda v, x=x: wrist(v) - x, s, bounds=(lo, hi)) for s in starts]
        q = min(fits, key=lambda f: f.cost).x
        best[i] = np.linalg.norm(wrist(q) - x)
    best *= 1000 / a.retargeting.scale
    err = a.error / a.retargeting.scale * 1000
    large = float(np.median(best[err > LARGE_MM]))
    return float(np.sqrt(np.mean(best**2))), float(best.max()), large


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--no-floor", action="store_true")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="mdb-eval-limits-"))
    with Store(work / "db.sqlite") as store:
        ingest(store, [f for f in FILES if f.exists()], IngestOptions(workers=1))
        tracks = {c: first(clip_tracks(store, c, both=False)[0], SECONDS) for c in CLIPS}
    model = humanoid_xml()
    old = with_limits(model, SYMMETRIC)
    variants = [
        ("before: clipping, symmetric limits", old, False, True),
        ("clamping, symmetric limits", old, True, True),
        ("clipping, directional limits", model, False, True),
        ("**default**: clamping, directional limits", model, True, True),
        ("clamping, symmetric x1.5", with_limits(model, scaled(SYMMETRIC, 1.5)), True, False),
        ("clamping, symmetric x2", with_limits(model, scaled(SYMMETRIC, 2)), True, False),
        ("clamping, symmetric x3", with_limits(model, scaled(SYMMETRIC, 3)), True, False),
        ("clamping, symmetric x10", with_limits(model, scaled(SYMMETRIC, 10)), True, False),
        ("clamping, abduction 85/85", with_limits(old, {"shoulder_abd": (85, 85)}), True, False),
        ("clamping, adduction 110", with_limits(old, {"shoulder_abd": (110, 55)}), True, False),
        ("clamping, flexion 90/90", with_limits(old, {"shoulder_flex": (90, 90)}), True, False),
        ("clamping, rotation 70/70", with_limits(old, {"shoulder_rot": (70, 70)}), True, False),
        ("clamping, elbow 90/90", with_limits(old, {"elbow": (90, 90)}), True, False),
    ]
    header = ["variant", *(f"{c} {i}" for c in CLIPS for i in ("dls", "knn"))]
    rows = []
    for name, xml, clamp, walks in variants:
        cells = [name]
        for clip in CLIPS if walks else CLIPS[:1]:
            dls = played(tracks[clip], "dls", xml, clamp)
            knn = [played(tracks[clip], "knn", xml, clamp, s) for s in args.seeds]
            spread = f"{statistics.median(knn):.1f} ({min(knn):.1f}-{max(knn):.1f})"
            cells += [f"{dls:.1f}", spread]
        rows.append(cells + [""] * (len(header) - len(cells)))
        print(" | ".join(rows[-1]), flush=True)
    seeds = " ".join(str(s) for s in args.seeds)
    text = [
        stamp(f"python scripts/eval_limits.py --seeds {seeds}"),
        "",
        "The serve's right wrist (the first 20 s) and the CMU walks', RMS in mm at the "
        'capture\'s size; knn the median over the babbling seeds (range). "symmetric": '
        "the shoulder's limits before 2026-12-22 (60/55/35 N m both ways), scaled with the "
        'elbow\'s 60 N m; "directional": the model\'s (docs/smm.md, "Model").',
        "",
        table(header, rows),
    ]
    if not args.no_floor:
        r = play_tracks([tracks["tennis_serve"]], controller="dls", up="z")
        f_rms, f_max, f_large = floor(r)
        text += [
            "",
            f"The joint ranges' floor on the serve's desired path: RMS {f_rms:.1f} mm, max "
            f"{f_max:.0f} mm; median {f_large:.1f} mm where the played arm (dls) erred by over "
            f"{LARGE_MM:.0f} mm.",
        ]
    print("\n".join(text))
    if not args.no_write:
        write_section(ROOT / "docs" / "smm.md", "eval_limits", "\n".join(text))


if __name__ == "__main__":
    main()
