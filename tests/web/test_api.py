"""The JSON and HTML routes of ``mdb serve`` (Starlette's TestClient), checked against the
schemas in ``schemas/web-*.schema.json``, and the ``mdb serve`` command."""

from __future__ import annotations

import collections
import hashlib
import os
import sqlite3
import subprocess
import sys
import threading
from pathlib import Path
from urllib.parse import quote

import numpy as np
import pytest

from mdb.items import Part
from mdb.store import Store
from tests.web.conftest import VIDEO_SIZE, free_port, validate

CLIPS = ["131_01", "131_03", "gait", "pig_motion", "tennis_serve"]


def clips_in(db: Path) -> list:
    with Store(db) as store:
        return store.clips()


# ---------------------------------------------------------------------- clip list


def test_clip_list_matches_the_store_and_its_schema(client, schemas, web_db):
    r = client.get("/clips.json")
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("application/json")
    body = r.json()
    validate(body, schemas["clips"])
    assert [c["name"] for c in body["clips"]] == CLIPS
    assert body["total"] == 5 and body["next"] is None
    stored = {c.name: c for c in clips_in(web_db)}
    for c in body["clips"]:
        s = stored[c["name"]]
        assert c["key"] == quote(c["name"], safe="")
        assert (c["frames"], c["rate"], c["targets"], c["dims"]) == (
            s.frames,
            s.rate,
            s.n_targets,
            s.dims,
        )
        assert c["duration"] == pytest.approx(s.duration)
        assert c["rms_mm"] == pytest.approx(s.rms * 1000)
        assert c["folder"] == "captures"
        assert c["points"] == list(s.points)


@pytest.mark.parametrize("limit", [1, 2, 3, 5])
def test_paging_walks_every_clip_exactly_once(client, schemas, limit):
    seen, url, pages = [], f"/clips.json?limit={limit}", 0
    while url:
        body = client.get(url).json()
        validate(body, schemas["clips"])
        assert len(body["clips"]) <= limit
        seen += [c["name"] for c in body["clips"]]
        pages += 1
        url = body["next"] and f"/clips.json?limit={limit}&after={body['next']}"
    assert seen == CLIPS
    assert pages == -(-len(CLIPS) // limit)


def expected_facets(clips: list) -> dict[str, dict]:
    return {
        "format": collections.Counter(c.format for c in clips),
        "rate": collections.Counter(c.rate for c in clips),
        "folder": collections.Counter(Path(c.path).parent.name for c in clips),
    }


@pytest.mark.parametrize(
    "query, keep",
    [
        ("", lambda c: True),
        ("format=c3d", lambda c: c.format == "c3d"),
        ("format=bvh", lambda c: c.format == "bvh"),
        ("rate=120", lambda c: c.rate == 120.0),
        ("rate=100.0&format=c3d", lambda c: c.rate == 100.0 and c.format == "c3d"),
        ("folder=captures", lambda c: True),
        ("folder=elsewhere", lambda c: False),
        ("q=SERV", lambda c: "serv" in c.name),
        ("q=13", lambda c: "13" in c.name),
        ("q=_0&format=bvh", lambda c: "_0" in c.name and c.format == "bvh"),
    ],
)
def test_facets_count_the_filtered_set(client, schemas, web_db, query, keep):
    body = client.get(f"/clips.json?limit=1&{query}").json()
    validate(body, schemas["clips"])
    wanted = [c for c in clips_in(web_db) if keep(c)]
    assert body["total"] == len(wanted)
    assert [c["name"] for c in body["clips"]] == [c.name for c in wanted][:1]
    for facet, counts in expected_facets(wanted).items():
        got = {v["value"]: v["count"] for v in body["facets"][facet]}
        assert got == dict(counts), facet
        listed = [v["count"] for v in body["facets"][facet]]
        assert listed == sorted(listed, reverse=True)


def test_filtered_paging_walks_the_filtered_set(client):
    seen, url = [], "/clips.json?limit=1&format=c3d"
    while url:
        body = client.get(url).json()
        seen += [c["name"] for c in body["clips"]]
        url = body["next"] and f"/clips.json?limit=1&format=c3d&after={body['next']}"
    assert seen == ["gait", "pig_motion", "tennis_serve"]


# ---------------------------------------------------------------------- one clip


@pytest.mark.parametrize("max_samples", [2, 10, 193, 194, 2000])
def test_clip_samples_are_thinned_and_keep_the_last(client, schemas, web_db, max_samples):
    r = client.get(f"/clips/gait.json?max_samples={max_samples}")
    assert r.status_code == 200
    body = r.json()
    validate(body, schemas["clip"])
    with Store(web_db) as store:
        data = store.clip_data("gait")
    n = len(data.times)
    samples = body["samples"]
    assert len(samples["times"]) == len(samples["points"]) <= max_samples
    assert samples["times"][0] == pytest.approx(data.times[0])
    assert samples["times"][-1] == pytest.approx(data.times[-1])
    step = samples["step"]
    assert step == (1 if n <= max_samples else -(-(n - 1) // (max_samples - 1)))
    idx = list(range(0, n, step))
    if idx[-1] != n - 1:
        idx.append(n - 1)
    np.testing.assert_allclose(samples["points"], data.samples[idx, :3])
    assert body["start_time"] == pytest.approx(data.clip.start_time)
    assert body["vertical"] == "z"
    assert len(body["targets_data"]["times"]) == data.clip.n_targets
    np.testing.assert_allclose(body["targets_data"]["points"], data.targets[:, :3])


def test_a_body_frame_clip_is_z_up(client):
    # a BVH capture (y-up in the room) is stored in the body frame, whose z is up
    assert client.get("/clips/131_01.json").json()["vertical"] == "z"


def test_unknown_clip_is_404_with_suggestions(client, schemas):
    r = client.get("/clips/gaitt.json")
    assert r.status_code == 404
    validate(r.json(), schemas["error"])
    assert r.json()["error"] == "no clip 'gaitt'; did you mean gait?"
    for route in ("similar.json", "segments.json?start=0&end=1", "fig2.png", "video.mp4"):
        r = client.get(f"/clips/gaitt/{route}")
        assert r.status_code == 404, route
        assert r.json()["error"].startswith("no clip 'gaitt'")


# ---------------------------------------------------------------------- queries


@pytest.mark.parametrize("k", [1, 3, 100])
def test_similar_is_the_query_of_the_cli(client, schemas, web_db, k):
    from mdb.retrieval.query import query

    r = client.get(f"/clips/gait/similar.json?k={k}")
    assert r.status_code == 200
    body = r.json()
    validate(body, schemas["query"])
    with Store(web_db) as store:
        expected = query(store, "gait", k=k).to_json()
    assert [(m["name"], m["rank"]) for m in body["results"]] == [
        (m["name"], m["rank"]) for m in expected["results"]
    ]
    assert len(body["results"]) == min(k, 4)
    assert "gait" not in [m["name"] for m in body["results"]]
    for m in body["results"]:
        assert client.get(f"/clips/{m['key']}.json?max_samples=2").status_code == 200


def test_similar_with_dtw_rerank(client, schemas):
    body = client.get("/clips/gait/similar.json?k=2&rerank=dtw").json()
    validate(body, schemas["query"])
    assert len(body["results"]) == 2


def test_segments_are_the_part_query_of_the_cli(client, schemas, web_db):
    from mdb.retrieval.query import query

    r = client.get("/clips/131_01/segments.json?start=1&end=2.5&k=3")
    assert r.status_code == 200
    body = r.json()
    validate(body, schemas["query"])
    assert body["query"] == "131_01:1-2.5"
    with Store(web_db) as store:
        expected = query(store, Part("131_01", 1, 2.5), k=3).to_json()
    assert [(m["name"], m["start"]) for m in body["results"]] == [
        (m["name"], m["start"]) for m in expected["results"]
    ]


@pytest.mark.parametrize(
    "query, message",
    [
        ("k=0", "k must be in 1..100, not 0"),
        ("k=101", "k must be in 1..100, not 101"),
        ("k=1e3", "k must be an integer, not '1e3'"),
        ("k=ten", "k must be an integer, not 'ten'"),
        ("k=99999999999999999999999999", "k must be in 1..100, not 99999999999999999999999999"),
        ("rerank=bogus", "rerank must be one of dtw, none, , not 'bogus'"),
    ],
)
def test_bad_k_is_400(client, schemas, query, message):
    r = client.get(f"/clips/gait/similar.json?{query}")
    assert r.status_code == 400
    validate(r.json(), schemas["error"])
    assert r.json()["error"] == message


@pytest.mark.parametrize(
    "query, message",
    [
        ("start=1", "end is required"),
        ("end=1", "start is required"),
        ("start=-1&end=1", "start must be in [0, inf], not -1"),
        ("start=nan&end=1", "start must be a finite number, not 'nan'"),
        ("start=0&end=inf", "end must be a finite number, not 'inf'"),
        ("start=0&end=-inf", "end must be a finite number, not '-inf'"),
        ("start=x&end=1", "start must be a number, not 'x'"),
        ("start=1&end=1", "start must be before end (1 >= 1)"),
        ("start=1.5&end=1", "start must be before end (1.5 >= 1)"),
        ("start=0&end=5", "the part 0-5 s is outside the clip (1.33-3.26 s)"),
        ("start=0&end=1&k=0", "k must be in 1..100, not 0"),
    ],
)
def test_bad_times_are_400(client, schemas, query, message):
    r = client.get(f"/clips/gait/segments.json?{query}")
    assert r.status_code == 400, r.text
    validate(r.json(), schemas["error"])
    assert r.json()["error"] == message


@pytest.mark.parametrize(
    "url, message",
    [
        ("/clips.json?limit=0", "limit must be in 1..500, not 0"),
        ("/clips.json?limit=501", "limit must be in 1..500, not 501"),
        ("/clips.json?limit=-5", "limit must be in 1..500, not -5"),
        ("/clips.json?rate=nan", "rate must be a finite number, not 'nan'"),
        ("/clips.json?rate=-1", "rate must be in [0, inf], not -1"),
        ("/clips/gait.json?max_samples=1", "max_samples must be in 2..100000, not 1"),
        ("/clips/gait.json?max_samples=100001", "max_samples must be in 2..100000, not 100001"),
        ("/clips/gait.json?max_samples=2.5", "max_samples must be an integer, not '2.5'"),
    ],
)
def test_bad_numbers_are_400(client, schemas, url, message):
    r = client.get(url)
    assert r.status_code == 400
    validate(r.json(), schemas["error"])
    assert r.json()["error"] == message


# ---------------------------------------------------------------------- compose


def test_compose_json_is_the_cli_summary_plus_the_path(client, schemas, web_db):
    from mdb.compose import compose

    r = client.get("/compose.json?item=gait&item=pig_motion:0.5-2")
    assert r.status_code == 200
    body = r.json()
    validate(body, schemas["compose"])
    with Store(web_db) as store:
        comp = compose(store, ["gait", Part("pig_motion", 0.5, 2)])
    assert body["items"] == ["gait", "pig_motion:0.5-2"]
    assert body["duration"] == pytest.approx(comp.duration)
    assert body["targets"] == len(body["path"]["times"]) == len(comp.times)
    np.testing.assert_allclose(body["path"]["points"], comp.coords[:, :3])
    assert [p["side"] for p in body["paths"]] == [s.side for s in comp.sides] == ["R"]
    assert body["paths"][0]["points"] == body["path"]["points"]
    assert [p["key"] for p in body["pieces"]] == ["gait", "pig_motion"]


def test_compose_like_item(client, schemas):
    body = client.get("/compose.json?item=gait&item=like:gait").json()
    validate(body, schemas["compose"])
    assert body["pieces"][1]["clip"] != "gait"


@pytest.mark.parametrize(
    "query, status, message",
    [
        ("item=gait", 400, "give 2 to 8 items, not 1"),
        ("", 400, "give 2 to 8 items, not 0"),
        ("&".join(["item=gait"] * 9), 400, "give 2 to 8 items, not 9"),
        ("item=gait&item=", 400, "an item must be a clip name, NAME:START-END or like:NAME"),
        ("item=gait&item=nope", 404, "no clip 'nope'; see /clips"),
        ("item=gait&item=like:nope", 404, "no clip 'nope'"),
        ("item=gait&item=gait:0-50", 400, "the part 0-50 s is outside the clip"),
    ],
)
def test_bad_compositions(client, schemas, query, status, message):
    r = client.get(f"/compose.json?{query}")
    assert r.status_code == status, r.text
    validate(r.json(), schemas["error"])
    assert message in r.json()["error"]


# ---------------------------------------------------------------------- media


def test_figures_are_png_and_cached(client, web_app):
    renders = web_app.state.service.cache.renders
    for fig in ("fig2", "fig4"):
        before = renders.get(fig, 0)
        first = client.get(f"/clips/gait/{fig}.png")
        assert first.status_code == 200, first.text
        assert first.headers["content-type"] == "image/png"
        assert first.content.startswith(b"\x89PNG\r\n\x1a\n")
        second = client.get(f"/clips/gait/{fig}.png")
        assert second.content == first.content
        assert renders[fig] == before + 1


@pytest.fixture(scope="module")
def video(client, web_app) -> bytes:
    r = client.get("/clips/gait/video.mp4")
    assert r.status_code == 200, r.text
    return r.content


def test_video_is_mp4_rendered_once(client, web_app, video, web_cache):
    assert video[4:8] == b"ftyp"
    count = web_app.state.service.cache.renders["video"]
    again = client.get("/clips/gait/video.mp4")
    assert again.status_code == 200
    assert again.content == video
    assert again.headers["accept-ranges"] == "bytes"
    assert again.headers["content-type"] == "video/mp4"
    assert web_app.state.service.cache.renders["video"] == count == 1
    files = [p for p in web_cache.iterdir() if p.suffix == ".mp4"]
    assert len(files) == 1 and not any(p.name.startswith(".render-") for p in web_cache.iterdir())


def test_video_time_line_is_the_clip_in_real_time(video, web_db, tmp_path):
    """Frame i shows clip time start_time + i / 30 s: as many frames as the clip's span
    holds at 30 fps, encoded at 30 fps (no lead-in, no speed-up)."""
    import imageio.v2 as imageio
    import imageio_ffmpeg

    path = tmp_path / "v.mp4"
    path.write_bytes(video)
    with Store(web_db) as store:
        clip = store.clip("gait")
    expected = len(np.arange(0.0, clip.duration + 1e-9, 1 / 30))
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert frames == expected
    assert seconds == pytest.approx(expected / 30, abs=1 / 30)
    # presentation times: the first frame at 0 (no start offset or edit-list delay), 1/30 s apart
    import re

    out = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(path), "-vf", "showinfo"]
        + ["-f", "null", "-"],
        capture_output=True,
        text=True,
        check=True,
    ).stderr
    assert re.search(r"start: 0\.000000", out)
    pts = [float(t) for t in re.findall(r"pts_time:([0-9.]+)", out)]
    assert len(pts) == expected
    np.testing.assert_allclose(pts, np.arange(expected) / 30, atol=1e-3)
    reader = imageio.get_reader(str(path))
    try:
        meta = reader.get_meta_data()
        assert meta["fps"] == pytest.approx(30.0)
        assert tuple(meta["size"]) == VIDEO_SIZE
    finally:
        reader.close()


@pytest.mark.parametrize(
    "header, status, span",
    [
        ("bytes=0-99", 206, (0, 100)),
        ("bytes=100-199", 206, (100, 200)),
        ("bytes=-100", 206, (-100, None)),
        ("bytes=500-", 206, (500, None)),
        ("bytes=0-99999999", 206, (0, None)),
        ("bytes=99999999-", 416, None),
        ("bytes=-0", 416, None),
        ("bytes=abc", 200, (0, None)),
        ("bytes=5-2", 200, (0, None)),
        ("items=0-10", 200, (0, None)),
        ("bytes=", 200, (0, None)),
    ],
)
def test_video_range_requests(client, video, schemas, header, status, span):
    r = client.get("/clips/gait/video.mp4", headers={"Range": header})
    assert r.status_code == status, r.text
    size = len(video)
    if status == 416:
        assert r.headers["content-range"] == f"bytes */{size}"
        validate(r.json(), schemas["error"])
        return
    assert span is not None
    start, end = span
    part = video[start:end]
    assert r.content == part
    assert int(r.headers["content-length"]) == len(part)
    if status == 206:
        first = start if start >= 0 else size + start
        assert r.headers["content-range"] == f"bytes {first}-{first + len(part) - 1}/{size}"


def test_two_ranges_are_multipart(client, video):
    r = client.get("/clips/gait/video.mp4", headers={"Range": "bytes=0-9,20-29"})
    assert r.status_code == 206
    assert r.headers["content-type"].startswith("multipart/byteranges")
    assert video[:10] in r.content and video[20:30] in r.content


def test_head_of_the_video(client, video):
    r = client.head("/clips/gait/video.mp4")
    assert r.status_code == 200
    assert int(r.headers["content-length"]) == len(video)
    assert r.content == b""


def test_render_longer_than_the_bound_is_413(client, web_app, schemas):
    before = dict(web_app.state.service.cache.renders)
    r = client.get("/clips/tennis_serve/video.mp4")  # 21.8 s, the bound is 10 s
    assert r.status_code == 413
    validate(r.json(), schemas["error"])
    assert r.json()["error"] == (
        "clip 'tennis_serve' lasts 21.8 s; this service renders at most 10 s "
        "(mdb serve --max-render-seconds)"
    )
    r = client.get("/compose/video.mp4?item=131_01&item=131_03")  # 13.9 s, as cut
    assert r.status_code == 413
    assert r.json()["error"].startswith("the composition lasts 13.9")
    assert web_app.state.service.cache.renders == before


def test_composition_video_is_rendered_once(client, web_app, web_db):
    with Store(web_db) as store:
        t0 = store.clip("pig_motion").start_time
    url = f"/compose/video.mp4?item=gait:1.5-2.5&item=pig_motion:{t0:g}-{t0 + 1.2:g}"
    first = client.get(url)
    assert first.status_code == 200, first.text
    assert first.content[4:8] == b"ftyp"
    count = web_app.state.service.cache.renders["compose-video"]
    second = client.get(url, headers={"Range": "bytes=0-15"})
    assert second.status_code == 206
    assert second.content == first.content[:16]
    assert web_app.state.service.cache.renders["compose-video"] == count == 1


def test_too_many_renders_is_503(web_db, tmp_path, web_static, schemas):
    from starlette.testclient import TestClient

    from mdb.web.app import create_app

    app = create_app(
        web_db,
        cache_dir=tmp_path / "cache",
        static_dir=web_static,
        video_size=VIDEO_SIZE,
        max_renders=1,
    )
    cache = app.state.service.cache
    assert cache._slots.acquire(blocking=False)  # a render in progress holds the only slot
    try:
        with TestClient(app, base_url="http://localhost") as c:
            r = c.get("/clips/gait/fig2.png")
            assert r.status_code == 503
            assert r.headers["retry-after"] == "5"
            validate(r.json(), schemas["error"])
    finally:
        cache._slots.release()
    assert cache.renders == {}


def test_one_render_per_key_at_a_time(tmp_path):
    from mdb.web.render_cache import RenderCache

    cache = RenderCache(tmp_path, max_renders=4)
    started, release = threading.Event(), threading.Event()
    calls = []

    def slow(out: Path) -> None:
        calls.append(out)
        started.set()
        release.wait(10)
        out.write_bytes(b"done")

    results: list[Path] = []
    threads = [
        threading.Thread(target=lambda: results.append(cache.get("x", {"a": 1}, ".bin", slow)))
        for _ in range(4)
    ]
    threads[0].start()
    assert started.wait(10)
    for t in threads[1:]:
        t.start()
    release.set()
    for t in threads:
        t.join(10)
    assert len(calls) == 1 and cache.renders == {"x": 1}
    assert len(set(results)) == 1 and results[0].read_bytes() == b"done"
    assert sorted(p.name for p in tmp_path.iterdir()) == [results[0].name]


def test_a_failed_render_leaves_no_file(tmp_path):
    from mdb.web.render_cache import RenderCache

    cache = RenderCache(tmp_path)

    def broken(out: Path) -> None:
        out.write_bytes(b"half")
        raise RuntimeError("encoder died")

    with pytest.raises(RuntimeError):
        cache.get("x", {"a": 1}, ".bin", broken)
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------- HTML


@pytest.mark.parametrize(
    "url, page",
    [("/clips", "clips.html"), ("/clips/gait", "clip.html"), ("/compose", "compose.html")],
)
def test_html_routes_serve_the_shells(client, web_static, url, page):
    r = client.get(url)
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/html")
    assert r.content == (web_static / page).read_bytes()


def test_home_redirects_to_the_clip_list(client):
    r = client.get("/", follow_redirects=False)
    assert r.status_code == 307
    assert r.headers["location"] == "/clips"


def test_unknown_clip_page_is_a_404_page(client):
    r = client.get("/clips/gaitt")
    assert r.status_code == 404
    assert r.headers["content-type"].startswith("text/html")
    assert "no clip &#x27;gaitt&#x27;; did you mean gait?" in r.text


def test_unknown_route_is_json_404(client, schemas):
    for url in ("/nope", "/clips/gait/nope.json", "/clips/gait/similar.json/x", "/compose/x"):
        r = client.get(url)
        assert r.status_code == 404, url
        validate(r.json(), schemas["error"])


def test_post_is_405(client, schemas):
    r = client.post("/clips.json")
    assert r.status_code == 405
    validate(r.json(), schemas["error"])


# ---------------------------------------------------------------------- the service


def test_unexpected_error_is_a_bare_500(web_db, web_static, tmp_path, monkeypatch, caplog):
    from starlette.testclient import TestClient

    from mdb.web import views
    from mdb.web.app import create_app

    def boom(*args: object, **kwargs: object) -> None:
        raise RuntimeError("secret detail /etc/passwd")

    monkeypatch.setattr(views, "clip_detail", boom)
    app = create_app(web_db, cache_dir=tmp_path, static_dir=web_static)
    with TestClient(app, base_url="http://localhost", raise_server_exceptions=False) as c:
        r = c.get("/clips/gait.json")
    assert r.status_code == 500
    assert r.json() == {"error": "internal error"}
    assert "secret" not in r.text and "Traceback" not in r.text
    assert "secret detail" in caplog.text  # logged, with its traceback


def test_requests_read_through_a_read_only_connection(web_app, web_db, client):
    before = hashlib.sha256(web_db.read_bytes()).hexdigest()
    for url in ("/clips.json", "/clips/gait.json", "/clips/gait/similar.json", "/compose.json"):
        client.get(url + ("?item=gait&item=pig_motion" if "compose" in url else ""))
    store = web_app.state.service.store()
    with pytest.raises(sqlite3.OperationalError, match="readonly"):
        store.conn.execute("DELETE FROM tracks")
    assert hashlib.sha256(web_db.read_bytes()).hexdigest() == before


def test_each_thread_has_its_own_store(web_app):
    service = web_app.state.service
    stores = []
    threads = [threading.Thread(target=lambda: stores.append(service.store())) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len({id(s) for s in stores}) == 3
    assert service.store() is service.store()


def test_the_listing_follows_a_change_of_the_database(web_db, web_static, tmp_path):
    import shutil

    from starlette.testclient import TestClient

    from mdb.web.app import create_app

    db = tmp_path / "copy.sqlite"
    shutil.copy(web_db, db)
    with TestClient(
        create_app(db, cache_dir=tmp_path / "c", static_dir=web_static), base_url="http://[::1]"
    ) as c:
        assert c.get("/clips.json").json()["total"] == 5
        with Store(db) as store:
            store.remove("gait")
        body = c.get("/clips.json").json()
        assert body["total"] == 4
        assert "gait" not in [x["name"] for x in body["clips"]]


def test_create_app_refuses_a_missing_database(tmp_path):
    from mdb.errors import StoreError
    from mdb.web.app import create_app

    with pytest.raises(StoreError, match="no such database"):
        create_app(tmp_path / "none.sqlite")
    assert not (tmp_path / "none.sqlite").exists()


# ---------------------------------------------------------------------- mdb serve


def test_serve_missing_database_is_one_line(runner, tmp_path):
    from mdb.cli import main

    db = tmp_path / "none.sqlite"
    result = runner.invoke(main, ["--db", str(db), "serve"])
    assert result.exit_code == 1
    assert result.output.strip().splitlines() == [
        f"Error: {db}: no such database (create one with `mdb ingest`)"
    ]
    assert not db.exists()


def test_serve_taken_port_is_one_line(runner, web_db):
    import socket

    from mdb.cli import main

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        result = runner.invoke(main, ["--db", str(web_db), "serve", "--port", str(port)])
    assert result.exit_code == 1
    assert result.output.strip().splitlines() == [
        f"Error: cannot listen on 127.0.0.1:{port}: the port is already in use"
    ]


@pytest.mark.parametrize("host, warned", [("127.0.0.1", False), ("0.0.0.0", True)])
def test_serve_warns_off_loopback(runner, web_db, monkeypatch, host, warned):
    import uvicorn

    from mdb.cli import main

    ran = {}
    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: ran.update(kw, app=app))
    port = free_port()
    args = ["serve", "--host", host, "--port", str(port), "--max-render-seconds", "5"]
    result = runner.invoke(main, ["--db", str(web_db), *args])
    assert result.exit_code == 0, result.output
    assert ran["host"] == host and ran["port"] == port
    assert ran["app"].state.service.video.max_seconds == 5.0
    assert ("warning: serving on 0.0.0.0, not loopback" in result.output) == warned


def test_help_does_not_import_the_web_stack():
    code = (
        "import sys; from click.testing import CliRunner; from mdb.cli import main; "
        "r = CliRunner().invoke(main, ['--help']); assert r.exit_code == 0, r.output; "
        "r = CliRunner().invoke(main, ['serve', '--help']); assert r.exit_code == 0, r.output; "
        "print(','.join(m for m in ('starlette', 'uvicorn', 'httpx', 'anyio') if m in sys.modules))"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
    )
    assert out.stdout.strip() == ""


def test_real_server_answers(web_server):
    import httpx

    with httpx.Client(base_url=web_server) as c:
        r = c.get("/clips.json?limit=2")
        assert r.status_code == 200 and len(r.json()["clips"]) == 2
        r = c.get("/clips/gait/video.mp4", headers={"Range": "bytes=0-7"})
        assert r.status_code == 206 and r.content[4:8] == b"ftyp"


@pytest.mark.parametrize("content", [b"", b"not a database at all, just text\n" * 100])
def test_create_app_refuses_a_file_that_is_not_an_mdb_database(tmp_path, content):
    from mdb.errors import StoreError
    from mdb.web.app import create_app

    path = tmp_path / "x.sqlite"
    path.write_bytes(content)
    with pytest.raises(StoreError, match="not an mdb database|not a usable mdb database"):
        create_app(path)
    assert path.read_bytes() == content


def test_create_app_leaves_another_programs_sqlite_alone(tmp_path):
    from mdb.errors import StoreError
    from mdb.web.app import create_app

    path = tmp_path / "other.sqlite"
    with sqlite3.connect(path) as conn:
        conn.execute("CREATE TABLE t (x)")
    before = path.read_bytes()
    with pytest.raises(StoreError, match="not an mdb database"):
        create_app(path)
    assert path.read_bytes() == before


def test_create_app_migrates_an_old_mdb_database_once(tmp_path, web_db, web_static):
    """A database without a store identity (made before it existed) gets one at start."""
    import shutil

    from mdb.web.app import create_app

    db = tmp_path / "old.sqlite"
    shutil.copy(web_db, db)
    with sqlite3.connect(db) as conn:
        conn.execute("DELETE FROM meta WHERE key = 'store_id'")
    create_app(db, cache_dir=tmp_path / "c", static_dir=web_static)
    with Store(db) as store:
        assert len(store.identity()) == 32


def test_fingerprint_covers_every_field():
    from dataclasses import dataclass, field

    from mdb.web.media import fingerprint

    @dataclass(frozen=True, eq=False)
    class Inner:
        a: np.ndarray
        tag: str = "x"

    @dataclass(frozen=True, eq=False)
    class Outer:
        inner: tuple[Inner, ...]
        rate: float = 100.0
        extra: list[int] = field(default_factory=list)

    base = Outer((Inner(np.zeros(3)), Inner(np.ones(2))))
    same = Outer((Inner(np.zeros(3)), Inner(np.ones(2))))
    assert fingerprint(base) == fingerprint(same)
    for changed in (
        Outer((Inner(np.zeros(3)), Inner(np.array([1.0, 2.0])))),
        Outer((Inner(np.zeros(3)), Inner(np.ones(2), tag="y"))),
        Outer((Inner(np.zeros(3)),)),
        Outer((Inner(np.zeros(3)), Inner(np.ones(2))), rate=120.0),
        Outer((Inner(np.zeros(3)), Inner(np.ones(2))), extra=[1]),
        Outer((Inner(np.zeros(3, np.float32)), Inner(np.ones(2)))),
    ):
        assert fingerprint(changed) != fingerprint(base)


def test_compose_json_gives_both_wrists_of_two_wrist_captures(tmp_path, schemas, web_static):
    from starlette.testclient import TestClient

    from mdb.compose import compose_items
    from mdb.ingest import IngestOptions, ingest
    from mdb.web.app import create_app

    db = tmp_path / "both.sqlite"
    captures = Path(__file__).resolve().parents[2] / "examples" / "captures"
    with Store(db) as store:
        ingest(
            store,
            [captures / "131_01.bvh", captures / "131_03.bvh"],
            IngestOptions(workers=1, effector="both"),
        )
        comp = compose_items(store, ["131_01", "131_03"])
    app = create_app(db, cache_dir=tmp_path / "cache", static_dir=web_static)
    with TestClient(app, base_url="http://localhost") as client:
        r = client.get("/compose.json?item=131_01&item=131_03")
    assert r.status_code == 200, r.text
    body = r.json()
    validate(body, schemas["compose"])
    assert [p["side"] for p in body["paths"]] == ["R", "L"]
    for got, side in zip(body["paths"], comp.sides, strict=True):
        np.testing.assert_allclose(got["points"], side.coords[:, :3])
        np.testing.assert_allclose(got["times"], side.times)
    assert body["paths"][0]["points"] == body["path"]["points"]
