"""``mdb play`` on a stored clip: text, JSON against the schema, video and figure, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mdb.cli._common import Settings
from mdb.cli.play import play
from tests.conftest import ROOT
from tests.smm.conftest import ellipse_track


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    from mdb.ingest import ingest
    from mdb.store import Store

    folder = tmp_path_factory.mktemp("play")
    t, x = ellipse_track(150)
    rows = ["time,RWRA_x,RWRA_y,RWRA_z"] + [
        f"{ti:.4f},{a * 1000:.3f},{b * 1000:.3f},{c * 1000 + 1000:.3f}"
        for ti, (a, b, c) in zip(t, x, strict=True)
    ]
    csv = folder / "ellipse.csv"
    csv.write_text("\n".join(rows) + "\n")
    path = folder / "mdb.sqlite"
    with Store(path) as store:
        ingest(store, [csv])
        names = store.names()
    return path, names[0]


def test_play_json_matches_the_schema(runner, db, tmp_path, monkeypatch):
    jsonschema = pytest.importorskip("jsonschema")
    monkeypatch.setenv("MDB_CACHE", str(tmp_path))
    path, name = db
    video, figure = tmp_path / "out.gif", tmp_path / "fig.png"
    args = [name, "--controller", "dls", "--json", "--render", str(video), "--plot", str(figure)]
    result = runner.invoke(play, args, obj=Settings(db=path))
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    schema = json.loads((ROOT / "schemas" / "play.schema.json").read_text())
    jsonschema.validate(report, schema)
    assert report["controller"] == "dls" and report["retargeting"] == "centred"
    assert report["video"]["frames"] == pytest.approx(45, abs=1)
    assert video.stat().st_size > 0 and figure.stat().st_size > 0
    assert np.isfinite(report["rms_mm"])


def test_play_text_and_unknown_clip(runner, db):
    path, name = db
    result = runner.invoke(play, [name, "--controller", "dls"], obj=Settings(db=path))
    assert result.exit_code == 0, result.output
    assert "real time" in result.output and "centred" in result.output
    result = runner.invoke(play, ["nope"], obj=Settings(db=path))
    assert result.exit_code == 1
    assert "no clip 'nope'" in result.output


def test_play_module_imports_nothing_heavy():
    import subprocess
    import sys

    heavy = ("mujoco", "imageio", "matplotlib", "mdb.smm")  # numpy comes with mdb itself
    code = f"import sys, mdb.cli.play; print(any(m in sys.modules for m in {heavy!r}))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.fixture(scope="module")
def body_db(tmp_path_factory):
    """pig_motion (Plug-in Gait, a finger marker) and CMU 131_01 (a BVH whose hand joint is at
    the wrist) ingested in the body frame."""
    import shutil

    from mdb.ingest import IngestOptions, ingest
    from mdb.store import Store

    folder = tmp_path_factory.mktemp("play-body")
    for name in ("pig_motion.c3d", "131_01.bvh"):
        shutil.copy(ROOT / "examples" / "captures" / name, folder / name)
    path = folder / "mdb.sqlite"
    with Store(path) as store:
        ingest(store, [folder], IngestOptions(workers=1))
    return path


def test_play_hand_points_the_stored_hand(runner, body_db, tmp_path, monkeypatch):
    monkeypatch.setenv("MDB_CACHE", str(tmp_path))
    settings = Settings(db=body_db)
    plain = json.loads(
        runner.invoke(play, ["pig_motion", "--one-arm", "--json"], obj=settings).output
    )
    assert plain["hand_mean_deg"] is None
    result = runner.invoke(play, ["pig_motion", "--one-arm", "--hand", "--json"], obj=settings)
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["hand_mean_deg"] is not None and report["hand_mean_deg"] < 5
    assert report["rms_mm"] < 5  # the wrist still tracked
    for clip, why in [("131_01", "its hand point is its wrist"), ("nope", "no clip")]:
        result = runner.invoke(play, [clip, "--hand"], obj=settings)
        assert result.exit_code == 1 and why in result.output, result.output
