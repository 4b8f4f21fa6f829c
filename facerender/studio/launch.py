"""Start ``facerender studio`` in a child process and wait for the URL it prints (tests, benchmarks);
find the chromium that drives it (``FACERENDER_CHROMIUM``, then Debian's and PATH's) and the flags it starts with.

The server runs in its own process so its renderer never shares a process (or a GL context) with the
caller's; it is stopped with SIGINT (uvicorn's graceful shutdown), then killed if it does not exit.
"""
from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import Iterator

URL_LINE = re.compile(r"facerender studio: (http://\S+/)")
CHROMIUM_ENV = "FACERENDER_CHROMIUM"
# how the browser tests and the benchmark start chromium (headless, software rendering, no network chatter)
CHROMIUM_ARGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync")


def find_chromium() -> str | None:
    """The chromium executable: $FACERENDER_CHROMIUM if it exists, else /usr/bin/chromium, else chromium or
    chromium-browser on PATH; None when there is none (the browser tests and docs/make_studio_shot.py)."""
    for candidate in (os.environ.get(CHROMIUM_ENV), "/usr/bin/chromium", shutil.which("chromium"),
                      shutil.which("chromium-browser")):
        if candidate and Path(candidate).exists():
            return candidate
    return None


@contextlib.contextmanager
def running_studio(*args: str, timeout: float = 120.0, cwd: str | Path | None = None) -> Iterator[str]:
    """Run ``python -m facerender studio --port 0 ARGS...``; yield its URL; stop it afterwards."""
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    proc = subprocess.Popen([sys.executable, "-m", "facerender", "studio", "--port", "0", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=cwd)
    found: list[str] = []
    ready = threading.Event()
    lines: list[str] = []

    def read() -> None:
        for line in proc.stdout:  # type: ignore[union-attr]
            lines.append(line)
            m = URL_LINE.search(line)
            if m and not found:
                found.append(m.group(1))
                ready.set()
        ready.set()

    errors: list[str] = []

    def read_err() -> None:  # drained, so a chatty server never blocks on a full pipe
        for line in proc.stderr:  # type: ignore[union-attr]
            errors.append(line)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    threading.Thread(target=read_err, daemon=True).start()
    try:
        ready.wait(timeout)
        if not found:
            proc.kill()
            proc.wait(10)
            raise RuntimeError(f"facerender studio did not start (exit {proc.poll()}):\n{''.join(lines)}{''.join(errors)}")
        yield found[0]
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(10)
        reader.join(5)
