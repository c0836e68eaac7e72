"""Fixtures of the web service tests (``tests/web/``), shared with the page's e2e tests.

Session-scoped, built once:

* ``web_db``: ``Path`` of a database ingested from ``examples/captures/`` through
  :func:`mdb.ingest.ingest` (five clips: ``131_01``, ``131_03`` (BVH, ~8-9 s), ``gait``
  (1.9 s), ``pig_motion`` (2.5 s), ``tennis_serve`` (21.8 s)), with its index files.
* ``web_static``: the folder of the page's files: ``mdb/web/static`` when it holds
  ``clips.html``, ``clip.html`` and ``compose.html``, else a temporary folder of minimal
  placeholder shells (nothing is ever written into ``mdb/web/static``).
* ``web_cache``: an empty cache folder for rendered videos and figures.
* ``web_app``: ``create_app(web_db, cache_dir=web_cache, static_dir=web_static,
  video_size=(320, 240), max_render_seconds=10.0)``.
* ``client``: a Starlette ``TestClient`` of ``web_app``.
* ``web_server``: the same app in a real uvicorn on a free loopback port (a thread); the
  value is its base URL, e.g. ``"http://127.0.0.1:40123"``.
* ``server``, ``browser``, ``page`` (per module, per module, per test): the browser tests'
  app on ``web_db`` in a real uvicorn with its own cache and 320x240 videos (its base URL),
  Debian's chromium through Playwright, and a fresh 1280x800 page that refuses (and fails
  the test on) any request beyond the service and any JavaScript error
  (``tests/web/browser.py``).
* ``schemas``: ``name -> JSON Schema`` of ``schemas/web-*.schema.json`` (``"clips"``,
  ``"clip"``, ``"query"``, ``"compose"``, ``"error"``); ``validate(data, schema)``
  (a plain function, imported from here) checks a response against one.
"""

from __future__ import annotations

import json
import socket
import threading
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from starlette.exceptions import StarletteDeprecationWarning

with warnings.catch_warnings():
    # Starlette's TestClient wants httpx2 (pyproject's test extra); with only httpx it warns
    # once, at import, that httpx is deprecated for it: the tests are the same either way.
    warnings.simplefilter("ignore", StarletteDeprecationWarning)
    import starlette.testclient  # noqa: F401

from mdb.ingest import IngestOptions, ingest
from mdb.store import Store

ROOT = Path(__file__).resolve().parents[2]
STATIC = ROOT / "mdb" / "web" / "static"
SHELLS = ("clips.html", "clip.html", "compose.html")
VIDEO_SIZE = (320, 240)


def validate(data: Any, schema: dict[str, Any]) -> None:
    """Raise ``jsonschema.ValidationError`` unless ``data`` fits ``schema``."""
    jsonschema.Draft202012Validator(schema).validate(data)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="session")
def web_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    db = tmp_path_factory.mktemp("web") / "mdb.sqlite"
    with Store(db) as store:
        summary = ingest(store, [ROOT / "examples" / "captures"], IngestOptions(workers=1))
    assert not summary.failed, summary.failed
    assert len(summary.clips) == 5, summary.clips
    return db


@pytest.fixture(scope="session")
def web_static(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if all((STATIC / name).is_file() for name in SHELLS):
        return STATIC
    folder = tmp_path_factory.mktemp("static")
    for name in SHELLS:
        (folder / name).write_text(
            f"<!doctype html><meta charset=utf-8><title>{name}</title><p>placeholder {name}\n"
        )
    return folder


@pytest.fixture(scope="session")
def web_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="session")
def web_app(web_db: Path, web_cache: Path, web_static: Path) -> Any:
    from mdb.web.app import create_app

    return create_app(
        web_db,
        cache_dir=web_cache,
        static_dir=web_static,
        video_size=VIDEO_SIZE,
        max_render_seconds=10.0,
    )


@pytest.fixture(scope="session")
def client(web_app: Any) -> Iterator[Any]:
    from starlette.testclient import TestClient

    with TestClient(web_app, base_url="http://127.0.0.1") as c:
        yield c


@pytest.fixture(scope="session")
def web_server(web_app: Any) -> Iterator[str]:
    import uvicorn

    port = free_port()
    config = uvicorn.Config(
        web_app, host="127.0.0.1", port=port, log_level="warning", access_log=False
    )
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, name="uvicorn", daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            pytest.fail("uvicorn did not start within 30 s")
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}"
    server.should_exit = True
    thread.join(timeout=30)


@pytest.fixture(scope="session")
def schemas() -> dict[str, dict[str, Any]]:
    out = {}
    for path in sorted((ROOT / "schemas").glob("web-*.schema.json")):
        schema = json.loads(path.read_text())
        jsonschema.Draft202012Validator.check_schema(schema)
        out[path.name[len("web-") : -len(".schema.json")]] = schema
    return out


@pytest.fixture(scope="module")
def server(web_db: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The real app on ``web_db`` for the browser tests, with its own cache folder."""
    from mdb.web.app import create_app
    from tests.web.browser import serving

    # Small videos render faster; the page scales them to its layout.
    app = create_app(web_db, cache_dir=tmp_path_factory.mktemp("web-cache"), video_size=VIDEO_SIZE)
    with serving(app) as url:
        yield url


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    from tests.web.browser import ARGS, CHROMIUM, require_chromium

    require_chromium()
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser: Any, server: str) -> Iterator[Any]:
    """A fresh browser context; any request beyond the service is refused and recorded (the
    page must work with no network: three.js is vendored, nothing comes from a CDN)."""
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    outside: list[str] = []

    def route(r: Any) -> None:
        url = r.request.url
        if url.startswith(server + "/") or url.startswith("data:"):
            r.continue_()
        else:
            outside.append(url)
            r.abort()

    context.route("**/*", route)
    pg = context.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    yield pg
    context.close()
    assert errors == [], f"JavaScript errors on the page: {errors}"
    assert outside == [], f"the page asked for files outside the service: {outside}"
