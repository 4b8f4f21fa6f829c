"""Benchmark: a 60 s, 25 fps stream combined with an envelope, as a sentence, against plain numpy.

    python benchmarks/bench_streams.py [--seconds 60] [--fps 25] [--repeat 7]

Writes a talk-like .fap of the given length (the library's visemes in turn), then times, best of
``--repeat``:

* ``read``      reading that .fap file (fapfile.read_fap, a Python loop over lines);
* ``sentence``  ``fap(take)[mouth] & envelope(joy, 0.3, T - 0.8, 0.5)[~mouth]`` evaluated in full
                (parse, envelope, two masks, one overlap, domain checks; the take is read once and then
                cached by file, modification time and size, so this is what the language and the
                frame-wise kernels cost);
* ``first``     the same with the cache cleared before each run (so including ``read``);
* ``stream ops`` the same combination on streams already in memory (``Operators``: mask, mask, overlap);
* ``numpy``     the baseline: the same result by hand in numpy on the same arrays (envelope from
                ``animate.envelope``, ``np.where`` per mask, the overlap as a select, one domain check).

Checks that all three give the same frames, and prints the ratios to the numpy baseline. Target (issue 13):
``sentence`` under 50 ms for 60 s at 25 fps (1 500 frames).
"""
from __future__ import annotations

import argparse
import os
import platform
import tempfile
from pathlib import Path

import numpy as np

from facerender import domains, masks
from facerender.animate import envelope
from facerender.fapfile import read_fap, write_fap
from facerender.library import default_library
from timing import best_time  # benchmarks/timing.py (this script's folder)
from facerender.streams import Stream, evaluate
from facerender.streams.frameops import Operators, StreamLayer


def talk_values(seconds: float, fps: float) -> np.ndarray:
    lib = default_library()
    visemes = [lib.lookup(n).state for n in lib.names() if n.startswith("viseme_")]
    n = int(round(seconds * fps))
    k = np.arange(n) // max(1, int(fps * 0.12))  # a new viseme every 0.12 s
    table = np.stack([v.values for v in visemes])
    return table[k % len(table)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--fps", type=float, default=25.0)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    T, fps = args.seconds, args.fps
    hold = T - 0.8
    with tempfile.TemporaryDirectory() as tmp:
        take = Path(tmp) / "take.fap"
        values = talk_values(T, fps)
        write_fap(take, values, fps=fps)
        sentence = f'fap("{take}")[mouth] & envelope(joy, 0.3, {hold:g}, 0.5)[~mouth]'
        joy = default_library().lookup("joy").state
        mouth = masks.get("mouth")
        talk = read_fap(take).values
        std = domains.get("standard")

        def run_sentence():
            return evaluate(sentence, fps=fps).values

        def run_ops():
            ops = Operators()
            a = StreamLayer(Stream(talk, fps, "take"), mouth, 0)
            e = StreamLayer(Stream(envelope(joy, 0.3, hold, 0.5, fps=fps), fps, "envelope"), ~mouth, 0)
            return ops.overlap(StreamLayer(a.state, mouth, 1), e).state.values

        def run_numpy():
            env = envelope(joy, 0.3, hold, 0.5, fps=fps)
            n = max(len(talk), len(env))
            a = np.where(mouth.bits, talk[np.minimum(np.arange(n), len(talk) - 1)], 0)
            b = np.where(~mouth.bits, env[np.minimum(np.arange(n), len(env) - 1)], 0)
            out = np.where(a != 0, a, b)  # disjoint masks: the non-zero one wins
            domains.enforce(out, std, "error", "result")
            return out

        ref = run_numpy()
        assert np.array_equal(run_sentence(), ref) and np.array_equal(run_ops(), ref), "results differ"
        from facerender.streams.language import _read_fap

        def run_first():
            _read_fap.cache_clear()
            return run_sentence()

        t_read = best_time(lambda: read_fap(take), args.repeat)
        t_first = best_time(run_first, args.repeat)
        t_sentence = best_time(run_sentence, args.repeat)
        t_ops = best_time(run_ops, args.repeat)
        t_numpy = best_time(run_numpy, args.repeat)
    print(f"facerender streams benchmark: {T:g} s at {fps:g} fps = {len(ref)} frames; "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, numpy {np.__version__}")
    print(f"  read .fap          {t_read * 1e3:8.2f} ms")
    print(f"  first (with read)  {t_first * 1e3:8.2f} ms   {t_first / t_numpy:6.1f} x numpy")
    print(f"  sentence           {t_sentence * 1e3:8.2f} ms   {t_sentence / t_numpy:6.1f} x numpy   target < 50 ms: "
          f"{'met' if t_sentence < 0.05 else 'NOT met'}")
    print(f"  stream ops         {t_ops * 1e3:8.2f} ms   {t_ops / t_numpy:6.1f} x numpy")
    print(f"  numpy baseline     {t_numpy * 1e3:8.2f} ms")


if __name__ == "__main__":
    main()
