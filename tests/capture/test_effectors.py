"""Track extraction on small synthetic captures: aliases, sides, gaps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mdb.capture import extract_tracks
from mdb.capture.base import Capture
from mdb.errors import InvalidInputError, TrackError


def _capture(labels: list[str], n: int = 50, rate: float = 100.0) -> Capture:
    t = np.arange(n) / rate
    pos = np.stack(
        [np.stack([np.sin(t + k), np.cos(t + k), t * k], axis=1) for k in range(len(labels))],
        axis=1,
    )
    return Capture(
        name="clip42",
        path=Path("clip42.c3d"),
        format="c3d",
        rate=rate,
        times=t,
        labels=tuple(labels),
        positions=pos,
        gaps=np.zeros((n, len(labels)), dtype=bool),
        units="m",
    )


def _with_gaps(cap: Capture, point: int, frames: slice) -> Capture:
    pos = cap.positions.copy()
    gaps = cap.gaps.copy()
    pos[frames, point] = np.nan
    gaps[frames, point] = True
    return Capture(**{**cap.__dict__, "positions": pos, "gaps": gaps})


def test_default_midpoint_with_prefix() -> None:
    cap = _capture(["Subject:LWRA", "Subject:RWRA", "Subject:RWRB", "Subject:RWRI"])
    (track,) = extract_tracks(cap)
    assert track.suffix == "" and track.points == ("Subject:RWRA+Subject:RWRB",)
    np.testing.assert_allclose(track.samples, cap.positions[:, 1:3].mean(axis=1))
    assert track.samples.shape == (50, 3) and not track.filled.any()


@pytest.mark.parametrize(
    ("labels", "expected"),
    [
        (["RWRI", "X"], "RWRI"),
        (["x", "R.Wrist.Rad", "R.Wrist.Ulna"], "R.Wrist.Rad+R.Wrist.Ulna"),
        (["Hips", "RightWrist", "RightHand"], "RightWrist"),
        (["mixamorig:Hips", "mixamorig:RightHand"], "mixamorig:RightHand"),
        (["a", "rhand"], "rhand"),
    ],
)
def test_aliases(labels: list[str], expected: str) -> None:
    (track,) = extract_tracks(_capture(labels))
    assert track.points == (expected,)


def test_both_left_and_single_point() -> None:
    cap = _capture(["LeftWrist", "RightWrist", "Head"])
    right, left = extract_tracks(cap, effector="both")
    assert (right.suffix, left.suffix) == (".R", ".L")
    assert (right.points, left.points) == (("RightWrist",), ("LeftWrist",))
    (only_left,) = extract_tracks(cap, effector="left")
    assert only_left.points == ("LeftWrist",)
    (pen,) = extract_tracks(_capture(["pen"]))
    assert pen.points == ("pen",)
    with pytest.raises(InvalidInputError):
        extract_tracks(cap, effector="middle")


def test_explicit_markers_stack_columns() -> None:
    cap = _capture(["A", "B", "C"])
    (track,) = extract_tracks(cap, markers=["c", "A"])
    assert track.points == ("C", "A") and track.samples.shape == (50, 6)
    np.testing.assert_allclose(track.samples[:, :3], cap.positions[:, 2])


def test_missing_marker_message() -> None:
    cap = _capture(["RWRA", "RWRB"] + [f"M{i}" for i in range(20)])
    with pytest.raises(TrackError) as info:
        extract_tracks(cap, markers=["RWRX"])
    assert str(info.value).startswith("no marker 'RWRX' in clip42.c3d; markers: RWRA, RWRB, M0")
    assert "(10 more)" in str(info.value)
    with pytest.raises(TrackError, match=r"no right wrist in clip42.c3d \(tried RWRA\+RWRB"):
        extract_tracks(_capture(["A", "B"]))


def test_short_gap_filled_with_pchip() -> None:
    cap = _with_gaps(_capture(["RWRI", "X"]), 0, slice(20, 25))  # 0.05 s
    (track,) = extract_tracks(cap, max_gap=0.1)
    assert track.n_frames == 50 and track.filled[20:25].all() and track.filled.sum() == 5
    truth = _capture(["RWRI", "X"]).positions[20:25, 0]
    np.testing.assert_allclose(track.samples[20:25], truth, atol=5e-4)  # PCHIP, 5 frames


def test_long_gap_splits_and_edges_trim() -> None:
    cap = _with_gaps(_capture(["RWRI", "X"]), 0, slice(20, 40))  # 0.2 s
    cap = _with_gaps(cap, 0, slice(0, 3))
    cap = _with_gaps(cap, 0, slice(48, 50))
    first, second = extract_tracks(cap, max_gap=0.1)
    assert (first.suffix, second.suffix) == (".part1", ".part2")
    assert (first.start_frame, first.n_frames) == (3, 17)
    assert (second.start_frame, second.n_frames) == (40, 8)
    np.testing.assert_allclose(second.times, cap.times[40:48])
    both = extract_tracks(_with_gaps(_capture(["RWRI", "LWRI"]), 0, slice(20, 40)), effector="both")
    assert [t.suffix for t in both] == [".R.part1", ".R.part2", ".L"]


def test_tiny_parts_dropped_and_all_gaps() -> None:
    cap = _with_gaps(_capture(["RWRI", "X"]), 0, slice(1, 49))  # leaves 1 frame each end
    with pytest.raises(TrackError, match="no usable frames of RWRI in clip42.c3d"):
        extract_tracks(cap)
    with pytest.raises(InvalidInputError):
        extract_tracks(cap, max_gap=-1.0)
