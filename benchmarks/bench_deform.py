"""Benchmark: deforming a batch of 250 frames of the default face, per frame, against a plain copy of the vertices.

Run: python benchmarks/bench_deform.py
Prints milliseconds per frame for: the floor (copying the (V, 3) vertex array 250 times), all translational
FAPs together, the rotation steps (jaw, lids, eyeballs, head) together, and everything at once, each with
its ratio to the floor measured in the same run, and the deformer's cold set-up (from the caches in
models/: fields and per-vertex tables) in SETUP_RUNS fresh processes (best and median, wall and CPU time:
a first set-up in a process is what a user's render pays, and one process's wall time on a shared
machine is noise). Targets (issue 10): translations <= 2.5 ms/frame, cold set-up <= 0.1 s once the cache
exists.
"""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from facerender import faps
from facerender.face.deform import deform, deformer
from facerender.face.model import FaceModel
from timing import best_time  # benchmarks/timing.py (this script's folder)

FRAMES = 250
REPEATS = 5
SETUP_RUNS = 7
SETUP_SNIPPET = """
import json, time
from facerender.face.model import FaceModel
from facerender.face.deform import deformer
m = FaceModel.default(); m.vertices
w, c = time.perf_counter(), time.process_time()
d = deformer(m)
print(json.dumps([time.perf_counter() - w, time.process_time() - c, d.fields_source, d.tables_source]))
"""


def cold_setups(runs: int) -> list[tuple[float, float, str, str]]:
    """(wall s, CPU s, fields' source, tables' source) of the deformer's set-up, each in a fresh process."""
    out = []
    for _ in range(runs):
        res = subprocess.run([sys.executable, "-c", SETUP_SNIPPET], capture_output=True, text=True, check=True)
        out.append(tuple(json.loads(res.stdout.strip().splitlines()[-1])))
    return out


def main() -> None:
    model = FaceModel.default()
    deformer(model)
    setups = cold_setups(SETUP_RUNS)
    rng = np.random.default_rng(0)  # benchmark input only; the face itself has no randomness
    lo, hi = faps.std_range()
    kinds = np.array([f.kind for f in faps.low_level()])
    rotation_like = np.isin([f.name for f in faps.low_level()],
                            ["open_jaw", "close_t_l_eyelid", "close_t_r_eyelid", "close_b_l_eyelid",
                             "close_b_r_eyelid"]) | (kinds != "translation")
    scale = 0.15 * np.maximum(np.abs(lo), np.abs(hi))
    scale = np.where(kinds == "rotation", np.minimum(scale, 20000), scale)
    everything = rng.uniform(-1, 1, (FRAMES, faps.N_FAPS)) * scale
    everything[:, lo >= 0] = np.abs(everything[:, lo >= 0])
    translations = np.where(rotation_like[None, :], 0.0, everything)
    rotations = np.where(rotation_like[None, :], everything, 0.0)

    v = model.vertices
    floor = best_time(lambda: [v.copy() for _ in range(FRAMES)], REPEATS, warm_up=False) / FRAMES
    rows = [("floor: copy of the vertex array", floor)]
    for name, batch in (("all translational FAPs", translations), ("rotation steps only", rotations),
                        ("all 66 FAPs", everything)):
        t = best_time(lambda: deform(model, batch), REPEATS, warm_up=False) / FRAMES
        rows.append((name, t))
    wall, cpu = np.array([s[0] for s in setups]) * 1e3, np.array([s[1] for s in setups]) * 1e3
    print(f"face: {len(v)} vertices, {len(model.faces)} faces")
    print(f"deformer cold set-up (once per model, {SETUP_RUNS} fresh processes; fields from {setups[0][2]}, "
          f"tables from {setups[0][3]}): wall best {wall.min():.0f} / median {np.median(wall):.0f} ms, "
          f"CPU best {cpu.min():.0f} / median {np.median(cpu):.0f} ms")
    print(f"{FRAMES} frames per batch, best of {REPEATS}")
    for name, t in rows:
        print(f"  {name:<34} {t * 1e3:8.3f} ms/frame   x{t / floor:6.1f} the floor")


if __name__ == "__main__":
    main()
