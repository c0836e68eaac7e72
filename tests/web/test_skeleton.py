"""``/clips/{key}/skeleton.json``: joints and bones of skeleton captures, markers and landmark
segments of marker sets, in the clip's own frame (its wrist is the path), thinned, and from
the store when the capture file is gone or changed."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from mdb.ingest import IngestOptions, ingest
from mdb.store import Store
from tests.web.conftest import ROOT, validate

CLIPS = ["131_01", "131_03", "gait", "pig_motion", "tennis_serve"]


def points(body: dict, label: str) -> np.ndarray:
    """(m, 3) the positions of one label over the answer's frames (NaN where null)."""
    i = body["labels"].index(label)
    return np.array([f[i] if f[i] is not None else [np.nan] * 3 for f in body["frames"]])


def path_at(client, key: str, times: list[float]) -> np.ndarray:
    clip = client.get(f"/clips/{key}.json?max_samples=100000").json()
    t = np.array(clip["samples"]["times"])
    p = np.array(clip["samples"]["points"])
    return np.column_stack([np.interp(times, t, p[:, j]) for j in range(3)])


def wrist_label(body: dict) -> str:
    for label in ("RightWrist", "RWRI", "RWRA+RWRB", "Derrick:RWRA+Derrick:RWRB", "wrist"):
        if label in body["labels"]:
            return label
    raise AssertionError(body["labels"])


@pytest.mark.parametrize("name", CLIPS)
def test_skeleton_from_the_capture_in_the_clips_frame(client, schemas, name):
    r = client.get(f"/clips/{name}/skeleton.json")
    assert r.status_code == 200, r.text
    body = r.json()
    validate(body, schemas["skeleton"])
    assert body["source"] == "capture"
    n = len(body["labels"])
    assert all(0 <= i < n and 0 <= j < n and i != j for i, j in body["edges"])
    assert len(body["frames"]) == len(body["times"]) <= 300
    assert all(len(f) == n for f in body["frames"])
    clip = client.get(f"/clips/{name}.json?max_samples=2").json()
    assert body["times"][0] == pytest.approx(clip["start_time"])
    assert body["times"][-1] == pytest.approx(clip["start_time"] + clip["duration"])
    # the skeleton's wrist is the path at the same times: the same frame, the same place
    wrist = points(body, wrist_label(body))
    path = path_at(client, name, body["times"])
    off = np.linalg.norm(wrist - path, axis=1)
    assert np.nanmedian(off) < 0.002, np.nanmedian(off)


def test_a_skeleton_format_gives_its_bones(client):
    body = client.get("/clips/131_01/skeleton.json").json()
    assert "bvh" in body["note"] and "joints" in body["note"]
    labels = body["labels"]
    bones = {(labels[i], labels[j]) for i, j in body["edges"]}
    assert ("RightElbow", "RightWrist") in bones and ("Hips", "lowerback") in bones
    assert len(body["edges"]) == len(labels) - 1  # a tree: one parent per joint but the root
    assert body["frame"] == "body"
    # in the body frame the played shoulder is the origin
    shoulder = points(body, "RightShoulder")
    assert np.nanmax(np.abs(shoulder)) < 1e-4


def test_a_marker_set_gives_its_markers_and_landmark_segments(client):
    body = client.get("/clips/pig_motion/skeleton.json").json()
    labels = body["labels"]
    assert "c3d" in body["note"] and "markers" in body["note"]
    segments = {(labels[i], labels[j]) for i, j in body["edges"]}
    assert ("RSHO", "RELB") in segments and ("RELB", "RWRA+RWRB") in segments
    assert ("LSHO", "LELB") in segments and ("RSHO", "LSHO") in segments
    # the added wrist point is the mean of its two markers
    mid = points(body, "RWRA+RWRB")
    both = (points(body, "RWRA") + points(body, "RWRB")) / 2
    np.testing.assert_allclose(mid, both, atol=2e-5)


def test_a_room_frame_clip_gets_room_coordinates(client, web_db):
    body = client.get("/clips/gait/skeleton.json").json()
    assert body["frame"] == "world"
    with Store(web_db) as store:
        elbow = store.track_points("gait")["elbow"]
        clip = store.clip("gait")
    i = np.round((np.array(body["times"]) - clip.start_time) * clip.rate).astype(int)
    np.testing.assert_allclose(points(body, "RELB"), elbow[i], atol=1e-4, equal_nan=True)


@pytest.mark.parametrize("max_frames", [2, 10, 57])
def test_max_frames_thins(client, max_frames):
    body = client.get(f"/clips/tennis_serve/skeleton.json?max_frames={max_frames}").json()
    assert 2 <= len(body["times"]) <= max_frames
    assert np.all(np.diff(body["times"]) > 0)


@pytest.mark.parametrize("value", ["1", "0", "2001", "x", "2.5", "-3"])
def test_bad_max_frames_is_400(client, schemas, value):
    r = client.get(f"/clips/gait/skeleton.json?max_frames={value}")
    assert r.status_code == 400
    validate(r.json(), schemas["error"])


def test_unknown_clip_is_404(client):
    r = client.get("/clips/gaitt/skeleton.json")
    assert r.status_code == 404 and "did you mean" in r.json()["error"]


@pytest.fixture(scope="module")
def moved(tmp_path_factory):
    """A database of two captures whose files are then removed (pig_motion) and replaced by
    another capture (gait's file now holds pig_motion)."""
    folder = tmp_path_factory.mktemp("moved")
    for name in ("pig_motion.c3d", "gait.c3d"):
        shutil.copy(ROOT / "examples" / "captures" / name, folder / name)
    db = folder / "mdb.sqlite"
    with Store(db) as store:
        summary = ingest(store, [folder], IngestOptions(workers=1))
    assert not summary.failed
    (folder / "pig_motion.c3d").unlink()
    shutil.copy(ROOT / "examples" / "captures" / "pig_motion.c3d", folder / "gait.c3d")
    return db


@pytest.fixture(scope="module")
def moved_client(moved, web_static, tmp_path_factory):
    from starlette.testclient import TestClient

    from mdb.web.app import create_app

    app = create_app(moved, cache_dir=tmp_path_factory.mktemp("c"), static_dir=web_static)
    with TestClient(app, base_url="http://localhost") as c:
        yield c


def test_a_gone_file_falls_back_to_the_store(moved_client, moved, schemas):
    body = moved_client.get("/clips/pig_motion/skeleton.json?max_frames=2000").json()
    validate(body, schemas["skeleton"])
    assert body["source"] == "store"
    assert body["note"].startswith("the capture file is gone: the ")
    assert body["labels"] == ["other_shoulder", "shoulder", "elbow", "wrist", "hand"]
    assert [body["labels"][i] + "-" + body["labels"][j] for i, j in body["edges"]] == [
        "other_shoulder-shoulder",
        "shoulder-elbow",
        "elbow-wrist",
        "wrist-hand",
    ]
    with Store(moved) as store:
        data = store.clip_data("pig_motion")
        kept = store.track_points("pig_motion")
    # body frame: the shoulder is the origin, the wrist the samples, the elbow as kept
    np.testing.assert_allclose(points(body, "shoulder"), 0.0)
    np.testing.assert_allclose(points(body, "wrist"), data.samples[:, :3], atol=1e-5)
    np.testing.assert_allclose(points(body, "elbow"), kept["elbow"], atol=1e-5, equal_nan=True)
    # the other shoulder, brought into the body frame, lies on its y axis (left of the origin)
    other = points(body, "other_shoulder")
    ok = np.isfinite(other).all(axis=1)
    assert ok.mean() > 0.5
    assert np.all(other[ok, 1] > 0.1) and np.allclose(other[ok, 0], 0.0, atol=1e-6)


def test_a_changed_file_falls_back_to_the_store(moved_client):
    body = moved_client.get("/clips/gait/skeleton.json").json()
    assert body["source"] == "store"
    assert body["note"].startswith("the capture file no longer matches the clip ("), body["note"]
    assert body["frame"] == "world"
    assert body["labels"] == ["elbow", "wrist"]


def test_a_skeleton_is_kept_until_its_capture_file_changes(tmp_path):
    """The second answer comes from the service's memory; a capture file changed since is
    read again (here: removed, so the store's points are drawn)."""
    import shutil

    from starlette.testclient import TestClient

    from mdb.ingest import IngestOptions, ingest
    from mdb.store import Store
    from mdb.web.app import create_app
    from tests.web.conftest import ROOT

    shutil.copy(ROOT / "examples" / "captures" / "pig_motion.c3d", tmp_path / "pig.c3d")
    db = tmp_path / "mdb.sqlite"
    with Store(db) as store:
        ingest(store, [tmp_path / "pig.c3d"], IngestOptions(workers=1))
    app = create_app(db, cache_dir=tmp_path / "cache")
    with TestClient(app, base_url="http://127.0.0.1") as c:
        first = c.get("/clips/pig/skeleton.json").json()
        assert first["source"] == "capture"
        assert c.get("/clips/pig/skeleton.json").json() == first
        assert len(app.state.service._skeletons) == 1
        (tmp_path / "pig.c3d").unlink()
        assert c.get("/clips/pig/skeleton.json").json()["source"] == "store"
