"""Rendering speed and memory, each backend in its own process (one GL platform per process).

Per backend and size: the steady-state time of a changing frame (deform + normals + upload + render +
read back) for each render mesh (--detail full, auto, ...) against the issue's floor measured in the same
process, interleaved frame by frame: a static frame of a ~1000-triangle proxy of the face (same pixels,
shaders, lights, MSAA; needs meshoptimizer, the lod extra); resident memory over many frames of a
changing state; and the cold start of ``facerender render joy -o x.png`` as a whole process, next to
``python -c "import numpy"`` as the machine's baseline in the same run. Load averages are printed.
The cold start with the default backend choice, with and without cached bytecode, against another checkout
and phase by phase: ``benchmarks/bench_coldstart.py``.

    python benchmarks/bench_render.py                 # 1000-frame memory run (the venv's python)
    python benchmarks/bench_render.py --frames 200 --sizes 256 --details full,auto,low
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def rss_mib() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024
    return float("nan")


def states(n: int):
    """A smooth, changing animation: jaw, lip corners and brows oscillating (every frame differs)."""
    import numpy as np

    from facerender import faps

    t = np.arange(n)[:, None]
    out = np.zeros((n, faps.N_FAPS), dtype=np.int64)
    for name, amp, period in [("open_jaw", 500, 40), ("stretch_l_cornerlip", 300, 30),
                              ("stretch_r_cornerlip", 300, 34), ("raise_l_i_eyebrow", 250, 50),
                              ("raise_r_i_eyebrow", 250, 46), ("close_t_l_eyelid", 400, 60)]:
        i = faps.index(name)
        out[:, i] = np.round(amp * (0.5 - 0.5 * np.cos(2 * np.pi * t[:, 0] / period)))
    return out


def proxy_faces(model, triangles: int = 1000):
    """~``triangles`` triangles over the face's own vertices covering about the same pixels (meshoptimizer's
    sloppy simplifier): the issue's floor, a static frame of a low-poly proxy with the same shaders."""
    import numpy as np
    import meshoptimizer

    idx = np.ascontiguousarray(np.asarray(model.faces).ravel(), dtype=np.uint32)
    dest = np.zeros(len(idx), dtype=np.uint32)
    n = meshoptimizer.simplify_sloppy(dest, idx, np.ascontiguousarray(model.vertices, dtype=np.float32),
                                      target_index_count=3 * triangles, target_error=1.0)
    tri = dest[:n].reshape(-1, 3).astype(np.int64)
    keep = np.unique(tri)
    pos = np.full(len(model.vertices), -1, dtype=np.int64)
    pos[keep] = np.arange(len(keep))
    return keep, pos[tri]


def worker(backend: str, sizes: list[int], frames: int, repeats: int, details: list[str]) -> dict:
    """Runs inside the backend's process; returns the measurements as a dict."""
    import importlib

    R = importlib.import_module("facerender.render")

    r = R.Renderer(backend=backend)
    anim = states(max(frames, 200))
    # the floor's proxy: a third render mesh in the same scene, same material, shaders, lights and MSAA
    keep, tri = proxy_faces(r.model)
    proxy = r._add_mesh("proxy", keep, tri)
    result: dict = {"backend": r.backend, "vertices": int(len(r.model.vertices)), "faces": int(len(r.model.faces)),
                    "proxy_faces": int(len(tri)), "gl_renderer": r.signature()["gl_renderer"], "sizes": {}}
    for size in sizes:
        used = {d: r.level(size, d) for d in details}
        for k in range(5):  # warm up: shaders, framebuffers of this size, every level used
            for d in details:
                r.render(anim[k], size=size, detail=d)
        floor, floor_cpu = [], []
        changing = {d: [] for d in details}
        changing_cpu = {d: [] for d in details}
        # Interleaved frame by frame (floor, each detail, floor, ...) so load from other processes hits all
        # alike; CPU time (all of this process's threads, llvmpipe's included) is less disturbed still.
        for k in range(20 * repeats):
            face = r._active
            r._activate(proxy)
            w0, c0 = time.perf_counter(), time.process_time()
            r._renderer.render(r._scene, r._flags_rgb)  # floor: the proxy, static
            w1, c1 = time.perf_counter(), time.process_time()
            r._activate(face)
            floor.append(w1 - w0)
            floor_cpu.append(c1 - c0)
            for d in details:
                r._meshes[used[d]].last_values = None  # never skip the deform and upload
                r._deformed = None
                w0, c0 = time.perf_counter(), time.process_time()
                r.render(anim[k % len(anim)], size=size, detail=d)  # deform + normals + upload + render + read
                w1, c1 = time.perf_counter(), time.process_time()
                changing[d].append(w1 - w0)
                changing_cpu[d].append(c1 - c0)
        f, fc = statistics.median(floor), statistics.median(floor_cpu)
        row = {"floor_ms": 1e3 * f, "floor_cpu_ms": 1e3 * fc, "details": {}}
        for d in details:
            mesh = r._meshes[used[d]]
            deform_t, normals_t = [], []
            for k in range(20):
                t0 = time.perf_counter()
                v = r.vertices(anim[k])
                t1 = time.perf_counter()
                mesh.vertex_normals(v)
                t2 = time.perf_counter()
                deform_t.append(t1 - t0)
                normals_t.append(t2 - t1)
            c, cc = statistics.median(changing[d]), statistics.median(changing_cpu[d])
            row["details"][d] = {"level": used[d], "triangles": int(len(mesh.faces)), "changing_ms": 1e3 * c,
                                 "ratio": c / f, "changing_cpu_ms": 1e3 * cc, "ratio_cpu": cc / fc,
                                 "deform_ms": 1e3 * statistics.median(deform_t),
                                 "normals_ms": 1e3 * statistics.median(normals_t)}
        result["sizes"][str(size)] = row
    # memory: a long changing animation at the first size
    rss = []
    t0 = time.perf_counter()
    for k in range(frames):
        r.render(anim[k % len(anim)], size=sizes[0], detail=details[-1])
        if k == 49:
            rss.append(("after_50", rss_mib()))
    rss.append(("end", rss_mib()))
    result["memory"] = {"frames": frames, "size": sizes[0], "detail": details[-1], "rss_after_50_mib": rss[0][1],
                        "rss_end_mib": rss[-1][1], "growth_mib": rss[-1][1] - rss[0][1],
                        "programs": r.program_count(), "fps": frames / (time.perf_counter() - t0)}
    return result


def cold_start(backend: str, runs: int) -> dict[str, list[float]]:
    """Whole-process wall times of ``facerender render joy -o x.png`` (this checkout: python -m facerender)
    and, interleaved with it as the machine's baseline, of ``python -c "import numpy"``."""
    times: dict[str, list[float]] = {"render": [], "import numpy": []}
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([ROOT] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    with tempfile.TemporaryDirectory() as d:
        for _ in range(runs):
            for what, cmd in (("render", [sys.executable, "-m", "facerender", "render", "joy", "-o",
                                          os.path.join(d, "x.png"), "--overwrite", "--backend", backend]),
                              ("import numpy", [sys.executable, "-c", "import numpy"])):
                t0 = time.perf_counter()
                proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
                times[what].append(time.perf_counter() - t0)
                if proc.returncode != 0:
                    raise SystemExit(f"cold start failed on {backend}: {proc.stderr}")
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--backends", default="egl,osmesa")
    ap.add_argument("--sizes", default="256,512")
    ap.add_argument("--frames", type=int, default=1000, help="frames of the memory run")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cold-runs", type=int, default=5)
    ap.add_argument("--details", default="full,auto", help="render meshes to time (full, auto, low, medium)")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    if args.worker:
        print(json.dumps(worker(args.worker, sizes, args.frames, args.repeats, args.details.split(","))))
        return
    for backend in args.backends.split(","):
        env = dict(os.environ, PYOPENGL_PLATFORM=backend)
        proc = subprocess.run([sys.executable, __file__, "--worker", backend, "--sizes", args.sizes,
                               "--frames", str(args.frames), "--repeats", str(args.repeats),
                               "--details", args.details],
                              env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(proc.stderr)
        res = json.loads(proc.stdout.strip().splitlines()[-1])
        print(f"== {backend}: {res['gl_renderer']}; face {res['vertices']} vertices, {res['faces']} triangles; "
              f"floor proxy {res['proxy_faces']} triangles; load average {os.getloadavg()[0]:.2f}")
        for size, m in res["sizes"].items():
            print(f"  {size:>4} px  floor (static proxy) {m['floor_ms']:6.2f} ms (CPU {m['floor_cpu_ms']:.1f} ms)")
            for d, x in m["details"].items():
                print(f"        {d:>6} ({x['level']}, {x['triangles']} triangles): changing frame {x['changing_ms']:7.2f} ms"
                      f" = {x['ratio']:.2f}x floor (CPU {x['changing_cpu_ms']:.1f} ms = {x['ratio_cpu']:.2f}x)"
                      f"  [deform {x['deform_ms']:.2f} ms, normals {x['normals_ms']:.2f} ms]")
        mem = res["memory"]
        print(f"  memory over {mem['frames']} frames at {mem['size']} px ({mem['detail']}): {mem['rss_after_50_mib']:.1f} "
              f"MiB after 50 -> {mem['rss_end_mib']:.1f} MiB at end (growth {mem['growth_mib']:+.1f} MiB), "
              f"{mem['programs']} shader program(s), {mem['fps']:.1f} frames/s")
        cold = cold_start(backend, args.cold_runs)
        r, base = statistics.median(cold["render"]), statistics.median(cold["import numpy"])
        print(f"  cold start `facerender render joy -o x.png --backend {backend}`: median {r:.2f} s "
              f"(runs: {', '.join(f'{t:.2f}' for t in cold['render'])}); `python -c 'import numpy'` in the same "
              f"run: median {base:.2f} s; load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
