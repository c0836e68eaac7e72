"""Take the screenshots of docs/web.md ("The page"): the main views of `mdb serve` at 1280x800.

Usage (a service on the examples database, e.g. after `make demo`):

    .venv/bin/mdb --db mdb.sqlite serve --port 8765 &
    .venv/bin/python scripts/screenshots.py http://127.0.0.1:8765

Writes clips.png, clip.png (with the skeleton, the transport, grid and scale), skeleton.png
(the 3-D panel of the BVH clip 131_01: joints and bones), similar.png, ab.png (the 3-D panel
with a compared clip: A solid and round, B dashed and square), draw.png (the query by
drawing), compose.png, phone.png (a clip at 390 px) and dark.png (the dark scheme) in
docs/screenshots/, with Playwright driving Debian's chromium (never `playwright install`).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

from playwright.sync_api import Browser, Page, sync_playwright

OUT = Path(__file__).resolve().parents[1] / "docs" / "screenshots"
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]
CLIP = "tennis_serve"
SLIDE = "s => { s.value = String(%s); s.dispatchEvent(new Event('input')); }"


def main(base: str) -> None:
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", headless=True, args=ARGS)
        pg = browser.new_page(viewport={"width": 1280, "height": 800})
        pg.goto(f"{base}/clips")
        pg.wait_for_selector("#clip-list li")
        pg.click('#facets [data-facet="format"][data-value="c3d"]')
        pg.wait_for_function("document.querySelectorAll('#clip-list li').length === 3")
        time.sleep(0.3)
        pg.screenshot(path=OUT / "clips.png")

        pg.goto(f"{base}/clips/131_01")
        pg.wait_for_selector("body[data-skeleton]")
        pg.eval_on_selector(
            "#time-slider", SLIDE % "Number(s.min) + 0.4 * (Number(s.max) - Number(s.min))"
        )
        time.sleep(0.5)
        pg.locator(".clip-layout .panel").first.screenshot(path=OUT / "skeleton.png")

        pg.goto(f"{base}/clips/{CLIP}")
        pg.wait_for_selector("#similar-list li")
        pg.wait_for_selector("body[data-skeleton]")
        fig4 = "document.getElementById('fig4')"
        pg.wait_for_function(f"{fig4}.complete && {fig4}.naturalWidth > 0", timeout=300_000)
        mid = "Number(s.min) + 0.55 * (Number(s.max) - Number(s.min))"
        pg.eval_on_selector("#time-slider", SLIDE % mid)
        pg.wait_for_function("document.getElementById('video').readyState >= 2", timeout=60_000)
        time.sleep(1.0)
        pg.screenshot(path=OUT / "clip.png")

        pg.fill("#seg-start", "3.00")
        pg.fill("#seg-end", "6.00")
        pg.click("#find-segments")
        pg.wait_for_function("document.body.dataset.similar === '2'")
        pg.locator("#similar-list li").first.locator("button.compare").click()
        pg.wait_for_selector("body[data-overlay]")
        pg.evaluate("document.getElementById('similar').scrollIntoView(); window.scrollBy(0, -12)")
        time.sleep(0.5)
        pg.screenshot(path=OUT / "similar.png")
        pg.wait_for_selector("body[data-compared-skeleton]", timeout=60_000)
        pg.evaluate("window.mdbView.setTime(4.2)")
        time.sleep(0.3)
        pg.locator(".clip-layout .panel").first.screenshot(path=OUT / "ab.png")

        draw(pg, base)

        pg.goto(f"{base}/compose")
        for item in ("gait", "pig_motion:0.5-2.0", "like:gait"):
            pg.fill("#compose-input", item)
            pg.click("#compose-add")
            pg.wait_for_selector(f'#compose-items li[data-item="{item}"]')
        pg.click("#compose-preview")
        pg.wait_for_selector("body[data-preview]")
        pg.click("#compose-render")
        video = "document.getElementById('compose-video')"
        pg.wait_for_function(f"{video}.readyState >= 2", timeout=300_000)
        pg.evaluate(
            f"(() => {{ const v = {video}; v.pause(); v.currentTime = v.duration * 0.4; }})()"
        )
        time.sleep(1.0)
        pg.screenshot(path=OUT / "compose.png")
        phone_and_dark(browser, base)
        browser.close()


def phone_and_dark(browser: Browser, base: str) -> None:
    """A clip at 390 px (phone.png), and a comparison in the dark scheme (dark.png)."""
    phone = browser.new_page(viewport={"width": 390, "height": 844}, device_scale_factor=2)
    phone.goto(f"{base}/clips/131_01?t=3")
    phone.wait_for_selector("body[data-skeleton]")
    phone.wait_for_function("document.getElementById('video').readyState >= 2", timeout=120_000)
    time.sleep(0.5)
    phone.screenshot(path=OUT / "phone.png")

    dark = browser.new_page(viewport={"width": 1280, "height": 800}, color_scheme="dark")
    dark.goto(f"{base}/clips/{CLIP}?t=9&compare=131_01&cstart=2&cend=8")
    dark.wait_for_selector("body[data-restored]")
    dark.wait_for_function("document.getElementById('video').readyState >= 2", timeout=60_000)
    time.sleep(1.0)
    dark.screenshot(path=OUT / "dark.png")


def draw(pg: Page, base: str) -> None:
    """A figure of eight drawn on the clip list's sketch pad, and the clips found."""
    pg.goto(f"{base}/clips")
    pg.wait_for_selector("#clip-list li")
    pg.click("#draw-panel summary")
    box = pg.locator("#sketch").bounding_box()
    assert box is not None
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    rx, ry = box["width"] * 0.35, box["height"] * 0.3
    pg.mouse.move(cx, cy)
    pg.mouse.down()
    for i in range(90):
        a = 2 * math.pi * i / 89
        pg.mouse.move(cx + rx * math.sin(a), cy + ry * math.sin(2 * a))
        pg.wait_for_timeout(15)
    pg.mouse.up()
    pg.wait_for_selector("body[data-sketched]", timeout=60_000)
    time.sleep(0.3)
    pg.screenshot(path=OUT / "draw.png")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "http://127.0.0.1:8765")
