"""Cold start of ``facerender render joy -o x.png`` with the DEFAULT backend (no --backend: EGL where it
loads, else OSMesa), as whole processes, next to ``python -c "import numpy"`` as the machine's baseline,
alternating run by run in one run; optionally against another checkout (``--against DIR``, e.g. a clean
copy of main) in the same alternation. Wall and CPU (user + system of the process and its threads) medians;
load averages printed before and after (on a busy machine CPU time is the steadier figure).

Two ways Python may start:
  - ``cached``: bytecode cached, as a pip install leaves it (PYTHONPYCACHEPREFIX in a temporary folder,
    filled by one warm-up run that is not counted; the checkout is not written to);
  - ``env``: exactly as this shell runs it (with PYTHONDONTWRITEBYTECODE=1 and no __pycache__, every
    facerender module is compiled from source in every run).

Then a per-phase breakdown (median over ``--phase-runs`` instrumented processes, wall and CPU): interpreter
and command-line imports, numpy, the sentence (language + library), the backend choice, the face model,
pyrender's import, the GL context, the renderer's set-up (mesh upload, crease attributes), the deformer
(fields load) and deform, the first frame (shader JIT, draw, MSAA resolve, read-back), the PNG and exit.

    python benchmarks/bench_coldstart.py                       # 5 runs each, both modes, breakdown
    python benchmarks/bench_coldstart.py --runs 9 --against /tmp/main-copy --modes cached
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
COMMAND = ["render", "joy", "-o", "x.png", "--overwrite"]

# Runs inside the child: times the phases by wrapping the functions that do them, then runs the command
# line as ``python -m facerender`` does. Printed as one JSON line on stderr (stdout is the command's).
PHASES = r"""
import json, sys, time
W, C = time.perf_counter, time.process_time
t_exec = float(sys.argv.pop(1))
start_w, start_c = time.time(), C()
marks = []

def phase(obj, attr, label):
    f = getattr(obj, attr)
    def timed(*a, **k):
        w, c = W(), C()
        try:
            return f(*a, **k)
        finally:
            marks.append((label, W() - w, C() - c))
    setattr(obj, attr, timed)

w, c = W(), C()
import facerender.cli as cli
marks.append(("imports: command line (click, facerender.cli)", W() - w, C() - c))
w, c = W(), C()
import numpy
marks.append(("imports: numpy", W() - w, C() - c))
w, c = W(), C()
from facerender import backends, imagefile
from facerender import render as R
from facerender.commands import render as command
from facerender.face import creases, deform
marks.append(("imports: facerender's render modules", W() - w, C() - c))
phase(command, "resolve_state", "sentence: language + library, evaluate")
phase(backends, "choose", "backend choice (probe)")
phase(R, "default_face", "face model load")
phase(backends, "import_pyrender", "  of which imports: pyrender (PyOpenGL GL)")
phase(backends, "create_platform", "GL context (incl. pyrender import)")
phase(R.Renderer, "_setup", "renderer set-up (crease attributes, mesh upload)")
phase(creases, "crease_attributes", "  of which crease attributes")
phase(deform, "deformer", "deformer: fields load")
phase(R.Renderer, "_upload", "deform result upload + normals")
phase(R.Renderer, "_draw", "first frame: draw, MSAA resolve, read-back")
phase(imagefile, "write_png", "PNG write")
sys.argv = ["facerender"] + sys.argv[1:]
w, c = W(), C()
try:
    rc = cli.main()
finally:
    marks.append(("command (all of main)", W() - w, C() - c))
    print("PHASES" + json.dumps({"marks": marks, "exec_to_start": start_w - t_exec, "cpu_at_start": start_c,
                                 "end": time.time()}), file=sys.stderr, flush=True)
sys.exit(rc)
"""


ORDER = ["interpreter start (exec to first line)", "imports: command line (click, facerender.cli)", "imports: numpy",
         "imports: facerender's render modules", "sentence: language + library, evaluate", "backend choice (probe)",
         "face model load", "GL context (incl. pyrender import)", "  of which imports: pyrender (PyOpenGL GL)",
         "renderer set-up (crease attributes, mesh upload)", "  of which crease attributes", "deformer: fields load",
         "deform result upload + normals", "first frame: draw, MSAA resolve, read-back", "PNG write",
         "command (all of main)", "exit (after the command to process gone)"]


def child_env(pythonpath: str, mode: str, cache_dir: str) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=pythonpath)
    env.pop("PYOPENGL_PLATFORM", None)  # the default choice, as a user's shell has it
    if mode == "cached":
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = cache_dir
    return env


def timed(cmd: list[str], env: dict[str, str], cwd: str) -> tuple[float, float, str, str]:
    """(wall s, CPU s, stdout, stderr) of one whole process, CPU from wait4 on it alone."""
    # Output goes to files, not pipes (a child filling one pipe while we read the other would hang), then
    # the child is reaped with wait4 to get its own rusage.
    with tempfile.TemporaryFile() as fout, tempfile.TemporaryFile() as ferr:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=fout, stderr=ferr)
        _, status, usage = os.wait4(proc.pid, 0)
        fout.seek(0)
        ferr.seek(0)
        out, err = fout.read(), ferr.read()
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{err.decode(errors='replace')}")
    return wall, usage.ru_utime + usage.ru_stime, out.decode(errors="replace"), err.decode(errors="replace")


def median(xs: list[float]) -> float:
    return statistics.median(xs) if xs else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5, help="whole-process runs of each command per mode")
    ap.add_argument("--modes", default="cached,env",
                    help="cached (bytecode cached, as installed), env (as this shell runs)")
    ap.add_argument("--against", metavar="DIR", help="another checkout to time in the same alternation")
    ap.add_argument("--phase-runs", type=int, default=3, help="instrumented runs for the breakdown (0: none)")
    args = ap.parse_args()
    checkouts = {"this checkout": ROOT}
    if args.against:
        checkouts[f"against {args.against}"] = os.path.abspath(args.against)
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}; {os.cpu_count()} CPUs; "
          f"PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', '')!r} in this shell")
    with tempfile.TemporaryDirectory() as work:
        cwd = os.path.join(work, "out")
        os.mkdir(cwd)
        # Which backend the default choice takes here (said once, so the numbers say what they measure).
        env0 = child_env(ROOT, "env", "")
        _, _, out, _ = timed([sys.executable, "-m", "facerender", *COMMAND], env0, cwd)
        print(f"default backend: {out.strip()}")
        for mode in args.modes.split(","):
            results: dict[str, tuple[list[float], list[float]]] = {}
            cmds = {}
            for name, path in checkouts.items():
                cache = os.path.join(work, f"pyc-{mode}-{len(cmds)}")
                env = child_env(path, mode, cache)
                cmds[f"render ({name})"] = ([sys.executable, "-m", "facerender", *COMMAND], env)
            cmds['python -c "import numpy"'] = ([sys.executable, "-c", "import numpy"],
                                               child_env(ROOT, mode, os.path.join(work, f"pyc-{mode}-numpy")))
            if mode == "cached":  # fill each bytecode cache once; not counted
                for cmd, env in cmds.values():
                    timed(cmd, env, cwd)
            for _ in range(args.runs):
                for label, (cmd, env) in cmds.items():
                    wall, cpu, _, _ = timed(cmd, env, cwd)
                    results.setdefault(label, ([], []))
                    results[label][0].append(wall)
                    results[label][1].append(cpu)
            print(f"== mode {mode}: median of {args.runs} alternating whole-process runs; load average now "
                  f"{os.getloadavg()[0]:.2f}")
            for label, (walls, cpus) in results.items():
                print(f"  {label:40s} wall {median(walls):.3f} s  CPU {median(cpus):.3f} s   "
                      f"(walls {' '.join(f'{w:.2f}' for w in walls)})")
            if args.against:
                a, b = list(results)[:2]
                print(f"  ratio this/against: wall {median(results[a][0]) / median(results[b][0]):.2f}, "
                      f"CPU {median(results[a][1]) / median(results[b][1]):.2f}")
        if args.phase_runs:
            phase_breakdown(args.phase_runs, cwd, os.path.join(work, "pyc-cached-0"))
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


def phase_breakdown(runs: int, cwd: str, cache: str) -> None:
    """Median wall/CPU per phase over ``runs`` instrumented processes (bytecode cached)."""
    env = child_env(ROOT, "cached", cache)
    per: dict[str, list[tuple[float, float]]] = {}
    totals = []
    for _ in range(runs):
        t_exec = time.time()
        wall, cpu, _, err = timed([sys.executable, "-c", PHASES, repr(t_exec), *COMMAND], env, cwd)
        t_end = time.time()
        line = next(x for x in err.splitlines() if x.startswith("PHASES"))
        data = json.loads(line[len("PHASES"):])
        for label, w, c in data["marks"]:
            per.setdefault(label, []).append((w, c))
        per.setdefault("interpreter start (exec to first line)", []).append(
            (data["exec_to_start"], data["cpu_at_start"]))
        per.setdefault("exit (after the command to process gone)", []).append((t_end - data["end"], float("nan")))
        totals.append((wall, cpu))
    print(f"== phases (median of {runs} instrumented runs, bytecode cached; wall s / CPU s; the context "
          f"phase contains pyrender's import; load average {os.getloadavg()[0]:.2f})")
    order = [k for k in ORDER if k in per] + [k for k in per if k not in ORDER]
    for label in order:
        v = per[label]
        w = median([x[0] for x in v])
        c = [x[1] for x in v if x[1] == x[1]]
        print(f"  {label:52s} {w:6.3f} / {median(c):6.3f}" if c else f"  {label:52s} {w:6.3f} /    -")
    print(f"  {'whole process (instrumented)':52s} {median([t[0] for t in totals]):6.3f} / "
          f"{median([t[1] for t in totals]):6.3f}")


if __name__ == "__main__":
    main()
