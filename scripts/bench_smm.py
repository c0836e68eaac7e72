"""Benchmark of the sensory-motor model on corpus wrist tracks (fixed seeds).

Each track is compressed at rate 0.85 by DPPLA and played on the right arm with the learned
(knn) and the exact-Jacobian (dls) controller, with the default inverse-dynamics feed-forward
and without it (the PID alone; not quite the code before 2026-12-12, whose reference led by
one control period); where along the tennis serve the error is; the knn controller with
several babbling sizes and neighbour counts; the hand-direction task on captures with a
finger marker; both arms of a two-wrist capture; the minimum-jerk profile; and the render
speed at 640x480. Prints Markdown tables, and the load average (the machine may be shared:
real-time factors are given per wall-clock and per CPU second).

    .venv/bin/python -W ignore scripts/bench_smm.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from harness import ROOT, load_average, machine, today
from mdb.capture import extract_tracks, read_capture
from mdb.dppla import approximate
from mdb.smm import ArmTrack, PlayResult, play_tracks
from mdb.smm.render import render

CORPUS = Path(
    os.environ.get(
        "MDB_CORPUS", Path(__file__).resolve().parents[2] / "shared" / "data" / "captures"
    )
)
SERVE = "kineticstoolkit/kinematics_tennis_serve.c3d"
CLIPS = [(SERVE, "z"), ("bvh11-cmu131/131_01.bvh", "y"), ("bvh11-cmu131/131_02.bvh", "y")]
#: captures with a finger marker beside the wrist: (file, up, wrist, hand)
HANDS = [
    (SERVE, "z", "RWRA+RWRB", "RFIN"),
    ("bvh11-cmu131/131_01.bvh", "y", "RightWrist", "RFingers"),
]


def _load(rel: str) -> Path | None:
    path = CORPUS / rel
    if path.is_file():
        return path
    hits = sorted(CORPUS.rglob(Path(rel).name))
    if not hits:
        print(f"skipping {rel}: not in the corpus")
        return None
    return hits[0]


def _cut(
    times: np.ndarray, columns: np.ndarray, rate: float, max_seconds: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first ``max_seconds`` of a track and its DPPLA targets at rate 0.85."""
    n = min(columns.shape[0], int(max_seconds * rate))
    samples = columns[:n]
    return np.arange(n) / rate, samples, approximate(samples, rate=0.85).indices


def tracks(max_seconds: float) -> list[tuple[str, str, ArmTrack]]:
    out = []
    for rel, up in CLIPS:
        path = _load(rel)
        if path is None:
            continue
        track = extract_tracks(read_capture(path), frame="world")[0]
        times, samples, frames = _cut(track.times, track.samples, track.rate, max_seconds)
        out.append((path.name, up, ArmTrack("r", times, samples, frames, name=path.name)))
    return out


def _row(*cells: object) -> None:
    print("| " + " | ".join(str(c) for c in cells) + " |")


def _rt(r: PlayResult) -> str:
    return f"{r.realtime_factor:.1f} | {r.cpu_realtime_factor:.1f}"


def _deg(r: PlayResult) -> str:
    e = r.hand_error
    return "-" if e is None else f"{np.degrees(e.mean()):.1f} | {np.degrees(e.max()):.1f}"


def main() -> None:  # noqa: C901, PLR0915 - one table after another
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="shorter clips, fewer settings")
    args = parser.parse_args()
    cache = Path(tempfile.mkdtemp(prefix="smm-bench-"))
    seconds = 4.0 if args.quick else 10.0
    clips = tracks(seconds)
    began = time.perf_counter()
    print(f"machine: {machine()}, {today()}, load average {load_average()}")

    print(
        "\n| clip | s | K | controller | dynamics | rms mm | max mm | rms capture mm |"
        " x real time (wall) | x real time (CPU) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    settings: list[tuple[str, str, dict[str, Any]]] = [
        ("knn", "inverse dynamics", {}),
        ("dls", "inverse dynamics", {}),
        ("knn", "inverse dynamics, soft gains", {"feedforward": True}),
        ("knn", "PID alone", {"inverse_dynamics": False}),
        ("dls", "PID alone", {"inverse_dynamics": False}),
    ]
    last = None
    for name, up, tr in clips:
        for ctl, label, opts in settings:
            play_tracks([tr], controller=ctl, up=up, cache_dir=cache, **opts)  # warm the cache
            r = play_tracks([tr], controller=ctl, up=up, cache_dir=cache, **opts)
            a = r.arms[0]
            _row(
                name,
                f"{r.duration:.1f}",
                a.targets.shape[0],
                ctl,
                label,
                f"{a.rms * 1e3:.3f}",
                f"{a.max * 1e3:.2f}",
                f"{a.rms_capture * 1e3:.2f}",
                _rt(r),
            )
            if not opts:
                last = r

    name, up, tr = clips[0]
    print(f"\n{name}: where the error is (the 0.5 s windows where the PID alone errs most, knn)")
    print(
        "\n| window s | wrist peak speed m/s | rms mm PID alone | max mm PID alone |"
        " rms mm inverse dynamics | max mm inverse dynamics |"
    )
    print("|---|---|---|---|---|---|")
    now = play_tracks([tr], up=up, cache_dir=cache)
    before = play_tracks([tr], up=up, cache_dir=cache, inverse_dynamics=False)
    a, b = now.arms[0], before.arms[0]
    speed = np.linalg.norm(np.gradient(a.desired, a.times, axis=0), axis=1)
    windows = []
    for t0 in np.arange(a.times[0], a.times[-1], 0.5):
        m = (a.times >= t0) & (a.times < t0 + 0.5)
        windows.append((float(np.sqrt(np.mean(b.error[m] ** 2))), t0, m))
    for _, t0, m in sorted(windows, key=lambda w: w[0], reverse=True)[:5]:
        _row(
            f"{t0:.1f}-{t0 + 0.5:.1f}",
            f"{speed[m].max():.2f}",
            f"{np.sqrt(np.mean(b.error[m] ** 2)) * 1e3:.2f}",
            f"{b.error[m].max() * 1e3:.2f}",
            f"{np.sqrt(np.mean(a.error[m] ** 2)) * 1e3:.2f}",
            f"{a.error[m].max() * 1e3:.2f}",
        )
    import mujoco

    from mdb.smm.model import find_arms, load_model

    model = load_model()
    arm = find_arms(model)["r"]
    limit = model.actuator_ctrlrange[arm.actuators, 1]
    for label, r in (("PID alone", before), ("inverse dynamics", now)):
        peak = np.abs(r.ctrl[:, arm.actuators]).max(axis=0)
        sat = (np.abs(r.ctrl[:, arm.actuators]) >= limit - 1e-9).mean(axis=0)
        print(
            f"\npeak |torque| {label} (N m, limit): "
            + ", ".join(
                f"{j[2:]} {p:.1f}/{lim:.0f} ({s * 100:.1f} % of ticks at the limit)"
                for j, p, lim, s in zip(arm.joints, peak, limit, sat, strict=True)
            )
        )
    del mujoco

    print(f"\nknn on {name}: babbling size and neighbours")
    print("\n| babbling | neighbours | rms mm | max mm | x real time (wall) | x real time (CPU) |")
    print("|---|---|---|---|---|---|")
    sizes = (2000, 8000) if args.quick else (2000, 4000, 8000, 16000)
    ks = (16, 32) if args.quick else (8, 16, 32, 64)
    for size in sizes:
        for k in ks:
            play_tracks([tr], babbling=size, neighbours=k, up=up, cache_dir=cache)
            r = play_tracks([tr], babbling=size, neighbours=k, up=up, cache_dir=cache)
            _row(size, k, f"{r.rms * 1e3:.3f}", f"{r.max * 1e3:.2f}", _rt(r))
    from mdb.smm.babbling import babble

    for size in sizes:
        t = time.perf_counter()
        babble(model, arm, n=size, seed=0)
        print(f"\nbabbling {size} samples (not cached): {time.perf_counter() - t:.2f} s")

    print("\nhand direction (first point the wrist, second the finger), right arm")
    print(
        "\n| capture | markers | controller | wrist rms mm | wrist rms mm without the hand |"
        " hand mean deg | hand max deg | neutral posture mean deg | x real time (wall) |"
        " x real time (CPU) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for rel, up_h, wrist, hand in HANDS:
        path = _load(rel)
        if path is None:
            continue
        track = extract_tracks(read_capture(path), markers=[wrist, hand])[0]
        times, cols, frames = _cut(track.times, track.samples, track.rate, seconds)
        for ctl in ("knn", "dls"):
            with_hand = ArmTrack("r", times, cols[:, :3], frames, hand=cols[:, 3:])
            r = play_tracks([with_hand], controller=ctl, up=up_h, cache_dir=cache)
            plain = play_tracks(
                [ArmTrack("r", times, cols[:, :3], frames)],
                controller=ctl,
                up=up_h,
                cache_dir=cache,
            )
            held = _neutral_angles(plain, r)
            _row(
                path.name,
                f"{wrist},{hand}",
                ctl,
                f"{r.rms * 1e3:.3f}",
                f"{plain.rms * 1e3:.3f}",
                _deg(r),
                f"{held.mean():.1f}",
                _rt(r),
            )

    print("\nboth arms (the capture's two wrists, one retargeting scale), knn")
    print("\n| capture | arm | rms mm | max mm | x real time (wall) | x real time (CPU) |")
    print("|---|---|---|---|---|---|")
    path = _load(SERVE)
    if path is not None:
        both = extract_tracks(read_capture(path), effector="both", frame="world")
        pair = []
        for tr_b, side in zip(both, ("r", "l"), strict=True):
            times, cols, frames = _cut(tr_b.times, tr_b.samples, tr_b.rate, seconds)
            pair.append(ArmTrack(side, times, cols, frames, name=f"{path.name}{tr_b.suffix}"))
        play_tracks(pair, cache_dir=cache)
        r = play_tracks(pair, cache_dir=cache)
        for a in r.arms:
            _row(path.name, a.name, f"{a.rms * 1e3:.3f}", f"{a.max * 1e3:.2f}", _rt(r))

    print(
        "\nprofiles: the 0.15 x 0.08 m, 1.5 s ellipse with 16 targets (tiny test arm, dls) and"
        f" {name} (knn)"
    )
    print("\n| path | profile | dynamics | rms mm | max mm | peak shoulder torque N m |")
    print("|---|---|---|---|---|---|")
    from mdb.datasets import ellipse

    et, ep = ellipse(150, rate=100.0)
    ex = np.column_stack([np.zeros(150), ep[:, 0], ep[:, 1]])
    ellipse_track = ArmTrack("r", et, ex, np.r_[np.arange(0, 150, 10), 149])
    tiny = (ROOT / "tests" / "smm" / "conftest.py").read_text()
    tiny_xml = tiny.split('TINY_ARM = """', 1)[1].split('"""', 1)[0]
    paths: list[tuple[str, ArmTrack, dict[str, Any]]] = [
        ("ellipse, 16 targets", ellipse_track, {"xml": tiny_xml, "controller": "dls"}),
        (name, tr, {"up": up}),
    ]
    for label, arm_track, opts in paths:
        for profile in ("linear", "minjerk"):
            for dyn in (True, False):
                r = play_tracks(
                    [arm_track], profile=profile, inverse_dynamics=dyn, cache_dir=cache, **opts
                )
                _row(
                    label,
                    profile,
                    "inverse dynamics" if dyn else "PID alone",
                    f"{r.rms * 1e3:.3f}",
                    f"{r.max * 1e3:.2f}",
                    f"{np.abs(r.ctrl[:, :3]).max():.1f}",
                )

    if last is not None:
        out = cache / "bench.mp4"
        stats = render(last, out)
        print(f"\nrender 640x480 MP4: {stats.frames} frames, {stats.fps:.1f} frames/s")
    print(
        f"\n{time.perf_counter() - began:.0f} s in all; load average at the end {os.getloadavg()}"
    )


def _neutral_angles(plain: PlayResult, with_hand: PlayResult) -> np.ndarray:
    """Degrees between the hand direction of ``plain``'s postures (forearm and wrist neutral)
    and the desired hand direction of ``with_hand``."""
    import mujoco

    from mdb.smm.model import find_arms, load_model

    model = load_model(plain.xml)
    arm = find_arms(model)["r"]
    data = mujoco.MjData(model)
    dirs = np.zeros((plain.qpos.shape[0], 3))
    for i, q in enumerate(plain.qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        dirs[i] = data.site_xpos[arm.hand] - data.site_xpos[arm.site]
    a = with_hand.arms[0]
    sim = np.column_stack([np.interp(a.times, plain.tick_times, dirs[:, c]) for c in range(3)])
    sim /= np.linalg.norm(sim, axis=1, keepdims=True)
    desired = a.hand_desired
    assert desired is not None
    return np.asarray(np.degrees(np.arccos(np.clip(np.sum(sim * desired, axis=1), -1, 1))))


if __name__ == "__main__":
    main()
