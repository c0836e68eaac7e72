"""Real-size playback of body-frame clips: tracking error at the capture's size, reach, speed.

Ingests the bundled captures and the corpus' walks (CMU 131, the PyMO walk) with the default
options (body frame) into a temporary database, plays each clip's right wrist on one arm with
the learned inverse (knn) and the exact one (dls), over several babbling seeds and two control
rates, and writes the table into docs/smm.md (section ``eval_body``).

Errors are RMS and max of the distance between the simulated wrist and the desired path, in
millimetres at the capture's size (the arm's error divided by the retargeting scale).

    .venv/bin/python scripts/eval_body.py [--seeds 0 1 2] [--rates 100 200] [--no-write]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from harness import ROOT, stamp, table, write_section
from mdb.ingest import IngestOptions, ingest
from mdb.smm.player import ArmTrack, clip_tracks, play_tracks
from mdb.store import Store

CORPUS = Path(os.environ.get("MDB_CORPUS", ROOT.parent / "shared" / "data" / "captures"))
FILES = [
    ROOT / "examples" / "captures",
    CORPUS / "bvh11-cmu131" / "131_02.bvh",
    CORPUS / "PyMO" / "AV_8Walk_Meredith_HVHA_Rep1.bvh",
]


def first(track: ArmTrack, seconds: float) -> ArmTrack:
    """The first ``seconds`` of a track, its target frames cut to match (the last sample kept
    is a target)."""
    keep = track.times <= track.times[0] + seconds
    n = int(keep.sum())
    frames = None
    if track.target_frames is not None:
        f = track.target_frames[track.target_frames < n]
        frames = np.append(f, n - 1) if f[-1] != n - 1 else f
    return ArmTrack(
        track.side,
        track.times[keep],
        track.samples[keep],
        frames,
        shoulder=None if track.shoulder is None else track.shoulder[keep],
        name=track.name,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 200.0])
    parser.add_argument("--seconds", type=float, default=20.0, help="longest part played")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="mdb-eval-body-"))
    cache = work / "smm"
    rows = []
    with Store(work / "db.sqlite") as store:
        ingest(store, [f for f in FILES if f.exists()], IngestOptions(workers=1))
        clips = [c for c in store.clips() if c.frame == "body"]
        world = [c.name for c in store.clips() if c.frame != "body"]
        for clip in clips:
            (track,) = clip_tracks(store, clip.name, both=False)
            part = first(track, args.seconds)
            for rate in args.rates:
                for controller in ("knn", "dls"):
                    rms, mx, out, speed = [], [], [], []
                    for seed in args.seeds if controller == "knn" else args.seeds[:1]:
                        r = play_tracks(
                            [part],
                            controller=controller,
                            control_rate=rate,
                            seed=seed,
                            up="z",
                            cache_dir=cache,
                        )
                        a = r.arms[0]
                        err = a.error / a.retargeting.scale * 1000
                        rms.append(float(np.sqrt(np.mean(err**2))))
                        mx.append(float(err.max()))
                        out.append(a.unreachable_fraction)
                        speed.append(r.cpu_realtime_factor)
                    rows.append(
                        (
                            clip.name,
                            f"{part.times[-1] - part.times[0]:.1f}",
                            f"{a.retargeting.scale:.2f}",
                            f"{rate:g}",
                            controller,
                            f"{statistics.median(rms):.1f} ({min(rms):.1f}-{max(rms):.1f})",
                            f"{statistics.median(mx):.0f}",
                            f"{100 * max(out):.1f}",
                            f"{statistics.median(speed):.0f}",
                        )
                    )
                    print(*rows[-1], flush=True)
    text = "\n".join(
        [
            stamp(
                "python scripts/eval_body.py "
                + " ".join(
                    [
                        f"--seeds {' '.join(map(str, args.seeds))}",
                        f"--rates {' '.join(f'{r:g}' for r in args.rates)}",
                    ]
                )
            ),
            "",
            "Each body-frame clip's right wrist on one arm (at most the first "
            f"{args.seconds:g} s), linear profile, default options otherwise. Errors in mm at "
            "the capture's size (the arm's error / scale): median over the babbling seeds "
            "(range), max the median of the seeds' maxima; out of reach: the largest share "
            "of samples beyond the arm's reach; speed: simulated seconds per CPU second of "
            f"the loop. Clips kept in the room's frame (not played here): {', '.join(world)}.",
            "",
            table(
                [
                    "clip",
                    "s",
                    "scale",
                    "control Hz",
                    "inverse",
                    "RMS mm",
                    "max mm",
                    "out of reach %",
                    "x real time",
                ],
                rows,
            ),
        ]
    )
    print(text)
    if not args.no_write:
        write_section(ROOT / "docs" / "smm.md", "eval_body", text)


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"{time.perf_counter() - t0:.0f} s")
