"""facerender studio in a real browser: Debian's chromium driven by Playwright, against a real server.

One server and one browser for the module. Each step leaves a screenshot in ``studio_screenshots/``
(gitignored; ``FACERENDER_STUDIO_SHOTS`` moves it). Skipped with the reason when Playwright or chromium is
missing, except under CI=true, where that is a failure.
"""
from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from facerender.figures import spec

CI = os.environ.get("CI", "").lower() == "true"
ROOT = Path(__file__).resolve().parents[1]
SHOTS = Path(os.environ.get("FACERENDER_STUDIO_SHOTS", ROOT / "studio_screenshots"))
from facerender.studio.launch import CHROMIUM_ARGS  # noqa: E402 - the benchmark's flags too
SIZE = "128"


def _missing(reason: str):
    if CI:
        pytest.fail(reason + " (CI=true: the browser tests must run)")
    pytest.skip(reason)


def _chromium() -> str | None:
    from facerender.studio.launch import find_chromium

    return find_chromium()


def test_the_docs_screenshot_finds_chromium_as_these_tests_do(tmp_path, monkeypatch):
    """docs/make_studio_shot.py honours FACERENDER_CHROMIUM, and falls back as the tests do when it is unusable."""
    import importlib.util

    pytest.importorskip("playwright")
    spec_ = importlib.util.spec_from_file_location("make_studio_shot", ROOT / "docs" / "make_studio_shot.py")
    shot = importlib.util.module_from_spec(spec_)
    spec_.loader.exec_module(shot)
    mine = tmp_path / "my-chromium"
    mine.write_text("")
    monkeypatch.setenv("FACERENDER_CHROMIUM", str(mine))
    assert shot.chromium() == _chromium() == str(mine)
    monkeypatch.delenv("FACERENDER_CHROMIUM")
    fallback = _chromium()
    monkeypatch.setenv("FACERENDER_CHROMIUM", str(tmp_path / "not-there"))
    if fallback is None:
        with pytest.raises(SystemExit, match="FACERENDER_CHROMIUM"):
            shot.chromium()
    else:
        assert shot.chromium() == fallback


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "facerender", *args], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


@pytest.fixture(scope="module")
def library_file(tmp_path_factory):
    return tmp_path_factory.mktemp("studio-browser") / "words.fr"


@pytest.fixture(scope="module")
def page(library_file):
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as exc:
        _missing(f"Playwright is not installed (pip install playwright): {exc}")
    for module in ("starlette", "uvicorn"):
        try:
            __import__(module)
        except ImportError as exc:
            _missing(f"facerender studio needs {module} (pip install 'facerender[studio]'): {exc}")
    chromium = _chromium()
    if chromium is None:
        _missing("chromium is not installed (apt-get install chromium)")
    from facerender.studio.launch import running_studio

    SHOTS.mkdir(parents=True, exist_ok=True)
    with running_studio("--library", str(library_file)) as url, sync_playwright() as pw, \
            tempfile.TemporaryDirectory(prefix="facerender-chromium-") as profile:
        # a fresh empty profile; bypass_csp lets Playwright's own probes run next to the page's strict CSP
        ctx = pw.chromium.launch_persistent_context(profile, executable_path=chromium, args=list(CHROMIUM_ARGS),
                                                    headless=True, bypass_csp=True, accept_downloads=True,
                                                    viewport={"width": 1400, "height": 1000})
        try:
            pg = ctx.new_page()
            errors: list[str] = []
            pg.on("pageerror", lambda e: errors.append(str(e)))
            pg.goto(url)
            pg.wait_for_selector("body[data-ready='1']", timeout=60_000)
            pg.select_option("#size", SIZE)
            _wait_preview(pg, "neutral")
            pg.errors = errors
            yield pg
            assert not errors, errors
        finally:
            ctx.close()


def _shot(page, name: str) -> None:
    page.screenshot(path=str(SHOTS / f"{name}.png"), full_page=True)


def _wait_preview(page, sentence: str, quality: str = "full") -> None:
    page.wait_for_function(
        "([s, size, q]) => { const i = document.querySelector('#preview');"
        " return i.dataset.sentence === s && i.naturalWidth === Number(size) && i.dataset.quality === q; }",
        arg=[sentence, SIZE, quality], timeout=60_000)


def _shown_bytes(page) -> bytes:
    """The bytes of the picture the page shows (its blob), as the server sent them."""
    import base64

    return base64.b64decode(page.evaluate("""async () => {
        const r = await fetch(document.querySelector('#preview').src);
        const b = new Uint8Array(await r.arrayBuffer());
        let s = ''; for (let i = 0; i < b.length; i += 8192) s += String.fromCharCode(...b.subarray(i, i + 8192));
        return btoa(s);
    }"""))


def _wait_values(page, sentence: str) -> None:
    page.wait_for_function("s => document.querySelector('#values').dataset.sentence === s", arg=sentence,
                           timeout=60_000)


def _picture(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.locator("#preview").screenshot())).convert("RGB")).astype(int)


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels that differ by more than 8 grey levels in some channel."""
    return float((np.abs(a - b).max(axis=-1) > 8).mean())


def _page_values(page) -> dict[str, int]:
    rows = page.locator("#values tr.fap-value")
    return {rows.nth(i).get_attribute("data-fap"): int(rows.nth(i).get_attribute("data-value"))
            for i in range(rows.count())}


def _cli_values(sentence: str) -> dict[str, int]:
    r = _cli("eval", sentence, "--json")
    assert r.returncode == 0, r.stderr
    return {k: v for k, v in json.loads(r.stdout).items() if v}


def test_typing_a_sentence_changes_the_picture(page):
    before = _picture(page)
    page.fill("#sentence", "")
    page.locator("#sentence").press_sequentially("joy")  # key by key: "j", "jo" are errors on the way
    _wait_preview(page, "joy")
    _wait_values(page, "joy")
    assert page.locator("#error").is_hidden()
    after = _picture(page)
    _shot(page, "1-typed-joy")
    assert _changed(before, after) > 0.02
    assert _page_values(page) == _cli_values("joy")


def test_a_typo_shows_the_clis_caret_error(page):
    page.fill("#sentence", "smile + angr")
    page.wait_for_function("document.querySelector('#error').dataset.sentence === 'smile + angr'")
    _shot(page, "2-typo")
    shown = page.locator("#error").text_content()
    cli = _cli("eval", "smile + angr")
    assert cli.returncode == 1 and cli.stderr.strip() == f"facerender: error: {shown}"
    assert "did you mean anger" in shown and shown.splitlines()[-1].strip() == "^"


def test_dragging_a_slider_writes_a_literal_overlay_and_moves_the_face(page, tmp_path):
    page.fill("#sentence", "smile")
    _wait_preview(page, "smile")
    before = _picture(page)
    slider = page.locator("#sliders input[data-fap=open_jaw]")
    box = slider.bounding_box()
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + 3, y)
    page.mouse.down()
    for k in range(1, 11):
        page.mouse.move(box["x"] + 3 + k * 0.04 * box["width"], y)
    sentence = page.input_value("#sentence")
    _wait_preview(page, sentence, quality="draft")  # while the slider is held: a draft of the newest value
    _shot(page, "3-slider-open-jaw-draft")
    assert _shown_bytes(page)[:3] == b"\xff\xd8\xff"  # a JPEG
    page.mouse.up()
    assert page.input_value("#sentence") == sentence
    m = re.fullmatch(r"\{open_jaw: (\d+)\} & \(smile\)", sentence)
    assert m and int(m.group(1)) > 0, sentence
    _wait_preview(page, sentence)  # released: the full-quality picture replaces the draft
    _wait_values(page, sentence)
    _shot(page, "3-slider-open-jaw")
    assert _changed(before, _picture(page)) > 0.01
    out = tmp_path / "cli.png"
    r = _cli("render", sentence, "-o", str(out), "--size", SIZE)
    assert r.returncode == 0, r.stderr
    assert _shown_bytes(page) == out.read_bytes()  # what stays on screen is `facerender render`'s file
    assert _page_values(page) == _cli_values(sentence)
    assert _page_values(page)["open_jaw"] == int(m.group(1))
    assert "MNS, standard range 0 … 4320" in page.locator("#sliders .slider[data-fap=open_jaw]").text_content()
    from facerender import domains

    page.select_option("#domain", "human")  # the sliders' ranges follow the domain chosen on the page
    human = domains.get("human")
    row = page.locator("#sliders .slider[data-fap=raise_l_cornerlip]")
    assert f"MNS, human range {human.lo[9]} … {human.hi[9]}" in row.text_content()
    assert row.locator("input").get_attribute("max") == str(human.hi[9])
    page.select_option("#domain", "standard")


def test_the_pages_overlay_round_trips_through_the_sentence_box(page):
    """compose/decompose (static/sentence.js): a sentence the sliders wrote reads back as base + overlay,
    numbers become names, and anything else is all base (never half-parsed)."""
    got = page.evaluate("""async () => {
        const m = await import('/static/sentence.js');
        const names = window.studio.fapNames;
        const back = (t) => { const d = m.decompose(t, names); return [d.base, [...d.overlay]]; };
        return {
            composed: m.compose('asym(smile)', new Map([['open_jaw', 400], ['raise_l_cornerlip', -20]])),
            alone: m.compose('neutral', new Map([['open_jaw', 5]])),
            plain: m.compose('joy', new Map()),
            read: back('{open_jaw: 400, 12: -20} & (asym(smile))'),
            lit: back('{open_jaw: 7}'),
            other: back('{open_jaw: x} & (joy)'),
            nested: back('joy & {open_jaw: 1}'),
            built: m.overlapSentence([{expr: 'smile', regions: new Set(['brows', 'mouth']), priority: ''},
                                      {expr: '2 * anger', regions: new Set(), priority: '-1'}],
                                     ['mouth', 'eyes', 'brows']),
        };
    }""")
    assert got["composed"] == "{open_jaw: 400, raise_l_cornerlip: -20} & (asym(smile))"
    assert got["alone"] == "{open_jaw: 5}" and got["plain"] == "joy"
    assert got["read"] == ["asym(smile)", [["open_jaw", 400], ["raise_l_cornerlip", -20]]]
    assert got["lit"] == ["neutral", [["open_jaw", 7]]]
    assert got["other"] == ["{open_jaw: x} & (joy)", []]
    assert got["nested"] == ["joy & {open_jaw: 1}", []]
    assert got["built"] == "smile[mouth, brows] & (2 * anger)@-1"
    assert _cli_values(got["composed"])["open_jaw"] == 400  # what the page writes is a valid sentence


def _click_region(page, region: str) -> None:
    """Click on the picture at a feature point of ``region`` (as the page itself locates them)."""
    points = page.evaluate("window.studio.points")
    p = next(p for p in points if p["region"] == region)
    box = page.locator("#preview").bounding_box()
    page.mouse.click(box["x"] + p["x"] * box["width"] / int(SIZE), box["y"] + p["y"] * box["height"] / int(SIZE))


def test_the_overlap_builder_makes_fig5_by_clicking_regions_on_the_face(page):
    fig5 = spec("fig5").panels[0].sentence  # smile[mouth] & anger[eyes, brows]
    operands = page.locator("#operands .operand")
    operands.nth(0).locator(".operand-expr").fill("smile")
    operands.nth(0).locator(".operand-pick").check()
    _click_region(page, "mouth")
    operands = page.locator("#operands .operand")
    operands.nth(1).locator(".operand-pick").check()
    operands = page.locator("#operands .operand")
    operands.nth(1).locator(".operand-expr").fill("anger")
    _click_region(page, "eyes")
    _click_region(page, "brows")
    operands = page.locator("#operands .operand")
    assert operands.nth(0).locator("input[data-region=mouth]").is_checked()
    assert operands.nth(1).locator("input[data-region=brows]").is_checked()
    assert page.locator("#overlap-sentence").text_content() == fig5  # no priorities: the left one wins
    operands.nth(0).locator(".operand-priority").fill("2")
    operands.nth(1).locator(".operand-priority").fill("1")
    built = page.locator("#overlap-sentence").text_content()
    assert built == "smile[mouth]@2 & anger[eyes, brows]@1"
    page.click("#use-overlap")
    _wait_values(page, built)
    _wait_preview(page, built)
    p = next(p for p in page.evaluate("window.studio.points") if p["region"] == "eyes")
    box = page.locator("#preview").bounding_box()
    page.mouse.move(box["x"] + p["x"] * box["width"] / int(SIZE), box["y"] + p["y"] * box["height"] / int(SIZE))
    assert page.locator("#hover").text_content() == "eyes"  # hovering names the region a click would pick
    assert page.locator("#marks .dot").count() == sum(q["region"] == "eyes" for q in page.evaluate("window.studio.points"))
    _shot(page, "4-overlap-fig5")
    assert page.input_value("#sentence") == built
    assert _page_values(page) == _cli_values(fig5)


def test_the_png_export_is_the_clis_file(page, tmp_path):
    page.fill("#sentence", "asym(smile)")
    page.select_option("#view", "three-quarter-right")
    page.select_option("#background", "gray")
    with page.expect_download() as dl:
        page.click("#export-png")
    got = Path(dl.value.path()).read_bytes()
    out = tmp_path / "cli.png"
    r = _cli("render", "asym(smile)", "-o", str(out), "--view", "three-quarter-right", "--size", SIZE,
             "--background", "gray")
    assert r.returncode == 0, r.stderr
    _wait_preview(page, "asym(smile)")
    _shot(page, "5-export-png")
    assert got == out.read_bytes()
    with page.expect_download() as dl:
        page.click("#export-sentence")
    assert Path(dl.value.path()).read_text(encoding="utf-8") == "asym(smile)\n"
    page.select_option("#view", "front")
    page.select_option("#background", "white")


def test_library_define_and_timeline(page, library_file, tmp_path):
    page.fill("#sentence", "neutral")
    page.click("#library .lib-entry[data-name=surprise]")
    assert page.input_value("#sentence") == "surprise"
    from facerender.library import default_library as _lib

    kinds = {e.kind for e in _lib().expressions()}  # every kind of the library has its group on the page
    shown = set(page.locator("#library .lib-kind").all_text_contents())
    assert kinds <= shown and "words" in shown
    page.fill("#define-text", "studio_wide = 2 * smile")
    page.fill("#define-description", "a wide smile, made in the browser")
    page.click("#define-button")
    page.wait_for_selector("#library .lib-entry[data-name=studio_wide]")
    assert f"saved to {library_file}" in page.locator("#define-status").text_content()
    assert "studio_wide = 2 * smile" in library_file.read_text(encoding="utf-8")

    page.fill("#sentence", "joy")
    page.fill("#tl-onset", "0.2")
    page.fill("#tl-hold", "0.2")
    page.fill("#tl-offset", "0.2")
    page.fill("#tl-fps", "10")
    shown = page.evaluate("window.studio.stats.previews")
    page.click("#tl-play")
    page.wait_for_function("document.querySelector('#tl-frame').textContent === 'frame 7/7'")
    page.wait_for_function("n => window.studio.stats.previews >= n + 2", arg=shown)
    # it plays in drafts and ends on the last frame at full quality
    page.wait_for_function("() => { const i = document.querySelector('#preview');"
                           " return i.dataset.quality === 'full' && JSON.parse(i.dataset.key).frame === 6; }")
    _shot(page, "6-library-timeline")
    with page.expect_download() as dl:
        page.click("#tl-fapfile")
    got = Path(dl.value.path()).read_bytes()
    out = tmp_path / "facerender.fap"
    r = _cli("animate", "joy", "-o", str(out), "--onset", "0.2", "--hold", "0.2", "--offset", "0.2", "--fps", "10")
    assert r.returncode == 0, r.stderr
    assert got == out.read_bytes()

    # keyframes of sentences: neutral at 0 s, then the word defined above at 0.5 s
    from facerender import animate
    from facerender.fapfile import write_fap
    from facerender.language import evaluate
    from facerender.library import default_library

    page.check("input[name=tl-mode][value=keyframes]")
    page.fill("#tl-add-time", "0")
    page.fill("#sentence", "neutral")
    page.click("#tl-add")
    page.fill("#sentence", "studio_wide")
    page.click("#tl-add")  # the time field moved on by 0.5 s
    assert page.locator("#tl-keys .key").count() == 2
    with page.expect_download() as dl:
        page.click("#tl-fapfile")
    lib = default_library().load(library_file)
    want = animate.keyframes([0, 0.5], [evaluate("neutral"), evaluate("studio_wide", library=lib)], fps=10)
    write_fap(tmp_path / "keys.fap", want, fps=10, name="facerender")
    assert Path(dl.value.path()).read_bytes() == (tmp_path / "keys.fap").read_bytes()

    # a stream sentence: an error as a face (pointing to the timeline), played by the timeline
    page.fill("#sentence", "keys(0: neutral, 0.3: studio_wide)")
    page.wait_for_function("document.querySelector('#error').dataset.sentence.startsWith('keys(')")
    assert "play it in the timeline" in page.locator("#error").text_content()
    page.check("input[name=tl-mode][value=stream]")
    page.click("#tl-play")
    page.wait_for_function("document.querySelector('#tl-frame').textContent === 'frame 4/4'")
    _shot(page, "7-stream-sentence")
