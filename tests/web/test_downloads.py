"""Downloads of ``mdb serve`` (a clip's capture, samples and targets; a composition), the
sorted clip list, and the compose box's item check, through Starlette's TestClient."""

from __future__ import annotations

import io
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mdb.ingest import IngestOptions, ingest
from mdb.store import Store
from tests.web.conftest import ROOT, validate

CLIPS = ["131_01", "131_03", "gait", "pig_motion", "tennis_serve"]


def _csv(text: str) -> tuple[list[str], np.ndarray]:
    lines = text.splitlines()
    return lines[0].split(","), np.loadtxt(io.StringIO("\n".join(lines[1:])), delimiter=",")


# ------------------------------------------------------------------------- sorting


@pytest.mark.parametrize("column", ["duration", "targets", "rms", "rate", "format", "folder"])
@pytest.mark.parametrize("order", ["asc", "desc"])
def test_the_list_sorts_by_each_column_with_name_as_tie_break(client, web_db, column, order):
    with Store(web_db) as store:
        clips = {c.name: c for c in store.clips()}
    value = {
        "duration": lambda c: c.duration,
        "targets": lambda c: c.n_targets,
        "rms": lambda c: c.rms,
        "rate": lambda c: c.rate,
        "format": lambda c: c.format,
        "folder": lambda c: Path(c.path).parent.name,
    }[column]
    by_name = sorted(clips)
    # sorted() is stable with reverse=True too: ties stay in name order in both directions
    want = sorted(by_name, key=lambda n: value(clips[n]), reverse=order == "desc")
    got, after = [], None
    while True:  # two clips a page: the cursor pages through the sorted order
        params: dict[str, Any] = {"sort": column, "order": order, "limit": 2}
        if after:
            params["after"] = after
        body = client.get("/clips.json", params=params).json()
        got += [c["name"] for c in body["clips"]]
        after = body["next"]
        if after is None:
            break
    assert got == want


def test_a_bad_sort_or_a_stale_cursor_is_a_clear_400(client):
    r = client.get("/clips.json", params={"sort": "colour"})
    assert r.status_code == 400
    assert r.json()["error"].startswith("sort must be one of name, format, rate, duration")
    r = client.get("/clips.json", params={"order": "up"})
    assert r.status_code == 400
    r = client.get("/clips.json", params={"sort": "duration", "after": "no-such-clip"})
    assert r.status_code == 400
    assert "no longer stored" in r.json()["error"]
    by_name = client.get("/clips.json", params={"after": "gait"}).json()
    assert [c["name"] for c in by_name["clips"]] == ["pig_motion", "tennis_serve"]


# ------------------------------------------------------------------------- downloads


def test_samples_and_targets_download_as_csv_and_json(client, web_db, schemas):
    with Store(web_db) as store:
        data = store.clip_data("pig_motion")
    r = client.get("/clips/pig_motion/samples.csv")
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/csv")
    assert 'filename="pig_motion.samples.csv"' in r.headers["content-disposition"]
    header, table = _csv(r.text)
    assert header[0] == "time" and header[-1] == "filled"
    assert len(header) == 2 + data.samples.shape[1]
    np.testing.assert_allclose(table[:, 0], data.times, atol=1e-6)
    np.testing.assert_allclose(table[:, 1:-1] / 1000.0, data.samples, atol=1e-7)
    assert (table[:, -1] == data.filled).all()

    r = client.get("/clips/pig_motion/targets.json")
    assert r.status_code == 200
    body = r.json()
    validate(body, schemas["download"])
    assert body["frames"] == data.target_frames.tolist()
    np.testing.assert_allclose(body["coords"], data.targets, atol=1e-12)
    assert body["frame"] == data.clip.frame and body["units"] == "m"

    samples = client.get("/clips/pig_motion/samples.json").json()
    validate(samples, schemas["download"])
    assert len(samples["times"]) == len(data.times) == len(samples["filled"])

    header, table = _csv(client.get("/clips/pig_motion/targets.csv").text)
    assert header[-1] == "frame"
    assert table[:, -1].astype(int).tolist() == data.target_frames.tolist()


def test_a_downloaded_samples_csv_ingests_back_to_the_same_path(client, web_db, tmp_path):
    """The CSV is what mdb reads: a world-frame clip's samples come back as they were."""
    (tmp_path / "gait.csv").write_bytes(client.get("/clips/gait/samples.csv").content)
    with Store(web_db) as store:
        want = store.clip_data("gait")
    with Store(tmp_path / "back.sqlite") as store:
        summary = ingest(store, [tmp_path / "gait.csv"], IngestOptions(workers=1, frame="world"))
        assert not summary.failed, summary.failed
        got = store.clip_data(store.clips()[0].name)
    assert got.clip.rate == pytest.approx(want.clip.rate)
    np.testing.assert_allclose(got.samples, want.samples, atol=1e-6)


def test_the_capture_file_downloads_only_while_it_is_unchanged(tmp_path):
    from starlette.testclient import TestClient

    from mdb.web.app import create_app

    shutil.copy(ROOT / "examples" / "captures" / "gait.c3d", tmp_path / "gait ü.c3d")
    db = tmp_path / "mdb.sqlite"
    with Store(db) as store:
        ingest(store, [tmp_path / "gait ü.c3d"], IngestOptions(workers=1))
    key = "gait%20%C3%BC"
    with TestClient(create_app(db, cache_dir=tmp_path / "cache"), base_url="http://127.0.0.1") as c:
        r = c.get(f"/clips/{key}/capture")
        assert r.status_code == 200
        assert r.content == (tmp_path / "gait ü.c3d").read_bytes()
        assert "filename*=UTF-8''gait%20%C3%BC.c3d" in r.headers["content-disposition"]
        with (tmp_path / "gait ü.c3d").open("ab") as f:
            f.write(b"\0")
        r = c.get(f"/clips/{key}/capture")
        assert r.status_code == 404
        assert r.json()["error"].endswith("has changed since ingest")
        (tmp_path / "gait ü.c3d").unlink()
        r = c.get(f"/clips/{key}/capture")
        assert r.status_code == 404
        assert "is no longer at" in r.json()["error"]
        assert c.get("/clips/no-such/capture").status_code == 404


def test_a_composition_downloads_as_csv_and_c3d(client, tmp_path):
    from mdb.capture import read_capture

    items = {"item": ["gait", "pig_motion"]}
    composed = client.get("/compose.json", params=items).json()
    r = client.get("/compose.csv", params=items)
    assert r.status_code == 200
    assert 'filename="composition.csv"' in r.headers["content-disposition"]
    header, table = _csv(r.text)
    assert header == ["time", "composed_x", "composed_y", "composed_z"]
    assert table[-1, 0] == pytest.approx(composed["duration"], abs=0.02)
    r = client.get("/compose.c3d", params=items)
    assert r.status_code == 200
    (tmp_path / "composition.c3d").write_bytes(r.content)
    capture = read_capture(tmp_path / "composition.c3d")
    assert list(capture.labels) == ["composed"]
    np.testing.assert_allclose(capture.positions[:, 0], table[:, 1:] / 1000.0, atol=1e-4)
    assert client.get("/compose.xml", params=items).status_code == 404
    r = client.get("/compose.csv", params={"item": ["gait", "giat"]})
    assert r.status_code == 404 and "did you mean gait" in r.json()["error"]


# ---------------------------------------------------------------------- item check


@pytest.mark.parametrize(
    ("item", "ok", "message", "suggestions"),
    [
        ("gait", True, "", []),
        ("giat", False, "no clip 'giat'; did you mean gait?", ["gait"]),
        ("like:giat", False, "no clip 'giat'; did you mean gait?", ["like:gait"]),
        ("tenis_serve:1-2", False, "did you mean tennis_serve?", ["tennis_serve:1-2"]),
        ("gait:0-0.5", False, "the part is outside the clip (1.33-3.26 s)", []),
        ("gait:1.5-2", True, "", []),
        ("zzzzzz", False, "no clip 'zzzzzz'", []),
    ],
)
def test_compose_items_are_checked_at_entry(client, schemas, item, ok, message, suggestions):
    r = client.get("/compose/check.json", params={"item": item})
    assert r.status_code == 200
    body = r.json()
    validate(body, schemas["check"])
    assert body["ok"] is ok
    assert message in body["message"]
    assert body["suggestions"] == suggestions
    assert client.get("/compose/check.json").status_code == 400
