"""Benchmark: the batched operators vs a straightforward per-state, per-FAP Python loop, in one process.

    python benchmarks/bench_algebra.py [--states 100000] [--loop-states 10000] [--repeat 5]

Prints states per second for sum, amplify and overlap with two threads and with one (the default
domain check on), with one thread and on_range="allow", a plain numpy round trip, the per-state
loop, and the ratios of the best batched rate to the loop and to plain numpy. The loop runs on the first
``--loop-states`` states (a rate does not depend on the count) and its results are checked to equal
the batched ones, so the baseline computes the same thing. Targets (issue 6): >= 3 M states/s for
sum and amplify on a 2-core machine, and >= 30x the loop.
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from facerender import domains, faps
from facerender.algebra import add_batch, amplify_batch, overlap_batch, sum_weights
from timing import best_time  # benchmarks/timing.py (this script's folder)

N = faps.N_FAPS


# ---- the baseline: what one writes without numpy batches -----------------------------------------

def loop_add(s_rows, t_rows, v):
    ws, wt = sum_weights(v)
    return [[round(ws * a + wt * b) for a, b in zip(s, t)] for s, t in zip(s_rows, t_rows)]


def loop_amplify(s_rows, w):
    return [[round(w * a) for a in s] for s in s_rows]


def loop_overlap(a_rows, b_rows, pa, pb):
    """Values and, per FAP, the priority each value came from (what the overlapper returns)."""
    out, prio = [], []
    for a, b in zip(a_rows, b_rows):
        row, prow = [], []
        for x, y, p, q in zip(a, b, pa, pb):
            if x != 0 and y != 0:
                if p == q:
                    raise ValueError("equal priorities")
                a_wins = p > q
            elif x != 0 or y != 0:
                a_wins = x != 0
            else:
                a_wins = p > q
            row.append(x if a_wins else y)
            prow.append(p if a_wins else q)
        out.append(row)
        prio.append(prow)
    return out, prio


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=100_000)
    ap.add_argument("--loop-states", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    n, m = args.states, min(args.loop_states, args.states)

    rng = np.random.default_rng(0)
    hum = domains.get("human")  # realistic values, inside every domain
    s = rng.integers(hum.lo, hum.hi + 1, size=(n, N))
    t = rng.integers(hum.lo, hum.hi + 1, size=(n, N))
    t[rng.random((n, N)) < 0.5] = 0  # overlap needs zeros to pick through
    pa = rng.permutation(N)  # per-FAP priorities, never equal between the operands
    pb = (pa + 1) % N
    out = np.empty((n, N), dtype=np.int64)
    s_rows, t_rows = s[:m].tolist(), t[:m].tolist()
    pa_l, pb_l = pa.tolist(), pb.tolist()

    ws, wt = sum_weights(0.3)
    cases = [
        ("sum  S +_0.3 T", lambda: add_batch(s, t, 0.3, out=out),
         lambda: add_batch(s, t, 0.3, on_range="allow", out=out),
         lambda: np.rint(ws * s + wt * t).astype(np.int64),
         lambda: loop_add(s_rows, t_rows, 0.3), lambda: add_batch(s[:m], t[:m], 0.3)),
        ("amplify 0.7 * S", lambda: amplify_batch(s, 0.7, out=out),
         lambda: amplify_batch(s, 0.7, on_range="allow", out=out),
         lambda: np.rint(0.7 * s).astype(np.int64),
         lambda: loop_amplify(s_rows, 0.7), lambda: amplify_batch(s[:m], 0.7)),
        ("overlap S Ω T", lambda: overlap_batch(s, t, None, None, pa, pb, out=out), None, None,
         lambda: loop_overlap(s_rows, t_rows, pa_l, pb_l), lambda: overlap_batch(s[:m], t[:m], None, None, pa, pb)),
    ]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"facerender algebra benchmark: {n} states x {N} FAPs, loop baseline on {m} states, best of "
          f"{args.repeat}; numpy {np.__version__}, Python {platform.python_version()}, {os.cpu_count()} CPUs, "
          f"load average {load:.2f}")
    print("M states/s; 'plain numpy' is np.rint(v*s + (1-v)*t).astype(int) without checks")
    print("(cpu: one thread timed by process CPU time, which other processes on a busy machine disturb less)")
    head = ["operator", "threads=2", "threads=1", "1, cpu", "1, no check", "plain numpy", "loop", "vs loop",
            "vs plain"]
    print(f"{head[0]:<17}" + "".join(f"{h:>12}" for h in head[1:]))
    saved = os.environ.get("FACERENDER_THREADS")
    for name, batched, unchecked, plain, loop, subset in cases:
        got = loop()
        if not np.array_equal(np.asarray(got, dtype=np.int64), np.asarray(subset(), dtype=np.int64)):
            raise SystemExit(f"{name}: the loop and the batched operator disagree; the benchmark is void")
        os.environ["FACERENDER_THREADS"] = "2"
        t2 = best_time(batched, args.repeat)
        os.environ["FACERENDER_THREADS"] = "1"
        t1 = best_time(batched, args.repeat)
        tc = best_time(batched, args.repeat, time.process_time)
        tu = best_time(unchecked, args.repeat) if unchecked else None
        tp = best_time(plain, args.repeat) if plain else None
        tl = best_time(loop, max(1, args.repeat // 2))
        cols = [n / t2 / 1e6, n / t1 / 1e6, n / tc / 1e6, n / tu / 1e6 if tu else None, n / tp / 1e6 if tp else None,
                m / tl / 1e6]
        text = "".join(f"{c:>12.2f}" if c is not None else f"{'-':>12}" for c in cols)
        best = max(n / t2, n / t1)
        vs_plain = f"{best / (n / tp):>11.1f}x" if tp else f"{'-':>12}"
        print(f"{name:<17}{text}{best / (m / tl):>11.0f}x{vs_plain}")
    if saved is None:
        os.environ.pop("FACERENDER_THREADS", None)
    else:
        os.environ["FACERENDER_THREADS"] = saved


if __name__ == "__main__":
    main()
