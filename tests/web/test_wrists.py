"""Both wrists of a two-wrist clip: ``partner`` of ``/clips/{key}.json`` is the other wrist at
the same times, in this clip's frame (body frame: shifted by the other shoulder)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from mdb.ingest import IngestOptions, ingest
from mdb.store import Store
from tests.web.conftest import ROOT, validate


@pytest.fixture(scope="module")
def both_client(tmp_path_factory, web_static):
    from starlette.testclient import TestClient

    from mdb.web.app import create_app

    folder = tmp_path_factory.mktemp("both")
    for name in ("pig_motion.c3d", "gait.c3d"):
        shutil.copy(ROOT / "examples" / "captures" / name, folder / name)
    db = folder / "mdb.sqlite"
    with Store(db) as store:
        summary = ingest(store, [folder], IngestOptions(workers=1, effector="both"))
    assert not summary.failed
    app = create_app(db, cache_dir=folder / "cache", static_dir=web_static)
    with TestClient(app, base_url="http://localhost") as c:
        yield c


def as_array(rows):
    return np.array([r if r is not None else [np.nan] * 3 for r in rows])


@pytest.mark.parametrize("name, other", [("pig_motion.R", "pig_motion.L"), ("gait.L", "gait.R")])
def test_the_other_wrist_is_given(both_client, schemas, name, other):
    body = both_client.get(f"/clips/{name}.json").json()
    validate(body, schemas["clip"])
    assert body["side"] == name[-1]
    partner = body["partner"]
    assert partner["name"] == other and partner["side"] == other[-1]
    assert len(partner["points"]) == len(body["samples"]["points"])


def test_a_world_clips_other_wrist_is_its_own_samples(both_client):
    body = both_client.get("/clips/gait.L.json?max_samples=100000").json()
    assert body["vertical"] == "z"
    other = both_client.get("/clips/gait.R.json?max_samples=100000").json()
    np.testing.assert_allclose(
        as_array(body["partner"]["points"]), np.array(other["samples"]["points"]), atol=1e-6
    )


def test_a_body_clips_other_wrist_is_where_the_capture_puts_it(both_client):
    """In pig_motion.R's body frame, the left wrist is the capture's LWRA+LWRB brought into
    that frame (the skeleton route reads the file): the same point within 2 mm."""
    body = both_client.get("/clips/pig_motion.R.json?max_samples=100000").json()
    skeleton = both_client.get("/clips/pig_motion.R/skeleton.json?max_frames=2000").json()
    assert skeleton["source"] == "capture" and skeleton["frame"] == "body"
    i = skeleton["labels"].index("LWRA+LWRB")
    times = np.array(body["samples"]["times"])
    partner = as_array(body["partner"]["points"])
    at = np.searchsorted(times, skeleton["times"])
    from_file = as_array([f[i] for f in skeleton["frames"]])
    off = np.linalg.norm(partner[at] - from_file, axis=1)
    assert np.nanmedian(off) < 0.002, np.nanmedian(off)
    # and not where it would be without the shift: the shoulders are ~0.3 m apart
    plain = both_client.get("/clips/pig_motion.L.json?max_samples=100000").json()
    raw = np.array(plain["samples"]["points"])[at]
    assert np.nanmedian(np.linalg.norm(raw - from_file, axis=1)) > 0.2


def test_a_one_wrist_clip_has_no_partner(client):
    body = client.get("/clips/gait.json").json()
    assert body["partner"] is None and body["side"] == "R"
