"""Renders a user can wait for: progress (frames done / total), cancelling a render nobody
waits for, and the render cache's size bound (least recently used out first)."""

from __future__ import annotations

import os
import socket
import threading
import time
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np
import pytest

from mdb.store import Store
from mdb.web.render_cache import Progress, RenderCache, RenderCancelled
from tests.web.conftest import VIDEO_SIZE, free_port, validate


def wait_for(check, *, timeout: float = 60.0, every: float = 0.02) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = check()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"not within {timeout} s")


# ------------------------------------------------------------------- the cache alone


def slow_render(frames: int, delay: float, seen: list[int] | None = None):
    def render(out: Path, progress: Progress) -> None:
        progress.stage("preparing")
        for i in range(frames + 1):
            progress(i, frames)
            if seen is not None:
                seen.append(i)
            time.sleep(delay)
        out.write_bytes(b"x" * frames)

    return render


def test_progress_is_reported_while_rendering(tmp_path):
    cache = RenderCache(tmp_path)
    target = cache.target("v", {"a": 1}, ".mp4")
    assert cache.status(target).stage == "missing"
    seen: list[Any] = []
    worker = threading.Thread(
        target=lambda: cache.get_tracked("v", {"a": 1}, ".mp4", slow_render(40, 0.01))
    )
    worker.start()
    while worker.is_alive():
        seen.append(cache.status(target))
        time.sleep(0.005)
    worker.join()
    rendering = [s for s in seen if s.stage == "rendering"]
    assert rendering, seen
    assert all(s.total == 40 and 0 <= s.done <= 40 for s in rendering)
    done = [s.done for s in rendering]
    assert done == sorted(done) and done[-1] > done[0]
    assert cache.status(target).stage == "cached"
    assert cache.renders == {"v": 1}


def test_the_last_waiter_leaving_cancels_the_render(tmp_path):
    cache = RenderCache(tmp_path)
    key = {"a": 2}
    target = cache.target("v", key, ".mp4")
    seen: list[int] = []
    ticket = cache.join(target)
    errors: list[BaseException] = []

    def run() -> None:
        try:
            cache.get_tracked("v", key, ".mp4", slow_render(1000, 0.005, seen))
        except BaseException as exc:
            errors.append(exc)

    worker = threading.Thread(target=run)
    worker.start()
    wait_for(lambda: len(seen) > 5)
    cache.leave(target, ticket, gone=True)
    worker.join(10)
    assert not worker.is_alive()
    assert len(errors) == 1 and isinstance(errors[0], RenderCancelled)
    assert len(seen) < 1000  # stopped between frames, long before the end
    assert list(tmp_path.iterdir()) == []  # no file, no temporary file
    assert cache.cancelled == {"v": 1} and cache.renders == {}
    assert cache.status(target).stage == "missing"
    # asked again, it renders from the start and to the end
    cache.get_tracked("v", key, ".mp4", slow_render(3, 0.0))
    assert cache.status(target).stage == "cached"


def test_a_render_left_before_it_started_never_starts(tmp_path):
    cache = RenderCache(tmp_path)
    key = {"a": 5}
    target = cache.target("v", key, ".mp4")
    ticket = cache.join(target)
    cache.leave(target, ticket, gone=True)  # the client left while the request was queued
    with pytest.raises(RenderCancelled):
        cache.get_tracked("v", key, ".mp4", lambda out, p: pytest.fail("rendered"))
    assert cache.cancelled == {"v": 1} and cache.status(target).stage == "missing"
    cache.get_tracked("v", key, ".mp4", slow_render(1, 0.0))  # asked again: rendered
    assert cache.status(target).stage == "cached"


def test_busy_leaves_no_job_behind(tmp_path):
    from mdb.web.params import Busy

    cache = RenderCache(tmp_path, max_renders=1)
    assert cache._slots.acquire(blocking=False)
    try:
        with pytest.raises(Busy):
            cache.get("f", {"a": 6}, ".png", lambda out: pytest.fail("rendered"))
    finally:
        cache._slots.release()
    assert cache.status(cache.target("f", {"a": 6}, ".png")).stage == "missing"


def test_a_render_goes_on_while_someone_still_waits(tmp_path):
    cache = RenderCache(tmp_path)
    key = {"a": 3}
    target = cache.target("v", key, ".mp4")
    seen: list[int] = []
    first, second = cache.join(target), cache.join(target)
    worker = threading.Thread(
        target=lambda: cache.get_tracked("v", key, ".mp4", slow_render(30, 0.005, seen))
    )
    worker.start()
    wait_for(lambda: len(seen) > 2)
    cache.leave(target, first, gone=True)
    assert cache.status(target).waiters == 1
    worker.join(10)
    cache.leave(target, second, gone=False)
    assert target.is_file() and cache.renders == {"v": 1} and cache.cancelled == {}
    assert seen[-1] == 30


def test_a_finished_request_does_not_cancel(tmp_path):
    cache = RenderCache(tmp_path)
    target = cache.target("v", {"a": 4}, ".mp4")
    ticket = cache.join(target)
    cache.get_tracked("v", {"a": 4}, ".mp4", slow_render(2, 0.0))
    cache.leave(target, ticket, gone=True)  # left after its answer: nothing to cancel
    assert target.is_file() and cache.cancelled == {}


def write(cache: RenderCache, name: str, size: int, age: float) -> Path:
    cache.folder.mkdir(parents=True, exist_ok=True)
    path = cache.folder / name
    path.write_bytes(b"x" * size)
    t = time.time() - age
    os.utime(path, (t, t))
    return path


def test_the_cache_keeps_under_its_bound_least_recently_used_first(tmp_path):
    cache = RenderCache(tmp_path / "c", max_bytes=2500)
    old = write(cache, "old.mp4", 1000, 300)
    mid = write(cache, "mid.mp4", 1000, 200)
    new = write(cache, "new.mp4", 1000, 100)
    assert cache.size() == 3000
    removed = cache.trim()
    assert removed == [old] and cache.size() == 2000
    # serving a file from the cache makes it the most recently used
    key = {"b": 1}
    used = cache.target("v", key, ".mp4")
    used.write_bytes(b"y" * 400)
    os.utime(used, (time.time() - 1000, time.time() - 1000))
    assert cache.get("v", key, ".mp4", lambda out: pytest.fail("rendered again")) == used
    # a new render of 900 bytes: 3300 in all, so the oldest go until it fits
    got = cache.get("v", {"b": 2}, ".mp4", lambda out: out.write_bytes(b"z" * 900))
    assert got.is_file() and used.is_file()
    assert not mid.exists() and new.is_file()
    assert cache.size() == 2300 <= cache.max_bytes


def test_a_file_larger_than_the_bound_is_still_served(tmp_path):
    cache = RenderCache(tmp_path, max_bytes=10)
    write(cache, "older.png", 5, 50)
    got = cache.get("f", {"c": 1}, ".png", lambda out: out.write_bytes(b"q" * 100))
    assert got.is_file() and [p.name for p in tmp_path.iterdir()] == [got.name]


def test_no_bound_keeps_everything(tmp_path):
    cache = RenderCache(tmp_path)
    for i in range(3):
        write(cache, f"{i}.png", 100, i)
    assert cache.trim() == [] and cache.size() == 300


def test_create_app_trims_at_start_and_refuses_a_negative_limit(web_db, tmp_path, web_static):
    from mdb.errors import InvalidInputError
    from mdb.web.app import create_app

    folder = tmp_path / "cache"
    folder.mkdir()
    for i in range(4):
        (folder / f"{i}.png").write_bytes(b"x" * 100)
        os.utime(folder / f"{i}.png", (1000 + i, 1000 + i))
    app = create_app(web_db, cache_dir=folder, static_dir=web_static, cache_limit=250)
    assert app.state.service.cache.max_bytes == 250
    assert sorted(p.name for p in folder.iterdir()) == ["2.png", "3.png"]
    with pytest.raises(InvalidInputError, match="cache limit"):
        create_app(web_db, cache_dir=folder, static_dir=web_static, cache_limit=-1)


def test_serve_passes_the_cache_limit(runner, web_db, monkeypatch):
    import uvicorn

    from mdb.cli import main

    ran: dict = {}
    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: ran.update(kw, app=app))
    args = ["serve", "--port", str(free_port()), "--cache-limit", "123456"]
    result = runner.invoke(main, ["--db", str(web_db), *args])
    assert result.exit_code == 0, result.output
    assert ran["app"].state.service.cache.max_bytes == 123456
    result = runner.invoke(main, ["--db", str(web_db), "serve", "--cache-limit", "-5"])
    assert result.exit_code == 2


# ------------------------------------------------------------- the renderer's callback


def test_render_reports_every_frame(web_db, tmp_path):
    from mdb.smm import play_tracks
    from mdb.smm.player import clip_tracks
    from mdb.smm.render import render

    with Store(web_db) as store:
        tracks = clip_tracks(store, "gait")
        clip = store.clip("gait")
    result = play_tracks(tracks[:1], controller="knn", profile="linear", up=clip.vertical)
    calls: list[tuple[int, int]] = []
    stats = render(
        result, tmp_path / "v.mp4", width=64, height=48, progress=lambda d, t: calls.append((d, t))
    )
    n = stats.frames
    assert calls == [(i, n) for i in range(n + 1)]

    class Stop(Exception):
        pass

    def stop(done: int, total: int) -> None:
        if done == 3:
            raise Stop

    with pytest.raises(Stop):
        render(result, tmp_path / "w.mp4", width=64, height=48, progress=stop)


# ------------------------------------------------------------ through a real server


@pytest.fixture()
def fresh_server(web_db, tmp_path, web_static):
    """A real uvicorn over the examples with an empty cache: (base URL, app)."""
    import uvicorn

    from mdb.web.app import create_app

    app = create_app(
        web_db,
        cache_dir=tmp_path / "cache",
        static_dir=web_static,
        video_size=VIDEO_SIZE,
        max_render_seconds=10.0,
    )
    port = free_port()
    server = uvicorn.Server(
        uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", access_log=False)
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    wait_for(lambda: server.started, timeout=30)
    yield f"http://127.0.0.1:{port}", app
    server.should_exit = True
    thread.join(30)


def test_progress_route_and_a_cancel_by_leaving(fresh_server, schemas):
    import httpx

    base, app = fresh_server
    cache = app.state.service.cache
    url = "/clips/131_01/video.mp4"  # 8.3 s: 250 frames
    with httpx.Client(base_url=base, timeout=30) as c:
        first = c.get("/clips/131_01/video/progress.json").json()
        validate(first, schemas["progress"])
        assert first == {"stage": "missing", "frames_done": 0, "frames_total": 0, "waiters": 0}
        # a client asks for the video, then goes away while it renders
        u = urlsplit(base)
        sock = socket.create_connection((u.hostname, u.port), timeout=30)
        sock.sendall(f"GET {url} HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n".encode())

        def rendering() -> dict | None:
            p = c.get("/clips/131_01/video/progress.json").json()
            return p if p["stage"] == "rendering" and p["frames_done"] > 0 else None

        p = wait_for(rendering, timeout=120, every=0.05)
        validate(p, schemas["progress"])
        with Store(app.state.service.db) as store:
            duration = store.clip("131_01").duration
        assert p["frames_total"] == len(np.arange(0.0, duration + 1e-9, 1 / 30))
        assert p["waiters"] == 1 and p["frames_done"] < p["frames_total"]
        sock.close()
        wait_for(lambda: cache.cancelled.get("video") == 1, timeout=30)
        after = c.get("/clips/131_01/video/progress.json").json()
        assert after["stage"] == "missing"
        assert not any(cache.folder.glob("*.mp4")) and not any(cache.folder.glob(".render-*"))
        assert cache.renders.get("video", 0) == 0
        # a client that waits gets the whole video, and the progress says cached
        r = c.get("/clips/gait/video.mp4")
        assert r.status_code == 200 and r.content[4:8] == b"ftyp"
        assert c.get("/clips/gait/video/progress.json").json()["stage"] == "cached"
        assert cache.renders["video"] == 1


def test_progress_polls_do_not_compose_again(client, monkeypatch):
    """The page polls every 400 ms: the job (composing, queries included) is made once per
    database state, and the answer is the same."""
    import mdb.compose

    calls = []
    real = mdb.compose.compose

    def counting(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(mdb.compose, "compose", counting)
    url = "/compose/video/progress.json?item=gait&item=pig_motion"
    answers = [client.get(url).json() for _ in range(3)]
    assert len(calls) == 1
    assert answers[0] == answers[1] == answers[2]


def test_composition_progress_route(client, schemas):
    r = client.get("/compose/video/progress.json?item=gait&item=pig_motion")
    assert r.status_code == 200 and r.headers["cache-control"] == "no-store"
    validate(r.json(), schemas["progress"])
    assert client.get("/compose/video/progress.json?item=gait").status_code == 400
    assert client.get("/clips/nope/video/progress.json").status_code == 404
    long = client.get("/clips/tennis_serve/video/progress.json")  # longer than the bound
    assert long.status_code == 413
