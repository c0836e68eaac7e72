"""Benchmark of the sensory-motor model on corpus wrist tracks (fixed seeds).

Each track is compressed at rate 0.85 by DPPLA and played on the right arm with the learned
(knn) and the exact-Jacobian (dls) controller; then the knn controller with several
babbling sizes and neighbour counts, and the render speed at 640x480. Prints Markdown tables.

    .venv/bin/python scripts/bench_smm.py [--quick]
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from mdb.capture import extract_tracks, read_capture
from mdb.dppla import approximate
from mdb.smm import ArmTrack, play_tracks
from mdb.smm.render import render

CORPUS = Path(__file__).resolve().parents[2] / "shared" / "data" / "captures"
CLIPS = [
    ("kineticstoolkit/kinematics_tennis_serve.c3d", "z"),
    ("bvh11-cmu131/131_01.bvh", "y"),
    ("bvh11-cmu131/131_02.bvh", "y"),
    ("BTKData/C3DSamples/others/Gait_PiG.c3d", "z"),
]


def tracks(max_seconds: float) -> list[tuple[str, str, ArmTrack]]:
    out = []
    for rel, up in CLIPS:
        path = CORPUS / rel
        if not path.is_file():
            hits = sorted(CORPUS.rglob(Path(rel).name))
            if not hits:
                print(f"skipping {rel}: not in the corpus")
                continue
            path = hits[0]
        track = extract_tracks(read_capture(path))[0]
        n = min(track.samples.shape[0], int(max_seconds * track.rate))
        samples = track.samples[:n]
        times = np.arange(n) / track.rate
        approx = approximate(samples, rate=0.85)
        out.append((path.name, up, ArmTrack("r", times, samples, approx.indices, name=path.name)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="shorter clips, fewer settings")
    args = parser.parse_args()
    cache = Path(tempfile.mkdtemp(prefix="smm-bench-"))
    seconds = 4.0 if args.quick else 10.0
    clips = tracks(seconds)
    print(
        f"machine: {platform.node()} {platform.processor() or platform.machine()}, "
        f"python {platform.python_version()}, date {time.strftime('%Y-%m-%d')}"
    )
    print("\n| clip | s | K | controller | rms mm | max mm | rms capture mm | x real time |")
    print("|---|---|---|---|---|---|---|---|")
    last = None
    for name, up, tr in clips:
        for ctl in ("knn", "dls"):
            play_tracks([tr], controller=ctl, up=up, cache_dir=cache)  # warm the cache
            r = play_tracks([tr], controller=ctl, up=up, cache_dir=cache)
            a = r.arms[0]
            print(
                f"| {name} | {r.duration:.1f} | {a.targets.shape[0]} | {ctl} | "
                f"{a.rms * 1e3:.3f} | {a.max * 1e3:.2f} | {a.rms_capture * 1e3:.2f} | "
                f"{r.realtime_factor:.1f} |"
            )
            last = r
    name, up, tr = clips[0]
    print(f"\nknn on {name}: babbling size and neighbours")
    print("\n| babbling | neighbours | rms mm | max mm | x real time |")
    print("|---|---|---|---|---|")
    sizes = (2000, 8000) if args.quick else (2000, 4000, 8000, 16000)
    ks = (16, 32) if args.quick else (8, 16, 32, 64)
    for size in sizes:
        for k in ks:
            r = play_tracks([tr], babbling=size, neighbours=k, up=up, cache_dir=cache)
            r = play_tracks([tr], babbling=size, neighbours=k, up=up, cache_dir=cache)
            print(
                f"| {size} | {k} | {r.rms * 1e3:.3f} | {r.max * 1e3:.2f} | "
                f"{r.realtime_factor:.1f} |"
            )
    if last is not None:
        out = cache / "bench.mp4"
        stats = render(last, out)
        print(f"\nrender 640x480 MP4: {stats.frames} frames, {stats.fps:.1f} frames/s")


if __name__ == "__main__":
    main()
