"""facerender studio's live preview: updates per second while a slider is dragged, at 384 px.

Measured in one run on this machine, each way of drawing a drag preview against the others:
  draft  what the page asks for while a slider moves now: data/studio.json's draft (the lightest level of
         detail, no MSAA, JPEG);
  auto   what it asked for before: the lighter render mesh chosen by size (medium at 384 px), 4x MSAA;
  full   the CLI's picture (full mesh, 4x MSAA); both now sent as the CLI's PNG (the server's encoding,
         which the renderer-alone figure uses too).
Three numbers for each:
  1. the renderer alone (deform + draw + read back + encode) of a changing state in this process, with its
     CPU time per frame (llvmpipe's threads included);
  2. HTTP: a client that behaves as the page does (two requests in flight: one drawing, the newest slider
     value waiting on the server, which supersedes a stale one) while "drag events" arrive at 60 Hz;
     updates/s, request latency, how stale the shown value is when the drag stops (a backlog would show
     here), the server's CPU time per update and how much of the drag its render thread spent drawing
     (busy near 100 %: the renderer is the limit; well below: the requests are);
  3. the browser (when Playwright and chromium are present): a real mouse drag over the open_jaw slider
     of the page, counting the previews the page shows; the time from the end of the drag until the
     full-quality picture is on screen; CPU seconds of the server, of chromium and of the driver
     (Playwright's node process and this one) per second of drag.
The load average is printed before and after (2 cores shared with other jobs). With --repeat N the HTTP
and browser drags run N rounds, the modes alternating, and each round is printed (the machine's load
moves; compare modes within a round). The browser's first drag, a short one, is a warm-up and is not
counted. The issue's target: >= 10 updates/s at 384 px, in the real browser drag.

    python benchmarks/bench_studio.py [--seconds 6] [--size 384] [--modes draft,auto,full] [--repeat 1]
                                      [--no-browser]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

MODES = ("draft", "auto", "full")


def request_for(mode: str) -> dict:
    """The preview request fields a drag sends in ``mode``."""
    return {"quality": "draft"} if mode == "draft" else {"detail": mode}


def floor(size: int, seconds: float, mode: str) -> dict:
    """Frames/s and CPU ms per frame of the bare renderer, encoding as the studio does, for a changing open_jaw."""
    from facerender.language import evaluate
    from facerender.render import Renderer
    from facerender.studio import session as ses

    quality, how = ses.preview_quality(request_for(mode))
    encode = lambda im: ses.encode_preview(im, quality)  # noqa: E731 - the server's own encoding of this mode
    r = Renderer()
    try:
        base = evaluate("smile").values.copy()
        r.render(base, size=size, **how)
        n, t0, c0 = 0, time.perf_counter(), time.process_time()
        while time.perf_counter() - t0 < seconds:
            v = base.copy()
            v[0] = (n * 37) % 1000
            encode(r.render(v, size=size, **how))
            n += 1
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        return {"fps": n / wall, "cpu_ms": 1000 * cpu / n}
    finally:
        r.close()


# -- CPU time of this process tree (the studio server, chromium, Playwright's driver) ------------------------


def cpu_snapshot() -> dict[int, tuple[str, float]]:
    """{pid: (group, CPU seconds so far)} for this process and its descendants (empty without psutil, which
    the judge and cluster extras bring; the CPU split then reads 0)."""
    try:
        import psutil
    except ImportError:
        return {}

    me = psutil.Process()
    out = {}
    for p in [me] + me.children(recursive=True):
        try:
            cmd = p.cmdline()
            t = p.cpu_times()
        except psutil.Error:
            continue
        line = " ".join(cmd)
        if "facerender" in line and "studio" in cmd:
            group = "server"
        elif cmd and "chrom" in Path(cmd[0]).name:
            group = "chromium"
        else:
            group = "driver"  # this python and Playwright's node process
        out[p.pid] = (group, t.user + t.system)
    return out


def cpu_between(a: dict, b: dict) -> dict[str, float]:
    """CPU seconds per group spent between two snapshots (a process born in between counts from zero)."""
    out = {"server": 0.0, "chromium": 0.0, "driver": 0.0}
    for pid, (group, t) in b.items():
        out[group] += t - a.get(pid, (group, 0.0))[1]
    return out


def _server_stats(url: str) -> tuple[int, float]:
    """(previews drawn, seconds the render thread has spent drawing) so far."""
    with urllib.request.urlopen(url + "api/stats", timeout=30) as resp:
        stats = json.loads(resp.read())
    return stats["previews"], stats["busy_s"]


def _post(url: str, body: dict) -> int:
    req = urllib.request.Request(url + "api/preview", data=json.dumps(body).encode(), method="POST",
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=60) as resp:
            resp.read()
            return resp.status
    except urllib.error.HTTPError as e:
        return e.code


def http_drag(url: str, size: int, seconds: float, mode: str) -> dict:
    """A page-like client: drag events at 60 Hz, at most one preview in flight, the newest waiting."""
    latest = {"v": 0, "seq": 0}
    done = threading.Event()
    shown: list[tuple[float, int, float]] = []  # (time shown, seq shown, request latency)
    extra = request_for(mode)

    def drag() -> None:
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            latest["seq"] += 1
            latest["v"] = (latest["seq"] * 7) % 1000
            time.sleep(1 / 60)
        done.set()

    lock = threading.Lock()
    sent = {"seq": -1}

    def client() -> None:  # two of these: as the page, one request drawing and the newest one waiting
        while True:
            with lock:
                seq, v = latest["seq"], latest["v"]
                fresh = seq != sent["seq"]
                if fresh:
                    sent["seq"] = seq
            if not fresh:
                if done.is_set():
                    return
                time.sleep(0.002)
                continue
            t = time.perf_counter()
            status = _post(url, {"sentence": f"{{open_jaw: {v}}} & (smile)", "size": size, "client": "bench",
                                 **extra})
            if status == 200:
                with lock:
                    if not shown or seq > shown[-1][1]:
                        shown.append((time.perf_counter(), seq, time.perf_counter() - t))

    d = threading.Thread(target=drag)
    clients = [threading.Thread(target=client) for _ in range(2)]
    (served0, busy0), cpu0 = _server_stats(url), cpu_snapshot()
    start = time.perf_counter()
    d.start()
    for c in clients:
        c.start()
    d.join()
    for c in clients:
        c.join()
    cpu = cpu_between(cpu0, cpu_snapshot())
    served, busy = (a - b for a, b in zip(_server_stats(url), (served0, busy0)))
    end_of_drag = start + seconds
    during = [s for s in shown if s[0] <= end_of_drag]
    last = shown[-1]
    return {"updates_per_s": len(during) / seconds,
            "latency_ms_median": 1000 * statistics.median(s[2] for s in shown),
            "settle_ms_after_release": 1000 * (last[0] - end_of_drag),
            "last_shown_is_last_value": last[1] == latest["seq"],
            "server_cpu_ms_per_update": 1000 * cpu["server"] / max(served, 1),
            "render_busy": busy / (time.perf_counter() - start)}


def open_page(pw, profile: str, url: str, size: int):
    """(context, page) of chromium on the studio at ``size`` px with the sentence "smile" shown."""
    from facerender.studio.launch import CHROMIUM_ARGS, find_chromium

    ctx = pw.chromium.launch_persistent_context(profile, executable_path=find_chromium(), args=list(CHROMIUM_ARGS),
                                                headless=True, bypass_csp=True,
                                                viewport={"width": 1400, "height": 1000})
    page = ctx.new_page()
    page.goto(url)
    page.wait_for_selector("body[data-ready='1']", timeout=60_000)
    page.select_option("#size", str(size))
    page.fill("#sentence", "smile")
    page.wait_for_function("n => document.querySelector('#preview').naturalWidth === n "
                           "&& document.querySelector('#preview').dataset.sentence === 'smile'", arg=size)
    return ctx, page


def browser_drag(page, url: str, seconds: float, mode: str) -> dict:
    """A real mouse drag over the open_jaw slider with the page asking for ``mode`` while it moves."""
    page.evaluate("req => { window.studio.drag = req; }", request_for(mode))
    box = page.locator("#sliders input[data-fap=open_jaw]").bounding_box()
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + 2, y)
    page.mouse.down()
    before = page.evaluate("window.studio.stats.previews")
    (served0, busy0), cpu0 = _server_stats(url), cpu_snapshot()
    t0 = time.perf_counter()
    k = 0
    while time.perf_counter() - t0 < seconds:
        k += 1
        frac = 0.5 - 0.5 * math.cos(k / 40)  # back and forth across a quarter of the slider
        page.mouse.move(box["x"] + 2 + frac * 0.25 * box["width"], y)
        time.sleep(1 / 60)
    during = page.evaluate("window.studio.stats.previews") - before
    elapsed = time.perf_counter() - t0
    cpu = cpu_between(cpu0, cpu_snapshot())
    served, busy = (a - b for a, b in zip(_server_stats(url), (served0, busy0)))
    page.mouse.up()
    t_release = time.perf_counter()
    final = page.input_value("#sentence")
    page.wait_for_function("s => { const i = document.querySelector('#preview');"
                           " return i.dataset.sentence === s && i.dataset.quality === 'full'; }", arg=final,
                           timeout=60_000)
    settle = time.perf_counter() - t_release
    return {"updates_per_s": during / elapsed, "drawn_per_s": served / elapsed, "moves_per_s": k / elapsed,
            "render_busy": busy / elapsed, "settle_ms_after_release": 1000 * settle,
            "cpu_per_s": {g: c / elapsed for g, c in cpu.items()}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--size", type=int, default=384)
    ap.add_argument("--modes", default="draft,auto", help="drag modes compared (draft, auto, full)")
    ap.add_argument("--repeat", type=int, default=1, help="rounds of the HTTP and browser drags")
    ap.add_argument("--no-browser", action="store_true")
    args = ap.parse_args()
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    if any(m not in MODES for m in modes):
        ap.error(f"--modes: choose among {', '.join(MODES)}")
    from facerender.studio.launch import find_chromium, running_studio

    try:
        import psutil  # noqa: F401
    except ImportError:
        print("psutil is not installed: the CPU seconds per process group read 0 (pip install psutil)")
    load0 = os.getloadavg()
    floor_modes = list(dict.fromkeys(modes + ["full"]))
    before = {m: floor(args.size, args.seconds / 2, m) for m in floor_modes}
    http: dict[str, list] = {m: [] for m in modes}
    browser: dict[str, list] = {}
    with running_studio() as url:
        for m in floor_modes:  # first frame at this size, each render mesh
            _post(url, {"sentence": "smile", "size": args.size, "client": "warm", **request_for(m)})
        for _ in range(args.repeat):
            for m in modes:
                http[m].append(http_drag(url, args.size, args.seconds, m))
        if not args.no_browser and find_chromium() is not None:
            try:
                from playwright.sync_api import sync_playwright
            except ImportError:
                sync_playwright = None
            if sync_playwright is not None:
                with sync_playwright() as pw, tempfile.TemporaryDirectory() as profile:
                    ctx, page = open_page(pw, profile, url, args.size)
                    try:
                        browser_drag(page, url, min(1.5, args.seconds), modes[0])  # warm-up, not counted
                        browser = {m: [] for m in modes}
                        for _ in range(args.repeat):
                            for m in modes:
                                browser[m].append(browser_drag(page, url, args.seconds, m))
                    finally:
                        ctx.close()
    after = {m: floor(args.size, args.seconds / 2, m) for m in floor_modes}  # the machine is shared
    load1 = os.getloadavg()

    print(f"load average {load0[0]:.2f} at the start, {load1[0]:.2f} at the end (1 min; 2 cores shared); "
          f"{args.size} px, {args.seconds:g} s per drag")
    base = {}
    for m in floor_modes:
        b, a = before[m], after[m]
        base[m] = (b["fps"] + a["fps"]) / 2
        print(f"renderer alone, {m:5s}: {base[m]:5.1f} frames/s ({b['fps']:.1f} before, {a['fps']:.1f} after the studio "
              f"runs), CPU {(b['cpu_ms'] + a['cpu_ms']) / 2:.0f} ms/frame")
    for k in range(args.repeat):
        for m in modes:
            x = http[m][k]
            print(f"HTTP drag as the page, {m:5s} (60 Hz events){_round(k, args.repeat)}: {x['updates_per_s']:5.1f} "
                  f"updates/s ({x['updates_per_s'] / base[m]:.2f} x the renderer alone), median request "
                  f"{x['latency_ms_median']:.0f} ms, last value on screen {x['settle_ms_after_release']:.0f} ms after "
                  f"release ({'newest' if x['last_shown_is_last_value'] else 'STALE'} value), server CPU "
                  f"{x['server_cpu_ms_per_update']:.0f} ms/update, render thread busy {100 * x['render_busy']:.0f} %")
    if not browser:
        print("browser drag: skipped (no Playwright/chromium, or --no-browser)")
    for k in range(args.repeat if browser else 0):
        for m in modes:
            b = browser[m][k]
            c = b["cpu_per_s"]
            print(f"chromium drag, {m:5s} (real mouse on the open_jaw slider, {b['moves_per_s']:.0f} moves/s)"
                  f"{_round(k, args.repeat)}: {b['updates_per_s']:5.1f} previews/s ({b['drawn_per_s']:.1f} drawn; "
                  f"{b['updates_per_s'] / base[m]:.2f} x the renderer alone), full picture on screen "
                  f"{b['settle_ms_after_release']:.0f} ms after release; render thread busy {100 * b['render_busy']:.0f} %; "
                  f"CPU s per s of drag: server {c['server']:.2f}, chromium {c['chromium']:.2f}, driver {c['driver']:.2f}")
    page_mode = modes[0]
    runs = browser.get(page_mode) or http[page_mode]
    rates = sorted(x["updates_per_s"] for x in runs)
    where = "chromium drag" if browser else "HTTP drag (no browser)"
    print(f"target >= 10 updates/s at {args.size} px ({where}, {page_mode}): "
          f"{'met' if min(rates) >= 10 else 'NOT met'} (median {statistics.median(rates):.1f}, lowest {rates[0]:.1f} "
          f"of {len(rates)})")


def _round(k: int, n: int) -> str:
    return f" [round {k + 1}/{n}]" if n > 1 else ""


if __name__ == "__main__":
    main()
