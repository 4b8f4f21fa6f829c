"""Benchmark: checking the whole golden set, tier 1 (hash) against tier 2 (SSIM map), and the render cost.

Run:  python benchmarks/bench_golden.py [golden_images] [--repeat N]

Prints, for the golden set: loading the goldens, re-creating them (renders and figures), tier 1 (exact
hash, SSIM skipped because the pixels match) and tier 2 (SSIM map on the face's bounding box forced
for every golden), as totals and per golden, and tier 2's cost as a ratio of tier 1's measured in the
same run. No assertion: numbers to read.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from facerender import golden as G  # noqa: E402


def best_of(repeat: int, fn) -> float:
    """Smallest wall time of ``repeat`` calls (the least disturbed run), in seconds."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("directory", nargs="?", default=str(Path(__file__).resolve().parents[1] / G.DEFAULT_ROOT))
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    store = G.GoldenStore(args.directory)
    names = store.names()
    if not names:
        print(f"no goldens in {args.directory}")
        return 1
    t_load = best_of(args.repeat, lambda: [store.load(n) for n in names])
    goldens = [store.load(n) for n in names]

    t0 = time.perf_counter()
    signature = G.current_signature()  # creates the renderer (one GL context per process)
    t_init = time.perf_counter() - t0
    t0 = time.perf_counter()
    actual = [G.render_from_inputs(g.inputs) for g in goldens]
    t_render = time.perf_counter() - t0

    def tier1():
        return [G.compare(a, g.image, actual_signature=signature, expected_signature=g.signature)
                for a, g in zip(actual, goldens)]

    def tier2():
        return [G.compare(a, g.image, tier=2) for a, g in zip(actual, goldens)]

    res1, res2 = tier1(), tier2()
    t1 = best_of(args.repeat, tier1)
    t2 = best_of(args.repeat, tier2)
    n = len(names)
    px = sum(g.image.shape[0] * g.image.shape[1] for g in goldens)
    print(f"golden set: {n} goldens in {args.directory}, {px / 1e6:.2f} Mpx in total")
    print(f"  tier-1 verdicts: {sum(r.passed for r in res1)}/{n} pass ({sum(r.tier == 1 for r in res1)} judged by "
          f"hash); tier-2 verdicts: {sum(r.passed for r in res2)}/{n} pass")
    print(f"  load PNG + sidecar + hash check : {t_load * 1e3:8.1f} ms  ({t_load / n * 1e3:6.2f} ms/golden)")
    print(f"  renderer start                  : {t_init * 1e3:8.1f} ms")
    print(f"  re-create (render / figure)     : {t_render * 1e3:8.1f} ms  ({t_render / n * 1e3:6.2f} ms/golden)")
    print(f"  tier 1 compare (hash)           : {t1 * 1e3:8.1f} ms  ({t1 / n * 1e3:6.2f} ms/golden)")
    print(f"  tier 2 compare (SSIM map)       : {t2 * 1e3:8.1f} ms  ({t2 / n * 1e3:6.2f} ms/golden)")
    print(f"  ratio tier 2 / tier 1           : {t2 / t1:8.1f} x")
    print(f"  whole check, tier 1 (load+render+compare): {(t_load + t_render + t1):.2f} s;"
          f" tier 2: {(t_load + t_render + t2):.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
