"""The page of ``mdb serve`` in a real browser, used as a person would use it.

Playwright for Python drives Debian's ``chromium`` (never ``playwright install``) against the
real app (``mdb.web.app.create_app``) served by uvicorn on a free loopback port, on the
examples database (the ``server``, ``browser`` and ``page`` fixtures of ``conftest.py``,
built on ``tests/web/browser.py``). Videos are rendered on demand by the backend, so the
tests open the short clips (``gait``, ``pig_motion``). Without ``/usr/bin/chromium`` the
module skips, except in CI (``CI`` set), where ``.ci/run`` installs it and its absence is a
failure.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from tests.web.browser import (
    OTHER,
    SHORT,
    colour_pixels,
    json_at,
    key_of,
    require_chromium,
    serving,
)

QUERY_RGB = (0x1F, 0x4E, 0x8C)  # theme.js LIGHT.query
RESULT_RGB = (0x9A, 0x3C, 0x00)  # theme.js LIGHT.compare

require_chromium()

from playwright.sync_api import Browser, Page  # noqa: E402

_json = json_at
_key = key_of
_colour_pixels = colour_pixels


def _names(page: Page) -> list[str]:
    return page.locator("#clip-list li > a").all_inner_texts()


def _slide(page: Page, t: float) -> None:
    """Move the time slider as a person's drag does: set the value, fire ``input``."""
    page.eval_on_selector(
        "#time-slider",
        "(s, t) => { s.value = String(t); s.dispatchEvent(new Event('input', {bubbles: true})); }",
        t,
    )


def _open_clip(page: Page, server: str, name: str) -> None:
    page.goto(f"{server}/clips/{_key(name)}")
    page.wait_for_selector("body[data-ready]")
    page.wait_for_selector("#similar-list li")


def test_search_and_facets_change_the_list(page: Page, server: str) -> None:
    everything = _json(server, "/clips.json")
    page.goto(f"{server}/clips")
    page.wait_for_selector("#clip-list li")
    assert _names(page) == sorted(c["name"] for c in everything["clips"])
    assert len(_names(page)) == everything["total"] == 5

    page.fill("#search", "serve")  # debounced: the list changes a moment later
    page.wait_for_function("document.querySelectorAll('#clip-list li').length === 1")
    assert _names(page) == ["tennis_serve"]
    assert "q=serve" in page.url
    page.fill("#search", "")
    page.wait_for_function("document.querySelectorAll('#clip-list li').length === 5")

    bvh = page.locator('#facets [data-facet="format"][data-value="bvh"]')
    assert bvh.locator(".count").inner_text() == "2"
    bvh.click()
    page.wait_for_function("document.querySelectorAll('#clip-list li').length === 2")
    assert _names(page) == ["131_01", "131_03"]
    # Facet counts are over the filtered set: only bvh is left, at 120 Hz.
    rates = page.locator('#facets [data-facet="rate"]')
    assert rates.count() == 1
    assert rates.get_attribute("data-value") == "120"
    page.locator('#facets [data-facet="format"][data-value="bvh"]').click()  # off again
    page.wait_for_function("document.querySelectorAll('#clip-list li').length === 5")


def test_more_loads_the_next_page(page: Page, server: str) -> None:
    page.goto(f"{server}/clips?limit=2")
    page.wait_for_selector("#clip-list li")
    assert _names(page) == ["131_01", "131_03"]
    assert page.is_visible("#more")
    page.click("#more")
    page.wait_for_function("document.querySelectorAll('#clip-list li').length === 4")
    page.click("#more")
    page.wait_for_function("document.querySelectorAll('#clip-list li').length === 5")
    assert _names(page) == ["131_01", "131_03", "gait", "pig_motion", "tennis_serve"]
    assert page.is_hidden("#more")


def test_slider_moves_the_marker_and_the_video(page: Page, server: str) -> None:
    clip = _json(server, f"/clips/{_key(SHORT)}.json?max_samples=2000")
    start = clip["start_time"]
    _open_clip(page, server, SHORT)
    assert page.inner_text("#clip-name") == SHORT
    slider = page.locator("#time-slider")
    assert float(slider.get_attribute("min") or "nan") == pytest.approx(start)
    assert float(slider.get_attribute("max") or "nan") == pytest.approx(
        clip["samples"]["times"][-1]
    )
    page.wait_for_function("document.getElementById('video').readyState >= 1", timeout=60_000)

    before = np.array(page.evaluate("window.mdbView.markerPosition()"))
    assert before == pytest.approx(clip["samples"]["points"][0], abs=1e-6)
    t = start + 1.2
    _slide(page, t)
    after = np.array(page.evaluate("window.mdbView.markerPosition()"))
    times = np.array(clip["samples"]["times"])
    points = np.array(clip["samples"]["points"])
    expected = [np.interp(t, times, points[:, i]) for i in range(3)]
    assert np.linalg.norm(after - before) > 0.01  # metres
    assert after == pytest.approx(expected, abs=1e-5)
    assert page.inner_text("#time-readout") == f"{t:.2f} s"
    current = page.evaluate("document.getElementById('video').currentTime")
    assert current == pytest.approx(t - start, abs=0.05)

    # Playing the video moves the slider (and the marker) along.
    _slide(page, start)
    page.evaluate("document.getElementById('video').play()")
    page.wait_for_function(
        f"Number(document.getElementById('time-slider').value) > {start + 0.3}", timeout=20_000
    )
    page.evaluate("document.getElementById('video').pause()")
    t_now = float(slider.input_value())
    moved = np.array(page.evaluate("window.mdbView.markerPosition()"))
    assert moved == pytest.approx(
        [np.interp(t_now, times, points[:, i]) for i in range(3)], abs=1e-5
    )


def test_similar_panel_compare_and_open(page: Page, server: str) -> None:
    similar = _json(server, f"/clips/{_key(SHORT)}/similar.json?k=10")
    _open_clip(page, server, SHORT)
    items = page.locator("#similar-list li")
    assert items.count() == len(similar["results"]) > 0
    assert [items.nth(i).get_attribute("data-key") for i in range(items.count())] == [
        r["key"] for r in similar["results"]
    ]
    overlay = page.locator("#overlay")
    blank = overlay.screenshot()
    assert _colour_pixels(blank, QUERY_RGB) == 0
    assert _colour_pixels(blank, RESULT_RGB) == 0

    chosen = page.locator(f'#similar-list li[data-key="{_key(OTHER)}"]')
    chosen.locator("button.compare").click()
    page.wait_for_function(f"document.body.dataset.overlay === {json.dumps(_key(OTHER))}")
    drawn = overlay.screenshot()
    # Two curves 2.5 px wide across a ~700 px plot: hundreds of pixels each.
    assert _colour_pixels(drawn, QUERY_RGB) > 300
    assert _colour_pixels(drawn, RESULT_RGB) > 300

    chosen.locator("a").click()
    page.wait_for_url(f"{server}/clips/{_key(OTHER)}")
    page.wait_for_selector("body[data-ready]")
    assert page.inner_text("#clip-name") == OTHER
    page.wait_for_selector("#similar-list li")


def test_part_query_finds_segments(page: Page, server: str) -> None:
    clip = _json(server, f"/clips/{_key(SHORT)}.json?max_samples=2000")
    start, end = clip["start_time"] + 0.4, clip["start_time"] + 1.4
    expected = _json(server, f"/clips/{_key(SHORT)}/segments.json?start={start}&end={end}&k=10")
    _open_clip(page, server, SHORT)
    page.fill("#seg-start", f"{start:.2f}")
    _slide(page, end)
    page.click("#seg-end-now")  # the end from the slider's time
    assert float(page.input_value("#seg-end")) == pytest.approx(end, abs=0.005)
    page.click("#find-segments")
    page.wait_for_function(
        "document.getElementById('similar-title').textContent.includes('Segments')"
    )
    page.wait_for_function("document.body.dataset.similar === '2'")
    keys = page.locator("#similar-list li").evaluate_all("els => els.map(e => e.dataset.key)")
    assert keys == [r["key"] for r in expected["results"]]
    assert page.is_visible("#find-similar")
    page.locator("#similar-list li button.compare").first.click()
    page.wait_for_function("document.body.dataset.overlay !== undefined")
    drawn = page.locator("#overlay").screenshot()
    assert _colour_pixels(drawn, QUERY_RGB) > 150
    assert _colour_pixels(drawn, RESULT_RGB) > 150


def test_compose_two_clips_and_play(page: Page, server: str) -> None:
    expected = _json(server, f"/compose.json?item={SHORT}&item={OTHER}")
    page.goto(f"{server}/compose")
    for name in (SHORT, OTHER):
        page.fill("#compose-input", name)
        page.click("#compose-add")  # checked by /compose/check.json, then added
        page.wait_for_selector(f'#compose-items li[data-item="{name}"]')
    assert page.locator("#compose-items li").evaluate_all(
        "els => els.map(e => e.dataset.item)"
    ) == [SHORT, OTHER]
    page.click("#compose-preview")
    page.wait_for_selector("body[data-preview]")
    summary = page.inner_text("#compose-summary")
    assert f"{expected['duration']:.2f} s" in summary
    # gait is in the room's frame: the next piece is translated to meet it, nothing cut
    assert expected["placement"] != "body" and "next piece moved" in summary
    assert "for closer postures" not in summary
    assert page.is_hidden("#error")

    page.click("#compose-render")
    page.wait_for_function(
        "(() => { const v = document.getElementById('compose-video');"
        " return v.readyState >= 2 && v.duration > 0; })()",
        timeout=60_000,
    )
    src = page.get_attribute("#compose-video", "src") or ""
    assert src == f"/compose/video.mp4?item={SHORT}&item={OTHER}"
    duration = page.evaluate("document.getElementById('compose-video').duration")
    assert duration == pytest.approx(expected["duration"], abs=0.5)


def test_api_errors_are_shown(page: Page, server: str) -> None:
    page.goto(f"{server}/compose?item={SHORT}&item=no_such_clip")
    page.wait_for_selector("#error:not([hidden])")
    message = page.inner_text("#error")
    assert "no_such_clip" in message
    page.goto(f"{server}/compose")
    page.fill("#compose-input", SHORT)
    page.click("#compose-add")
    page.click("#compose-preview")  # one item is not a composition
    page.wait_for_selector("#error:not([hidden])")
    assert "2 to 8 items" in page.inner_text("#error")


def test_render_progress_is_shown_and_leaving_cancels(page: Page, server: str) -> None:
    """An uncached clip's video: the page shows frames done / total while it renders, then
    plays it; a page left while its video renders cancels that render."""
    frames = len(np.arange(0.0, _json(server, "/clips/131_01.json")["duration"] + 1e-9, 1 / 30))
    page.goto(f"{server}/clips/131_01")
    page.wait_for_function("document.body.dataset.renderProgress", timeout=120_000)
    done, total = map(int, page.evaluate("document.body.dataset.renderProgress").split("/"))
    assert total == frames and 0 <= done <= total
    note = page.locator("#video-note").inner_text()
    assert "Rendering the video:" in note or "Rendered" in note, note
    page.wait_for_function("document.getElementById('video').readyState >= 1", timeout=120_000)
    assert page.locator("#video-progress").is_hidden()
    assert "Rendered by the SMM" in page.locator("#video-note").inner_text()
    assert _json(server, "/clips/131_01/video/progress.json")["stage"] == "cached"

    # another uncached clip, left while it renders: the service stops rendering it
    page.goto(f"{server}/clips/131_03")
    page.wait_for_function("document.body.dataset.renderProgress", timeout=120_000)
    page.goto(f"{server}/clips")
    deadline = time.monotonic() + 30
    stage = None
    while time.monotonic() < deadline:
        stage = _json(server, "/clips/131_03/video/progress.json")["stage"]
        if stage == "missing":
            break
        time.sleep(0.1)
    assert stage == "missing", stage


def test_skeleton_is_drawn_and_follows_the_slider(page: Page, server: str) -> None:
    """pig_motion's markers and landmark segments are drawn from its capture file, under the
    path, and move with the slider to the pose skeleton.json gives at that time."""
    body = _json(server, f"/clips/{OTHER}/skeleton.json?max_frames=300")
    page.goto(f"{server}/clips/{OTHER}")
    page.wait_for_function("document.body.dataset.skeleton === 'capture'", timeout=60_000)
    note = page.locator("#skeleton-note").inner_text()
    assert note.startswith("Skeleton from the capture file: read from pig_motion.c3d"), note
    bone = (110, 124, 141)  # theme.js LIGHT.bone at opacity 0.85 over the background
    assert _colour_pixels(page.locator("#view3d").screenshot(), bone, tol=25) > 50
    i, j = body["edges"][0]
    for k in (0, len(body["times"]) // 2, len(body["times"]) - 1):
        t = body["times"][k]
        page.evaluate(f"window.mdbView.setTime({t})")
        drawn = page.evaluate(
            "Array.from(window.mdbView.view.skeleton.boneLines.geometry.attributes.position.array"
            ".slice(0, 6))"
        )
        want = body["frames"][k][i] + body["frames"][k][j]
        np.testing.assert_allclose(drawn, want, atol=1e-4)


def _open_without_video(page: Page, server: str, name: str) -> dict:
    """Open a clip's page with its video refused; its clip JSON."""
    clip = _json(server, f"/clips/{_key(name)}.json?max_samples=2000")
    page.route("**/video.mp4", lambda r: r.abort())
    page.goto(f"{server}/clips/{_key(name)}")
    page.wait_for_function("document.body.dataset.ready === '1'", timeout=60_000)
    page.wait_for_function("document.getElementById('video').error !== null", timeout=60_000)
    page.locator("#view3d").click()  # focus on the page, not on a field
    return clip


def _transport(page: Page) -> dict:
    return page.evaluate("window.mdbView.transport()")


def _marker_at(page: Page, clip: dict, t: float) -> None:
    times = np.array(clip["samples"]["times"])
    points = np.array(clip["samples"]["points"])
    got = np.array(page.evaluate("window.mdbView.markerPosition()"))
    want = [np.interp(t, times, points[:, i]) for i in range(3)]
    assert got == pytest.approx(want, abs=1e-5)
    assert float(page.locator("#time-slider").input_value()) == pytest.approx(t, abs=1e-6)


def test_transport_keys_move_the_marker_with_no_video(page: Page, server: str) -> None:
    """With the video refused, the page's own transport plays, pauses, steps frames, plays
    backward, loops and changes speed from the keyboard; the marker, the slider and the
    overlay's cursor follow."""
    clip = _open_without_video(page, server, OTHER)
    start, frame = clip["samples"]["times"][0], 1 / clip["rate"]

    def state() -> dict:
        return _transport(page)

    def marker_at(t: float) -> None:
        _marker_at(page, clip, t)

    page.keyboard.press("Space")
    page.wait_for_function(f"window.mdbView.transport().t > {start + 0.3}", timeout=20_000)
    assert state()["playing"] and page.inner_text("#play") == "Pause"
    page.keyboard.press("k")
    s = state()
    assert not s["playing"] and page.inner_text("#play") == "Play"
    marker_at(s["t"])
    page.wait_for_timeout(300)
    assert state()["t"] == s["t"]  # paused stays put

    page.keyboard.press("ArrowRight")
    assert state()["t"] == pytest.approx(s["t"] + frame)
    marker_at(state()["t"])
    page.keyboard.press("ArrowLeft")
    page.keyboard.press("ArrowLeft")
    assert state()["t"] == pytest.approx(s["t"] - frame)
    marker_at(state()["t"])

    # J plays backward, L forward, L again faster
    before = state()["t"]
    page.keyboard.press("j")
    page.wait_for_function(f"window.mdbView.transport().t < {before - 0.1}", timeout=20_000)
    assert state()["direction"] == -1
    page.keyboard.press("l")
    assert state()["direction"] == 1 and state()["speed"] == 1
    page.keyboard.press("l")
    assert state()["speed"] == 1.5
    page.keyboard.press("Space")
    assert not state()["playing"]
    page.select_option("#speed", "0.25")
    assert state()["speed"] == 0.25


def test_transport_loops_stops_at_the_end_and_moves_the_cursor(page: Page, server: str) -> None:
    clip = _open_without_video(page, server, OTHER)
    start, end = clip["samples"]["times"][0], clip["samples"]["times"][-1]

    def state() -> dict:
        return _transport(page)

    def marker_at(t: float) -> None:
        _marker_at(page, clip, t)

    # loop: played past the end, it goes on from the start
    page.check("#loop")
    page.evaluate(f"window.mdbView.setTime({end - 0.05})")
    page.select_option("#speed", "2")
    page.locator("#view3d").click()
    page.keyboard.press("Space")
    page.wait_for_function(f"window.mdbView.transport().t < {start + 1.0}", timeout=20_000)
    assert state()["playing"]
    page.keyboard.press("k")

    # without loop, playing stops at the end
    page.uncheck("#loop")
    page.evaluate(f"window.mdbView.setTime({end - 0.1})")
    page.locator("#view3d").click()
    page.keyboard.press("Space")
    page.wait_for_function("!window.mdbView.transport().playing", timeout=20_000)
    assert state()["t"] == pytest.approx(end)
    marker_at(end)

    # the overlay's cursor follows the time once a comparison is drawn
    page.locator("#similar-list li button.compare").first.click()
    page.wait_for_function("document.getElementById('overlay').dataset.cursor", timeout=20_000)
    x0 = int(page.evaluate("document.getElementById('overlay').dataset.cursor"))
    page.evaluate(f"window.mdbView.setTime({start + 0.5})")
    x1 = int(page.evaluate("document.getElementById('overlay').dataset.cursor"))
    assert x1 < x0


def _project_content(page: Page) -> list[list[float]]:
    """The 8 corners of what the 3-D view draws, in normalised device coordinates."""
    return page.evaluate(
        """() => {
          const v = window.mdbView.view;
          v.inner.updateWorldMatrix(true, true);
          const box = v.contentBox().applyMatrix4(v.inner.matrixWorld);
          const out = [];
          for (const x of [box.min.x, box.max.x])
            for (const y of [box.min.y, box.max.y])
              for (const z of [box.min.z, box.max.z]) {
                const p = box.min.clone().set(x, y, z).project(v.camera);
                out.push([p.x, p.y]);
              }
          return out;
        }"""
    )


@pytest.mark.parametrize("width", [1280, 390])
def test_the_view_has_a_grid_a_scale_and_fits_its_canvas(
    browser: Browser, server: str, width: int
) -> None:
    """The grid's size and a scale bar are shown; the camera fits everything drawn inside
    the canvas at a desktop and a phone width."""
    context = browser.new_context(viewport={"width": width, "height": 800})
    try:
        page = context.new_page()
        page.route("**/video.mp4", lambda r: r.abort())
        page.goto(f"{server}/clips/{_key('tennis_serve')}")
        page.wait_for_function("document.body.dataset.skeleton", timeout=60_000)
        grid = page.inner_text("#grid-label")
        assert grid.startswith("grid: ") and " squares, " in grid and grid.endswith(" across")
        cell = float(page.get_attribute("#view3d", "data-grid-cell") or "nan")
        assert any(np.isclose(cell, m * 10.0**k) for m in (1, 2, 5) for k in range(-3, 2))
        label = page.inner_text("#scale-label")
        assert label.split()[-1] in ("mm", "cm", "m")
        bar = page.evaluate("document.getElementById('scale-bar').getBoundingClientRect().width")
        assert 20 < bar <= 121
        corners = np.array(_project_content(page))
        assert np.all(np.abs(corners) <= 1.0), corners
        assert "right wrist (this clip)" in page.inner_text("#wrist-legend")
    finally:
        context.close()


@pytest.fixture(scope="module")
def both_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """pig_motion ingested with both wrists (pig_motion.R, pig_motion.L), served."""
    import shutil

    from mdb.ingest import IngestOptions, ingest
    from mdb.store import Store
    from mdb.web.app import create_app

    folder = tmp_path_factory.mktemp("both-e2e")
    root = Path(__file__).resolve().parents[2]
    shutil.copy(root / "examples" / "captures" / "pig_motion.c3d", folder / "pig_motion.c3d")
    db = folder / "mdb.sqlite"
    with Store(db) as store:
        ingest(store, [folder], IngestOptions(workers=1, effector="both"))
    app = create_app(db, cache_dir=folder / "cache", video_size=(320, 240))
    with serving(app) as url:
        yield url


def test_both_wrists_in_two_labelled_colours(browser: Browser, both_server: str) -> None:
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page = context.new_page()
        page.route("**/video.mp4", lambda r: r.abort())
        page.goto(f"{both_server}/clips/pig_motion.R")
        page.wait_for_function("document.body.dataset.partner === 'pig_motion.L'", timeout=60_000)
        legend = page.inner_text("#wrist-legend")
        assert "right wrist (this clip)" in legend
        assert "left wrist (pig_motion.L, dashed)" in legend
        shot = page.locator("#view3d").screenshot()
        assert _colour_pixels(shot, (0x9A, 0x3C, 0x00), tol=30) > 30  # theme.js partner
        body = _json(both_server, "/clips/pig_motion.R.json?max_samples=2000")
        t = body["samples"]["times"][len(body["samples"]["times"]) // 2]
        page.evaluate(f"window.mdbView.setTime({t})")
        k = body["samples"]["times"].index(t)
        got = page.evaluate(
            "window.mdbView.view.inner.children.filter(c => c.isMesh)"
            ".map(m => m.position.toArray())"
        )
        want = body["partner"]["points"][k]
        assert any(np.allclose(g, want, atol=1e-5) for g in got), (got, want)
    finally:
        context.close()
