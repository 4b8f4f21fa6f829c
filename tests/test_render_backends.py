"""Each backend in its own process (one GL platform per process): identical bytes, and no memory growth."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).parent

SCRIPT = r"""
import hashlib, json, sys
sys.path.insert(0, {tests!r})
import numpy as np
import importlib
from facerender import faps
R = importlib.import_module('facerender.render')
from test_render import Egg, egg_deform

def rss_mib():
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024

r = R.Renderer(model=Egg(4), deform_fn=egg_deform)
out = {{"backend": r.backend, "hashes": []}}
for value, view, bg, size in [(0, "front", "white", 96), (700, "three-quarter-left", "transparent", 96),
                              (300, "profile-right", "#204060", "120x80")]:
    v = np.zeros(66, np.int64); v[faps.index("open_jaw")] = value
    out["hashes"].append(hashlib.sha256(r.render(v, size=size, view=view, background=bg).tobytes()).hexdigest())
frames = {frames}
for i in range(frames):
    v = np.zeros(66, np.int64); v[faps.index("open_jaw")] = (i * 37) % 1000
    r.render(v, size=64)
    if i == 9:
        start = rss_mib()
out["growth_mib"] = rss_mib() - start
out["programs"] = r.program_count()
print(json.dumps(out))
"""


def run_backend(backend: str, frames: int = 50) -> dict:
    env = dict(os.environ, PYOPENGL_PLATFORM=backend)
    proc = subprocess.run([sys.executable, "-c", SCRIPT.format(tests=str(TESTS), frames=frames)], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def results():
    return {b: run_backend(b) for b in ("egl", "osmesa")}


def test_backends_give_identical_bytes(results):
    # two processes, two GL platforms, the same bytes: this also proves run-after-run reproducibility
    assert results["egl"]["backend"] == "egl" and results["osmesa"]["backend"] == "osmesa"
    assert results["egl"]["hashes"] == results["osmesa"]["hashes"]
    assert len(set(results["egl"]["hashes"])) == 3


@pytest.mark.parametrize("backend", ["egl", "osmesa"])
def test_no_memory_growth_over_frames(results, backend):
    # The unfixed OSMesa path grew ~3 MiB per frame (120 MiB over these 40 frames).
    assert results[backend]["growth_mib"] < 20, results[backend]
    assert results[backend]["programs"] == 1
