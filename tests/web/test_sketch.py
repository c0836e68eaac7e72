"""Query by drawing: :mod:`mdb.retrieval.sketch` and ``POST /sketch.json``, on a store of
drawn-like planar clips (a circle, a figure of eight, a zigzag, each upright in the x-z
plane) so that the answer is known."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mdb.errors import InvalidInputError
from mdb.ingest import IngestOptions, ingest
from mdb.retrieval.sketch import PLANES, sketch_samples
from mdb.store import Store
from tests.web.conftest import validate

RATE = 100.0
SIZE = 0.4  # m across


def _shape(kind: str, t: np.ndarray) -> np.ndarray:
    """(n, 2) in [-1, 1]: x right, y up; one shape over t in [0, 1]."""
    a = 2 * np.pi * t
    if kind == "circle":
        return np.column_stack([np.cos(a), np.sin(a)])
    if kind == "eight":
        return np.column_stack([np.sin(a), np.sin(2 * a)])
    return np.column_stack([2 * t - 1, np.abs(((4 * t) % 2) - 1) * 2 - 1])  # zigzag


def _write_clip(folder: Path, kind: str, seconds: float = 3.0) -> None:
    """A wrist drawing ``kind`` once upright in the x-z plane, SIZE across, as a CSV in mm."""
    t = np.arange(int(seconds * RATE) + 1) / RATE
    xy = _shape(kind, t / seconds) * SIZE / 2
    xyz = np.column_stack([xy[:, 0] + 0.3, np.full(len(t), 0.2), xy[:, 1] + 1.2])
    table = np.column_stack([t, xyz * 1000.0])
    np.savetxt(
        folder / f"{kind}.csv", table, delimiter=",", header="time,RWR_x,RWR_y,RWR_z", comments=""
    )


def _stroke(kind: str, seconds: float = 3.0, px: float = 300.0) -> tuple[list, list]:
    """The same shape as a pointer stroke: pixels (y down), at uneven 60 Hz-ish times."""
    rng = np.random.default_rng(7)
    times = np.cumsum(rng.uniform(0.012, 0.022, 400))
    times = times[times <= seconds]
    xy = _shape(kind, times / seconds) * px / 2 + 200
    return np.column_stack([xy[:, 0], 400 - xy[:, 1]]).tolist(), times.tolist()


@pytest.fixture(scope="module")
def drawn_client(tmp_path_factory: pytest.TempPathFactory) -> Any:
    from starlette.testclient import TestClient

    from mdb.web.app import create_app

    folder = tmp_path_factory.mktemp("drawn")
    for kind in ("circle", "eight", "zigzag"):
        _write_clip(folder, kind)
    db = folder / "mdb.sqlite"
    with Store(db) as store:
        summary = ingest(store, [folder], IngestOptions(workers=1, frame="world"))
        assert not summary.failed and len(summary.clips) == 3, summary
    with TestClient(create_app(db, cache_dir=folder / "cache"), base_url="http://127.0.0.1") as c:
        yield c


# ---------------------------------------------------------------------- the library


def test_a_stroke_becomes_a_centred_sized_uniformly_sampled_path():
    points = [[100, 300], [200, 300], [200, 200], [200, 200], [300, 100], [320, 120]]
    times = [0.0, 0.1, 0.2, 0.2, 0.4, 0.5]  # a repeated time is dropped
    t, X = sketch_samples(points, times, plane="xz", size=0.5)
    assert t[0] == 0 and np.allclose(np.diff(t), 0.01) and t[-1] == pytest.approx(0.5)
    extent = X.max(axis=0) - X.min(axis=0)
    assert max(extent) == pytest.approx(0.5)
    assert np.allclose((X.max(axis=0) + X.min(axis=0)) / 2, 0)
    assert np.all(X[:, 1] == 0)  # xz: nothing along y
    assert X[-1, 2] > X[0, 2]  # screen up (smaller y) is +z
    np.testing.assert_allclose(X[10], [-0.5 / 2 + 0.5 * 100 / 220, 0, X[0, 2]], atol=1e-12)


@pytest.mark.parametrize("plane", sorted(PLANES))
def test_each_plane_puts_screen_right_and_up_on_its_axes(plane):
    right, up = PLANES[plane]
    stroke = [[0, 0], [10, 0], [10, -10], [20, -20], [30, -30]]
    _, X = sketch_samples(stroke, [0, 1, 2, 3, 4], plane=plane)
    other = ({0, 1, 2} - {right, up}).pop()
    assert np.all(X[:, other] == 0)
    assert X[-1, right] > X[0, right] and X[-1, up] > X[0, up]


@pytest.mark.parametrize(
    ("points", "times", "kwargs", "message"),
    [
        ([[0, 0]] * 10, list(range(10)), {}, "does not move"),
        ([[0, 0], [1, 1]], [0, 1], {}, "too short"),
        ([[i, i] for i in range(10)], [i * 0.01 for i in range(10)], {}, "too short"),
        ([[i, i] for i in range(10)], [9 - i for i in range(10)], {}, "must not decrease"),
        ([[i, float("nan")] for i in range(10)], list(range(10)), {}, "finite"),
        ([[i, i, i] for i in range(10)], list(range(10)), {}, "(m, 2) points"),
        ("abc", [0], {}, "list of [x, y] points"),
        ([[i, i] for i in range(10)], list(range(10)), {"plane": "zx"}, "plane must be one of"),
        ([[i, i] for i in range(10)], list(range(10)), {"size": 0.0}, "size must be"),
        ([[i, i] for i in range(10)], [i * 20 for i in range(10)], {}, "at most 120 s"),
    ],
)
def test_a_bad_drawing_is_one_clear_line(points, times, kwargs, message):
    with pytest.raises(InvalidInputError, match=None) as caught:
        sketch_samples(points, times, **kwargs)
    assert message in str(caught.value)
    assert "\n" not in str(caught.value)


# ------------------------------------------------------------------------ the route


@pytest.mark.parametrize("kind", ["circle", "eight", "zigzag"])
def test_a_drawn_shape_finds_its_clip_first(drawn_client, schemas, kind):
    points, times = _stroke(kind)
    r = drawn_client.post(
        "/sketch.json", json={"points": points, "times": times, "plane": "xz", "size": SIZE}
    )
    assert r.status_code == 200, r.text
    body = r.json()
    validate(body, schemas["sketch"])
    assert body["query"] == "(drawing)"
    assert [m["name"] for m in body["results"]][0] == kind
    assert len(body["drawn"]["times"]) >= 10


def test_a_drawn_part_is_found_inside_a_longer_clip(drawn_client, schemas):
    points, times = _stroke("eight", seconds=1.5)
    r = drawn_client.post(
        "/sketch.json",
        json={"points": points, "times": times, "size": SIZE, "parts": True, "k": 5},
    )
    assert r.status_code == 200, r.text
    body = r.json()
    validate(body, schemas["sketch"])
    assert body["results"], body
    for m in body["results"]:
        assert 0 <= m["start"] < m["end"] <= 3.0 + 1e-9


@pytest.mark.parametrize(
    ("send", "status", "message"),
    [
        ({"content": b"{}", "headers": {"content-type": "text/plain"}}, 415, "application/json"),
        ({"content": b"{nope", "headers": {"content-type": "application/json"}}, 400, "not JSON"),
        ({"json": [1, 2]}, 400, "must be a JSON object"),
        ({"json": {"points": [[0, 0]], "times": [0]}}, 400, "too short"),
        (
            {"json": {"points": [[0, 0], [1, 1]] * 5, "times": list(range(10)), "parts": 1}},
            400,
            "parts must be true or false",
        ),
        (
            {"json": {"points": [[i, i] for i in range(9)], "times": list(range(9)), "k": 0}},
            400,
            "k must be",
        ),
        (
            {"content": b" " * (1 << 21), "headers": {"content-type": "application/json"}},
            413,
            "at most",
        ),
    ],
)
def test_bad_drawings_are_refused_with_one_line(drawn_client, send, status, message):
    r = drawn_client.post("/sketch.json", **send)
    assert r.status_code == status, r.text
    assert message in r.json()["error"]


def test_the_route_takes_only_post(drawn_client):
    assert drawn_client.get("/sketch.json").status_code == 405
