"""Take the screenshots of docs/web.md ("The page"): the main views of `mdb serve` at 1280x800.

Usage (a service on the examples database, e.g. after `make demo`):

    .venv/bin/mdb --db mdb.sqlite serve --port 8765 &
    .venv/bin/python scripts/screenshots.py http://127.0.0.1:8765

Writes clips.png, clip.png (with the skeleton, the transport, grid and scale), skeleton.png
(the 3-D panel of the BVH clip 131_01: joints and bones), similar.png and compose.png in
docs/screenshots/, with Playwright driving Debian's chromium (never `playwright install`).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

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

        pg.goto(f"{base}/compose")
        for item in ("gait", "pig_motion:0.5-2.0", "like:gait"):
            pg.fill("#compose-input", item)
            pg.click("#compose-add")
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
        browser.close()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "http://127.0.0.1:8765")
