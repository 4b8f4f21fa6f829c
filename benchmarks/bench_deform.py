"""Benchmark: deforming a batch of 250 frames of the default face, per frame, against a plain copy of the vertices.

Run: python benchmarks/bench_deform.py
Prints milliseconds per frame for: the floor (copying the (V, 3) vertex array 250 times), all translational
FAPs together, the rotation steps (jaw, lids, eyeballs, head) together, and everything at once, each with
its ratio to the floor measured in the same run, and the deformer's cold set-up (from the field cache in
models/). Targets (issue 10): translations <= 2.5 ms/frame, cold set-up <= 0.1 s once the cache exists.
"""
from __future__ import annotations

import time

import numpy as np

from facerender import faps
from facerender.face.deform import deform, deformer
from facerender.face.model import FaceModel
from timing import best_time  # benchmarks/timing.py (this script's folder)

FRAMES = 250
REPEATS = 5


def main() -> None:
    model = FaceModel.default()
    t0 = time.perf_counter()
    d = deformer(model)
    setup = time.perf_counter() - t0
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
    print(f"face: {len(v)} vertices, {len(model.faces)} faces; deformer set-up {setup * 1e3:.0f} ms "
          f"(once per model; fields from: {d.fields_source})")
    print(f"{FRAMES} frames per batch, best of {REPEATS}")
    for name, t in rows:
        print(f"  {name:<34} {t * 1e3:8.3f} ms/frame   x{t / floor:6.1f} the floor")


if __name__ == "__main__":
    main()
