"""Two-arm playback: a capture ingested with both wrists (``X.R``, ``X.L``) drives both arms."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mdb.cli._common import Settings
from mdb.cli.play import play
from mdb.smm import clip_tracks, play_clip
from mdb.smm.report import result_dict
from tests.conftest import ROOT
from tests.smm.conftest import ellipse_track


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    """A CSV capture with two wrists, RWRA on an ellipse and LWRA on a mirrored, slower
    figure, ingested with ``effector="both"``."""
    from mdb.ingest import IngestOptions, ingest
    from mdb.store import Store

    folder = tmp_path_factory.mktemp("two-arms")
    t, x = ellipse_track(200)
    left = np.column_stack([np.zeros_like(t), -x[:, 1], 0.6 * x[:, 2] + 0.03 * np.sin(t)])
    rows = ["time,RWRA_x,RWRA_y,RWRA_z,LWRA_x,LWRA_y,LWRA_z"] + [
        f"{ti:.4f},"
        + ",".join(f"{v * 1000:.3f}" for v in (a[0], a[1] - 0.2, a[2] + 1.0, b[0], b[1] + 0.2))
        + f",{b[2] * 1000 + 1000:.3f}"
        for ti, a, b in zip(t, x, left, strict=True)
    ]
    csv = folder / "two.csv"
    csv.write_text("\n".join(rows) + "\n")
    path = folder / "mdb.sqlite"
    with Store(path) as store:
        ingest(store, [csv], IngestOptions(effector="both", workers=1))
        names = store.names()
    return path, names


def test_both_wrists_drive_both_arms(db, cache_dir):
    from mdb.store import open_store

    path, names = db
    assert [n[-2:] for n in names] == [".L", ".R"]
    right = next(n for n in names if n.endswith(".R"))
    with open_store(path) as store:
        tracks = clip_tracks(store, right)
        result = play_clip(store, right, cache_dir=cache_dir)
    assert [t.side for t in tracks] == ["r", "l"]
    assert [a.side for a in result.arms] == ["r", "l"]
    for arm in result.arms:
        assert arm.rms < 1e-3  # both track
        assert np.ptp(arm.simulated, axis=0).max() > 0.05  # and both move
    r, left = result.arms
    assert r.retargeting.scale == left.retargeting.scale  # one scale for the two arms
    # each arm moved its own joints: the left's posture log follows its own path
    assert not np.allclose(
        r.simulated - r.simulated.mean(0), left.simulated - left.simulated.mean(0)
    )
    assert all(e > 100 for e in result.experience)  # both learned inverses were updated
    report = result_dict(result, right)
    schema = json.loads((ROOT / "schemas" / "play.schema.json").read_text())
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(report, schema)
    assert [a["side"] for a in report["arms"]] == ["r", "l"]
    assert [a["clip"] for a in report["arms"]] == [right, right[:-2] + ".L"]
    assert report["rms_mm"] == pytest.approx(result.rms * 1000)
    assert max(a["rms_mm"] for a in report["arms"]) < 1.0


def test_cli_plays_both_arms_or_one(runner, db, tmp_path, monkeypatch):
    monkeypatch.setenv("MDB_CACHE", str(tmp_path))
    path, names = db
    left = next(n for n in names if n.endswith(".L"))
    out = runner.invoke(play, [left, "--controller", "dls", "--json"], obj=Settings(db=path))
    assert out.exit_code == 0, out.output
    report = json.loads(out.output)
    assert [a["side"] for a in report["arms"]] == ["l", "r"]
    out = runner.invoke(
        play, [left, "--controller", "dls", "--json", "--one-arm"], obj=Settings(db=path)
    )
    assert [a["side"] for a in json.loads(out.output)["arms"]] == ["l"]
