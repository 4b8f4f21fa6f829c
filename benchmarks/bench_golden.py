"""Benchmark: checking the whole golden set, tier 1 (hash) against tier 2 (SSIM map), and the render cost.

Run:  python benchmarks/bench_golden.py [golden_images] [--repeat N]
      python benchmarks/bench_golden.py --sensitivity    # the measurements behind the tier-2 thresholds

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
from timing import best_time  # benchmarks/timing.py (this script's folder)  # noqa: E402


def sensitivity(size: int = 256) -> None:
    """SSIM-map minimum and bad-pixel count of single-FAP steps from neutral, for every FAP (thresholds' basis)."""
    import numpy as np

    from facerender import faps
    from facerender.render import render

    thr = G.Thresholds()
    steps = (1, 2, 5, 10, 20, 50, 200, 10000)
    print(f"single-FAP steps from neutral at {size} px (tongue FAPs with open_jaw 1080): "
          f"ssim_min/bad px; '=' identical; '*' caught by the defaults ({thr.ssim_min}, {thr.max_bad_pixels} px)")
    print(f"{'FAP':<24}" + "".join(f"{d:>14}" for d in steps))
    refs = {}
    for f in faps.low_level():
        base = np.zeros(faps.N_FAPS, np.int64)
        if f.group == 6:
            base[faps.index("open_jaw")] = 1080
        key = f.group == 6
        if key not in refs:
            refs[key] = render(base, size=size)
        cells = []
        for d in steps:
            v = base.copy()
            v[f.index] = min(v[f.index] + d, f.std_max)
            img = render(v, size=size)
            if np.array_equal(img, refs[key]):
                cells.append("=")
                continue
            r = G.compare(img, refs[key], tier=2, thresholds=thr)
            cells.append(f"{r.ssim_min:.3f}/{r.bad_pixels}{'' if r.passed else '*'}")
        print(f"{f.name:<24}" + "".join(f"{c:>14}" for c in cells), flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("directory", nargs="?", default=str(Path(__file__).resolve().parents[1] / G.DEFAULT_ROOT))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sensitivity", action="store_true", help="print the FAP-step sensitivity table instead")
    args = ap.parse_args(argv)
    if args.sensitivity:
        sensitivity()
        return 0

    store = G.GoldenStore(args.directory)
    names = store.names()
    if not names:
        print(f"no goldens in {args.directory}")
        return 1
    t_load = best_time(lambda: [store.load(n) for n in names], args.repeat, warm_up=False)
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

    copies = [g.image.copy() for g in goldens]

    def tier1_same():  # the verdict on an unchanged render: hashes only
        return [G.compare(c, g.image, actual_signature=g.signature, expected_signature=g.signature)
                for c, g in zip(copies, goldens)]

    def tier2_same():
        return [G.compare(c, g.image, tier=2) for c, g in zip(copies, goldens)]

    res1, res2 = tier1(), tier2()
    t1 = best_time(tier1, args.repeat, warm_up=False)
    t2 = best_time(tier2, args.repeat, warm_up=False)
    t1s = best_time(tier1_same, args.repeat, warm_up=False)
    t2s = best_time(tier2_same, args.repeat, warm_up=False)
    n = len(names)
    px = sum(g.image.shape[0] * g.image.shape[1] for g in goldens)
    print(f"golden set: {n} goldens in {args.directory}, {px / 1e6:.2f} Mpx in total")
    print(f"  tier-1 verdicts: {sum(r.passed for r in res1)}/{n} pass ({sum(r.tier == 1 for r in res1)} judged by "
          f"hash); tier-2 verdicts: {sum(r.passed for r in res2)}/{n} pass")
    print(f"  load PNG + sidecar + hash check : {t_load * 1e3:8.1f} ms  ({t_load / n * 1e3:6.2f} ms/golden)")
    print(f"  renderer start                  : {t_init * 1e3:8.1f} ms")
    print(f"  re-create (render / figure)     : {t_render * 1e3:8.1f} ms  ({t_render / n * 1e3:6.2f} ms/golden)")
    print(f"  compare against the fresh renders (a tier-1 mismatch also computes SSIM, as its diagnosis):")
    print(f"    tier 1 (auto, same signature) : {t1 * 1e3:8.1f} ms  ({t1 / n * 1e3:6.2f} ms/golden)")
    print(f"    tier 2 (SSIM map forced)      : {t2 * 1e3:8.1f} ms  ({t2 / n * 1e3:6.2f} ms/golden)")
    print(f"  compare unchanged images (every verdict a pass):")
    print(f"    tier 1 (hash only)            : {t1s * 1e3:8.1f} ms  ({t1s / n * 1e3:6.2f} ms/golden)")
    print(f"    tier 2 (SSIM map forced)      : {t2s * 1e3:8.1f} ms  ({t2s / n * 1e3:6.2f} ms/golden)")
    print(f"    ratio tier 2 / tier 1         : {t2s / t1s:8.1f} x")
    print(f"  whole check, tier 1 (load+render+compare): {(t_load + t_render + t1):.2f} s;"
          f" tier 2: {(t_load + t_render + t2):.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
