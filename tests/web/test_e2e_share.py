"""The page in a real browser, continued: links that restore what was shown, results that open
at their span, the A/B comparison in the 3-D view, the query by drawing, sortable columns,
compose names checked at entry, downloads, a phone-width layout and the dark scheme.

The browser, the server and the helpers are those of ``tests/web/browser.py`` and
``conftest.py``; without ``/usr/bin/chromium`` the module skips (fails in CI).
"""

from __future__ import annotations

import json
import urllib.parse
from typing import Any, Literal

import numpy as np
import pytest

from tests.web.browser import OTHER, SHORT, colour_pixels, json_at, key_of, require_chromium

require_chromium()

from playwright.sync_api import Browser, Page  # noqa: E402

_colour_pixels, _json, _key = colour_pixels, json_at, key_of


def _no_video(page: Page) -> None:
    page.route("**/video.mp4", lambda r: r.abort())


def _params(url: str) -> dict[str, str]:
    return dict(urllib.parse.parse_qsl(urllib.parse.urlsplit(url).query))


def _contrast(a: str, b: str) -> float:
    """WCAG 2 contrast ratio of two "#rrggbb" colours."""

    def lum(colour: str) -> float:
        c = [int(colour[i : i + 2], 16) / 255 for i in (1, 3, 5)]
        c = [x / 12.92 if x <= 0.03928 else ((x + 0.055) / 1.055) ** 2.4 for x in c]
        return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]

    hi, lo = sorted([lum(a), lum(b)], reverse=True)
    return (hi + 0.05) / (lo + 0.05)


# ------------------------------------------------------------------- shared links


def test_a_shared_link_restores_time_part_and_comparison(page: Page, server: str) -> None:
    _no_video(page)
    link = f"/clips/{OTHER}?t=1.2&start=0.5&end=1.7&compare={SHORT}&cstart=1.5&cend=2.6"
    page.goto(server + link)
    page.wait_for_selector("body[data-restored]", timeout=60_000)
    state = page.evaluate("window.mdbView.transport()")
    assert state["t"] == pytest.approx(1.2)
    assert page.inner_text("#similar-title") == "Segments like 0.50–1.70 s of this clip"
    assert page.evaluate("window.mdbView.compared()") == {"key": SHORT, "start": 1.5, "end": 2.6}
    assert page.evaluate("document.body.dataset.overlay") == SHORT
    # the page writes its own link once restored (debounced): wait for it, not for a race
    page.wait_for_function("document.body.dataset.url !== undefined", timeout=10_000)
    assert _params(page.url) == {
        "t": "1.200",
        "start": "0.500",
        "end": "1.700",
        "compare": SHORT,
        "cstart": "1.500",
        "cend": "2.600",
    }
    # B's marker is at B's time: its span start + (A's time - A's part start)
    clip_b = _json(server, f"/clips/{SHORT}.json?max_samples=2000")
    times = np.array(clip_b["samples"]["times"])
    b_pos = np.array(page.evaluate("window.mdbView.comparisonPosition()"))
    page.evaluate("window.mdbView.setTime(1.5)")
    b_later = np.array(page.evaluate("window.mdbView.comparisonPosition()"))
    moved = float(np.linalg.norm(b_later - b_pos))
    assert moved > 1e-3, "B's marker must move with the transport"
    assert times[0] <= 1.5 + 0.3 <= times[-1]
    # one time step is one WebGL drawing, however many objects it moves (A, B, skeletons)
    page.wait_for_function("document.body.dataset.comparedSkeleton")
    steps = page.evaluate(
        """async () => {
            const canvas = document.getElementById('view3d');
            const frame = () => new Promise((r) => requestAnimationFrame(() => r()));
            await frame(); await frame();
            const before = Number(canvas.dataset.renders);
            window.mdbView.setTime(1.4);
            await frame(); await frame();
            return Number(canvas.dataset.renders) - before;
        }"""
    )
    assert steps == 1
    page.evaluate("window.mdbView.setTime(1.5)")
    # a new time is written back into the link once it rests
    page.wait_for_function("new URLSearchParams(location.search).get('t') === '1.500'")
    assert page.evaluate("window.mdbView.shareURL()").endswith("cend=2.600")


def test_part_results_open_at_their_matched_span(page: Page, server: str) -> None:
    _no_video(page)
    page.goto(f"{server}/clips/{OTHER}?start=0.4&end=1.6")
    page.wait_for_selector("body[data-restored]", timeout=60_000)
    first = page.locator("#similar-list li").first
    href = first.locator("a.name").get_attribute("href") or ""
    key = first.get_attribute("data-key")
    params = _params(href)
    assert set(params) == {"t", "start", "end"}
    assert float(params["t"]) == float(params["start"]) < float(params["end"])
    first.locator("a.name").click()
    page.wait_for_selector("body[data-restored]", timeout=60_000)
    assert urllib.parse.urlsplit(page.url).path == f"/clips/{key}"
    assert page.evaluate("window.mdbView.transport().t") == pytest.approx(float(params["t"]))
    assert page.inner_text("#similar-title").startswith(
        f"Segments like {float(params['start']):.2f}–"
    )


# ------------------------------------------------------------------------ A/B view


@pytest.mark.parametrize("scheme", ["light", "dark"])
def test_ab_draws_both_clips_in_the_view_in_contrasting_styles(
    browser: Browser, server: str, scheme: Literal["light", "dark"]
) -> None:
    context = browser.new_context(viewport={"width": 1280, "height": 800}, color_scheme=scheme)
    try:
        page = context.new_page()
        _no_video(page)
        page.goto(f"{server}/clips/{OTHER}")
        page.wait_for_selector("body[data-restored]", timeout=60_000)
        item = page.locator(f'#similar-list li[data-key="{_key(SHORT)}"]')
        item.locator("button.compare").click()
        page.wait_for_function(f"document.body.dataset.overlay === {json.dumps(SHORT)}")
        colours: dict[str, Any] = page.evaluate("window.mdbView.colours()")
        assert colours["name"] == scheme
        for role in ("path", "query", "compare", "target", "marker", "partner", "span"):
            assert _contrast(colours[role], colours["background"]) >= 4.5, role
        for role in ("query", "compare"):
            assert _contrast(colours[role], colours["plotBackground"]) >= 4.5, role
        legend = page.inner_text("#ab-legend")
        assert "A: this clip" in legend and f"B: {SHORT}" in legend and "moved" in legend
        c = colours["compare"]
        rgb = (int(c[1:3], 16), int(c[3:5], 16), int(c[5:7], 16))
        shot = page.locator("#view3d").screenshot()
        assert _colour_pixels(shot, rgb, tol=30) > 30, "B's dashed path and square marker"
        background = page.evaluate("getComputedStyle(document.documentElement).backgroundColor")
        level = np.mean([int(v) for v in background.split("(")[1].rstrip(")").split(",")[:3]])
        assert (level < 60) if scheme == "dark" else (level > 200), background
        # the compared clip's skeleton comes too, in B's colour
        page.wait_for_function(f"document.body.dataset.comparedSkeleton === {json.dumps(SHORT)}")
    finally:
        context.close()


# ---------------------------------------------------------------------- drawing


def test_a_drawn_path_lists_clips_that_move_alike(page: Page, server: str) -> None:
    page.goto(f"{server}/clips")
    page.wait_for_selector("body[data-loaded]")
    page.click("#draw-panel summary")
    box = page.locator("#sketch").bounding_box()
    assert box is not None
    cx, cy, r = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2, box["height"] / 3
    page.mouse.move(cx + r, cy)
    page.mouse.down()
    for a in np.linspace(0, 2 * np.pi, 60):
        page.mouse.move(cx + r * np.cos(a), cy + r * np.sin(a))
        page.wait_for_timeout(12)
    page.mouse.up()
    page.wait_for_function("document.body.dataset.sketched === '1'", timeout=60_000)
    assert int(page.evaluate("document.body.dataset.sketchPoints")) >= 30
    links = page.locator("#sketch-results li a")
    assert links.count() >= 3
    for href in links.evaluate_all("as => as.map(a => a.getAttribute('href'))"):
        assert href.startswith("/clips/") and "t" in _params(href)
    assert "targets from" in page.inner_text("#sketch-note")
    # parts of clips: the same drawing, spans listed
    page.check('input[name="sketch-mode"][value="parts"]')
    page.click("#sketch-search")
    page.wait_for_function("document.body.dataset.sketched === '2'", timeout=60_000)
    href = page.locator("#sketch-results li a").first.get_attribute("href") or ""
    assert {"t", "start", "end"} <= set(_params(href))


# ------------------------------------------------------------- list and compose


def test_columns_sort_the_list_and_the_url_keeps_it(page: Page, server: str) -> None:
    everything = _json(server, "/clips.json")["clips"]
    by_duration = [c["name"] for c in sorted(everything, key=lambda c: c["duration"])]
    page.goto(f"{server}/clips")
    page.wait_for_selector("body[data-loaded]")
    page.click('.clip-head [data-sort="duration"]')
    page.wait_for_function("document.body.dataset.loaded === '2'")
    names = page.locator("#clip-list li > a").all_inner_texts()
    assert names == by_duration
    assert page.get_attribute('[data-sort="duration"]', "aria-sort") == "ascending"
    page.click('.clip-head [data-sort="duration"]')
    page.wait_for_function("document.body.dataset.loaded === '3'")
    assert page.locator("#clip-list li > a").all_inner_texts() == by_duration[::-1]
    assert _params(page.url) == {"sort": "duration", "order": "desc"}
    page.reload()
    page.wait_for_selector("body[data-loaded]")
    assert page.locator("#clip-list li > a").all_inner_texts() == by_duration[::-1]
    assert page.get_attribute('[data-sort="duration"]', "aria-sort") == "descending"


def test_compose_refuses_unknown_names_at_entry_with_suggestions(page: Page, server: str) -> None:
    page.goto(f"{server}/compose")
    page.fill("#compose-input", "giat")
    page.click("#compose-add")
    page.wait_for_function("document.body.dataset.refused === 'giat'")
    box = page.locator("#compose-entry-error")
    assert "no clip 'giat'; did you mean gait?" in box.inner_text()
    assert page.locator("#compose-items li").count() == 0
    box.locator("button", has_text="gait").click()
    page.wait_for_selector('#compose-items li[data-item="gait"]')
    assert box.is_hidden()
    page.fill("#compose-input", OTHER)
    page.click("#compose-add")
    page.wait_for_selector(f'#compose-items li[data-item="{OTHER}"]')
    csv = page.get_attribute("#dl-compose-csv", "href") or ""
    assert csv == f"/compose.csv?item=gait&item={OTHER}"
    assert page.get_attribute("#dl-compose-c3d", "href") == csv.replace(".csv", ".c3d")


def test_clip_downloads_are_linked(page: Page, server: str) -> None:
    _no_video(page)
    page.goto(f"{server}/clips/{SHORT}")
    page.wait_for_selector("body[data-ready]")
    for id_, file in [
        ("dl-capture", "capture"),
        ("dl-samples-csv", "samples.csv"),
        ("dl-targets-json", "targets.json"),
    ]:
        assert page.get_attribute(f"#{id_}", "href") == f"/clips/{SHORT}/{file}"
    with page.expect_download() as info:
        page.click("#dl-samples-csv")
    assert info.value.suggested_filename == f"{SHORT}.samples.csv"


# ----------------------------------------------------------------- narrow layout


@pytest.mark.parametrize(
    "path", ["/clips", f"/clips/{OTHER}", "/compose?item=gait&item=pig_motion"]
)
def test_every_page_fits_a_phone_width(browser: Browser, server: str, path: str) -> None:
    """At 390 px nothing is wider than the screen (no sideways scrolling) and the main
    controls are on screen and usable."""
    context = browser.new_context(viewport={"width": 390, "height": 844}, device_scale_factor=2)
    try:
        page = context.new_page()
        _no_video(page)
        page.goto(server + path)
        page.wait_for_load_state("networkidle")
        width = page.evaluate("document.documentElement.scrollWidth")
        assert width <= 390, f"{path} is {width} px wide at 390 px"
        wide = page.evaluate(
            """() => [...document.querySelectorAll('main *')]
                 .filter(e => e.getBoundingClientRect().right > 391 && e.offsetParent !== null)
                 .map(e => e.tagName + '#' + e.id + '.' + e.className).slice(0, 5)"""
        )
        assert wide == [], wide
        for selector in {"/clips": ["#search", ".clip-head"], "/compose": ["#compose-input"]}.get(
            path.split("?")[0], ["#play", "#time-slider", "#view3d"]
        ):
            assert page.locator(selector).first.is_visible(), selector
    finally:
        context.close()


@pytest.mark.parametrize(("name", "turn"), [(OTHER, -35.0)])
def test_the_view_looks_as_the_videos_do(page: Page, server: str, name: str, turn: float) -> None:
    """The 3-D view's camera (before the user orbits) is the videos' (mdb/smm/render.py):
    from the front, turned toward the side that plays, 20 degrees above
    (tests/smm/test_camera.py checks the videos')."""
    from mdb.smm.render import CAMERA_AZIMUTH, CAMERA_ELEVATION

    assert abs(turn) == CAMERA_AZIMUTH
    _no_video(page)
    page.goto(f"{server}/clips/{name}")
    page.wait_for_selector("body[data-ready]")
    X, Y, Z = page.evaluate(
        """(() => { const v = window.mdbView.view;
            return v.camera.position.clone().sub(v.controls.target).normalize().toArray(); })()"""
    )
    data = np.array([X, -Z, Y])  # three.js's (x, y up, z) -> the clip's z-up axes
    az, el = np.radians(turn), np.radians(CAMERA_ELEVATION)
    want = [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]
    np.testing.assert_allclose(data, want, atol=1e-6)
