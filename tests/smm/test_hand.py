"""The hand-direction task: the forearm and wrist joints point the hand along a track's
wrist-to-hand direction; without a hand marker they hold a neutral posture."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from mdb.errors import InvalidInputError
from mdb.smm import ArmTrack, clip_tracks, play_tracks
from mdb.smm.errors import SmmError
from mdb.smm.report import result_dict
from tests.conftest import ROOT
from tests.smm.conftest import TINY_ARM


def _neutral_error(result, desired):
    """Angles (degrees) between the hand direction of ``result``'s postures and ``desired``."""
    import mujoco

    from mdb.smm.model import find_arms, load_model

    model = load_model(result.xml)
    arm = find_arms(model)["r"]
    data = mujoco.MjData(model)
    dirs = []
    for q in result.qpos:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        v = data.site_xpos[arm.hand] - data.site_xpos[arm.site]
        dirs.append(v / np.linalg.norm(v))
    dirs = np.array(dirs)
    t = result.arms[0].times
    sim = np.column_stack([np.interp(t, result.tick_times, dirs[:, c]) for c in range(3)])
    sim /= np.linalg.norm(sim, axis=1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(sim * desired, axis=1), -1.0, 1.0)))


@pytest.fixture(scope="module")
def synthetic():
    """Wrist and hand of the humanoid's own right arm moved by seeded sinusoids of all seven
    joints (2 s at 100 Hz): a hand direction the arm can reach."""
    import mujoco

    from mdb.smm.model import find_arms, load_model

    model = load_model()
    arm = find_arms(model)["r"]
    data = mujoco.MjData(model)
    t = np.arange(200) / 100.0
    w = 2 * np.pi / 1.5
    q = np.tile(arm.rest, (t.size, 1))
    q[:, 0] += 0.25 * np.sin(w * t)
    q[:, 1] += 0.1 * np.cos(w * t)
    q[:, 3] += 0.3 * np.sin(w * t + 1.0)
    q[:, 4] = 0.5 * np.sin(0.7 * w * t)
    q[:, 5] = 0.6 * np.sin(w * t + 0.3)
    q[:, 6] = 0.15 * np.sin(0.5 * w * t)
    wrist, hand = [], []
    for qi in q:
        data.qpos[arm.qpos] = qi
        mujoco.mj_kinematics(model, data)
        wrist.append(data.site_xpos[arm.site].copy())
        hand.append(data.site_xpos[arm.hand].copy())
    return t, np.array(wrist), np.array(hand)


def test_wrist_joints_track_a_known_hand_direction(synthetic, cache_dir):
    t, wrist, hand = synthetic
    track = ArmTrack("r", t, wrist, hand=hand)
    result = play_tracks([track], controller="dls", cache_dir=cache_dir)
    arm = result.arms[0]
    angle = np.degrees(arm.hand_error)
    expected = hand - wrist
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    np.testing.assert_allclose(arm.hand_desired, expected, atol=1e-9)  # rotation only: z-up
    assert angle.mean() < 2.0 and angle.max() < 10.0
    assert arm.rms < 1e-3  # the wrist task is not disturbed
    neutral = play_tracks([replace(track, hand=None)], controller="dls", cache_dir=cache_dir)
    assert neutral.arms[0].hand_error is None
    held = _neutral_error(neutral, arm.hand_desired)
    assert held.mean() > 10 * angle.mean()  # holding neutral misses the direction
    report = result_dict(result, "synthetic")
    assert report["hand_mean_deg"] == pytest.approx(angle.mean())
    assert report["arms"][0]["hand_max_deg"] == pytest.approx(angle.max())
    assert result_dict(neutral, "synthetic")["hand_mean_deg"] is None


def test_hand_track_needs_a_hand_site_and_a_distinct_marker(synthetic):
    t, wrist, hand = synthetic
    with pytest.raises(SmmError, match="no site r_hand"):
        play_tracks([ArmTrack("r", t, wrist, hand=hand)], xml=TINY_ARM, controller="dls")
    with pytest.raises(InvalidInputError, match="coincides with the wrist"):
        play_tracks([ArmTrack("r", t, wrist, hand=wrist)], controller="dls")
    with pytest.raises(InvalidInputError, match="hand marker needs finite"):
        play_tracks([ArmTrack("r", t, wrist, hand=hand[:10])], controller="dls")


def test_real_capture_with_a_finger_marker(tmp_path, cache_dir):
    """The tennis serve ingested as ``--marker RWRA+RWRB,RFIN``: the finger is the hand."""
    from mdb.ingest import IngestOptions, ingest
    from mdb.store import Store

    options = IngestOptions(markers=("RWRA+RWRB", "RFIN"), workers=1)
    with Store(tmp_path / "mdb.sqlite") as store:
        summary = ingest(store, [ROOT / "examples" / "captures" / "tennis_serve.c3d"], options)
        assert not summary.failed
        (name,) = store.names()
        (track,) = clip_tracks(store, name)
    assert track.hand is not None and track.samples.shape[1] == 3
    n = 450  # the first 9 s: the serve and the return
    frames = track.target_frames[track.target_frames < n - 1]
    track = replace(
        track,
        times=track.times[:n],
        samples=track.samples[:n],
        hand=track.hand[:n],
        target_frames=np.r_[frames, n - 1],
    )
    result = play_tracks([track], controller="dls", cache_dir=cache_dir)
    angle = np.degrees(result.arms[0].hand_error)
    held = _neutral_error(
        play_tracks([replace(track, hand=None)], controller="dls", cache_dir=cache_dir),
        result.arms[0].hand_desired,
    )
    # the wrist's ranges cannot reach every captured direction (retargeting keeps the
    # subject's path, not his forearm), but the task gets far closer than holding neutral
    assert angle.mean() < 0.6 * held.mean()
    assert result.rms < 1e-3
    report = result_dict(result, name)
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(report, json.loads((ROOT / "schemas" / "play.schema.json").read_text()))
    assert report["arms"][0]["hand_mean_deg"] == pytest.approx(angle.mean())
