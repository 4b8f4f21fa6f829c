"""Take docs/studio.png: facerender studio in chromium with the paper's fig. 5 overlap built in the builder.

Run: python docs/make_studio_shot.py   (needs the studio extra, Playwright and a chromium: $FACERENDER_CHROMIUM,
else Debian's /usr/bin/chromium, else chromium on PATH, as the browser tests look for it)
The overlap is built the way a user builds it: operands typed, regions clicked on the face, priorities set.
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from playwright.sync_api import sync_playwright

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from facerender.studio.launch import CHROMIUM_ARGS, CHROMIUM_ENV, find_chromium, running_studio  # noqa: E402

OUT = Path(__file__).resolve().parent / "studio.png"
SIZE = 384


def chromium() -> str:
    """The browser to drive, found as the browser tests find it; a clear error when there is none."""
    found = find_chromium()
    if found is None:
        raise SystemExit(f"make_studio_shot: no chromium found; set {CHROMIUM_ENV}=/path/to/chromium "
                         "(or apt-get install chromium)")
    return found


def main() -> None:
    browser = chromium()
    with running_studio() as url, sync_playwright() as pw, tempfile.TemporaryDirectory() as profile:
        ctx = pw.chromium.launch_persistent_context(profile, executable_path=browser, args=list(CHROMIUM_ARGS),
                                                    headless=True, bypass_csp=True,
                                                    viewport={"width": 1400, "height": 900})
        page = ctx.new_page()
        page.goto(url)
        page.wait_for_selector("body[data-ready='1']", timeout=60_000)
        page.select_option("#size", str(SIZE))
        page.wait_for_function("n => { const i = document.querySelector('#preview');"
                               " return i.naturalWidth === n && i.dataset.pointsSize === String(n); }", arg=SIZE,
                               timeout=60_000)
        points = page.evaluate("window.studio.points")
        box = page.locator("#preview").bounding_box()

        def click(region: str) -> None:
            p = next(p for p in points if p["region"] == region)
            page.mouse.click(box["x"] + p["x"], box["y"] + p["y"])

        ops = page.locator("#operands .operand")
        ops.nth(0).locator(".operand-expr").fill("smile")
        ops.nth(0).locator(".operand-pick").check()
        click("mouth")
        page.locator("#operands .operand").nth(1).locator(".operand-pick").check()
        click("eyes")
        click("brows")
        page.click("#use-overlap")
        built = page.locator("#overlap-sentence").text_content()
        page.wait_for_function("s => document.querySelector('#preview').dataset.sentence === s", arg=built,
                               timeout=60_000)
        page.wait_for_function("s => document.querySelector('#values').dataset.sentence === s", arg=built)
        mouth = next(p for p in points if p["region"] == "mouth")
        page.mouse.move(box["x"] + mouth["x"], box["y"] + mouth["y"])  # hovering shows what a click picks
        page.wait_for_function("document.querySelector('#marks').dataset.region === 'mouth'")
        page.screenshot(path=str(OUT))
        ctx.close()
    print(f"wrote {OUT} ({built})")


if __name__ == "__main__":
    main()
