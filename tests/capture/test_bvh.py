"""BVH units from the OFFSETs, checked for plausibility; Xsens rest first frames; the compiled
forward kinematics against scipy (#16 item 2, #19 item 2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mdb.capture import UNIT_SCALE, read_capture
from mdb.capture.bvh import Joint, guess_bvh_units
from tests.capture.reference import bvh_reference

# name, parent, offset (cm, y up): a small humanoid in the Bandai-Namco layout (a root joint on
# the floor far from the hips, every joint with 6 channels).
SKELETON = [
    ("joint_Root", -1, (0.0, 0.0, 0.0)),
    ("Hips", 0, (0.8, 94.0, -452.2)),
    ("Spine", 1, (0.0, 15.7, 0.0)),
    ("Chest", 2, (0.0, 9.0, 0.0)),
    ("Neck", 3, (0.0, 16.4, 0.0)),
    ("Head", 4, (0.0, 6.5, 0.0)),
    ("Head_End", 5, (0.0, 18.0, 0.0)),
    ("Shoulder_R", 3, (-5.0, 13.0, 0.0)),
    ("UpperArm_R", 7, (-5.3, 0.0, 0.0)),
    ("LowerArm_R", 8, (-24.3, 0.0, 0.0)),
    ("Hand_R", 9, (-22.3, 0.0, 0.0)),
    ("Hand_R_End", 10, (-8.0, 0.0, 0.0)),
    ("UpperLeg_R", 1, (-9.0, -2.2, 0.0)),
    ("LowerLeg_R", 12, (0.0, -39.1, 0.0)),
    ("Foot_R", 13, (0.0, -41.0, 0.0)),
    ("Foot_R_End", 14, (0.0, -8.0, 10.0)),
]
SIX = "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"


def _write(path: Path, frames: np.ndarray, *, six: bool, frame_time: float = 1 / 60) -> None:
    """Write SKELETON with ``frames`` ``(n, n_channels)`` of motion."""
    lines = ["HIERARCHY"]
    depth: list[int] = []

    def close_to(parent: int) -> None:
        while depth and depth[-1] != parent:
            depth.pop()
            lines.append("  " * len(depth) + "}")

    for k, (name, parent, offset) in enumerate(SKELETON):
        close_to(parent)
        pad = "  " * len(depth)
        if name.endswith("_End"):
            lines.append(f"{pad}End Site")
        else:
            lines.append(f"{pad}{'ROOT' if parent < 0 else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {offset[0]} {offset[1]} {offset[2]}")
        if not name.endswith("_End"):
            channels = SIX if (six or parent < 0) else "CHANNELS 3 Zrotation Xrotation Yrotation"
            lines.append(f"{pad}  {channels}")
        depth.append(k)
    close_to(-2)
    lines += ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {frame_time}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in frames]
    path.write_text("\n".join(lines) + "\n")


def _joints() -> list[str]:
    return [name for name, _, _ in SKELETON if not name.endswith("_End")]


def _six_channel_motion(n: int, rng: np.random.Generator) -> np.ndarray:
    """Every joint: position channels equal to its OFFSET (as Bandai-Namco writes them), small
    rotations; the root walks 1 m/s."""
    rows = []
    offsets = {name: off for name, _, off in SKELETON}
    for f in range(n):
        row: list[float] = []
        for name in _joints():
            pos = list(offsets[name])
            angles = list(rng.normal(0, 10, 3))
            if name == "joint_Root":
                pos, angles = [0.0, 0.0, 100.0 * f / 60], [0.0, 0.0, 0.0]
            row += pos + angles
        rows.append(row)
    return np.array(rows)


def test_six_channels_units_from_offsets(tmp_path: Path) -> None:
    path = tmp_path / "bandai.bvh"
    _write(path, _six_channel_motion(30, np.random.default_rng(0)), six=True)
    capture = read_capture(path)
    assert capture.units == "cm"
    (note,) = [n for n in capture.notes if n.startswith("units guessed")]
    assert note.startswith("units guessed: cm (rest-pose height 1.")
    assert "peak hand speed" in note
    head = capture.positions[:, capture.labels.index("Head")]
    assert 1.0 < np.nanmax(head[:, 1]) < 2.0  # the head at human height, not at 140 m
    np.testing.assert_allclose(
        capture.positions, bvh_reference(path, UNIT_SCALE["cm"]).positions, atol=1e-9
    )


def test_units_guess_checked_by_hand_speed() -> None:
    joints = [
        Joint("Hips", -1, np.zeros(3)),
        Joint("Hand", 0, np.array([0.0, 50.0, 0.0])),
    ]
    # 50 units tall: inches (1.27 m) come closest to a human; a hand at 1500 units/s would
    # then move 38 m/s, so the next plausible unit is taken: cm (0.5 m, 15 m/s).
    raw = np.zeros((10, 2, 3))
    raw[:, 1, 0] = np.arange(10) * 15.0  # 15 units a frame at 100 Hz
    unit, note = guess_bvh_units(joints, raw, 100.0)
    assert unit == "cm"
    assert note == (
        "units guessed: cm (rest-pose height 0.50 m, peak hand speed 15.0 m/s; "
        "in would be implausible)"
    )
    unit, note = guess_bvh_units(joints, raw * 1e4, 100.0)
    assert note.endswith("implausible in every unit, pass units=)")


def test_xsens_rest_first_frame_dropped(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    motion = _six_channel_motion(20, rng)
    motion[0, :6] = [0.0, 0.0, -150.0, 0.0, 0.0, 0.0]  # frame 0: a T-pose 1.5 m away
    path = tmp_path / "xsens.bvh"
    _write(path, motion, six=True)
    capture = read_capture(path)
    assert capture.n_frames == 19
    dropped = [n for n in capture.notes if n.startswith("frame 0 dropped")]
    assert dropped and dropped[0].startswith("frame 0 dropped: a rest pose (the hands jump 1.")
    ref = bvh_reference(path, UNIT_SCALE[capture.units])
    np.testing.assert_allclose(capture.positions, ref.positions[1:], atol=1e-9)
    # A fast but continuous start is motion, not a rest pose.
    motion[0, :6] = [0.0, 0.0, -2.0, 0.0, 0.0, 0.0]
    _write(path, motion, six=True)
    assert read_capture(path).n_frames == 20


@pytest.mark.parametrize("seed", range(4))
def test_compiled_fk_equals_scipy(tmp_path: Path, seed: int) -> None:
    """Random rotations up to 180 degrees, three-channel joints: the compiled FK against the
    per-joint scipy FK of tests/capture/reference.py."""
    rng = np.random.default_rng(seed)
    n = 25
    cols = 6 + 3 * (len(_joints()) - 1)
    # any angles, moving smoothly (a random jump of every joint would look like a rest pose)
    motion = rng.uniform(-180, 180, size=cols) + np.cumsum(rng.normal(0, 2, (n, cols)), axis=0)
    motion[:, :3] = rng.normal(0, 50, size=3)
    path = tmp_path / "random.bvh"
    _write(path, motion, six=False)
    capture = read_capture(path, units="cm")
    ref = bvh_reference(path, UNIT_SCALE["cm"])
    np.testing.assert_allclose(capture.positions, ref.positions, rtol=0, atol=1e-9)


def test_line_ends_and_a_late_motion_header(tmp_path: Path) -> None:
    """The bytes path (LF, CRLF), the decoded-lines path (CR only) and a motion header after
    many blank lines read the same."""
    path = tmp_path / "plain.bvh"
    _write(path, _six_channel_motion(5, np.random.default_rng(2)), six=True)
    text = path.read_text()
    want = read_capture(path, units="cm").positions
    variants = {
        "crlf": text.replace("\n", "\r\n"),
        "cr": text.replace("\n", "\r"),
        "late": text.replace("MOTION\n", "MOTION\n" + "\n" * 20),
    }
    for name, variant in variants.items():
        other = tmp_path / f"{name}.bvh"
        other.write_bytes(variant.encode())
        np.testing.assert_array_equal(read_capture(other, units="cm").positions, want)
