"""Benchmark: face-api's SSD detector and FaceExpressionNet in numpy (facerender.judge.faceapi), vs the
straightforward port (convolutions as einsum/tensordot over strided patch views), in one process.

    python benchmarks/bench_judge_faceapi.py [--repeat 3]

Prints seconds per 512 x 512 image for the detector (ours, the baseline, their ratio) and for the
classifier on one face box; the baseline's boxes and scores are checked to equal ours (|d| < 1e-4), so
it computes the same thing. Needs face-api's model files (docs/judge.md).
"""
from __future__ import annotations

import argparse
import os
import platform
from unittest import mock

import numpy as np
from skimage import data

from facerender.judge.faceapi import expression, layers, ssd
from timing import best_time  # benchmarks/timing.py (this script's folder)


# ---- the baseline: convolution over strided patch views -------------------------------------------

def _patches(x, k, s):
    x = layers.pad_same(x, k, s)
    h, w, c = x.shape
    ho, wo = (h - k) // s + 1, (w - k) // s + 1
    st = x.strides
    return np.lib.stride_tricks.as_strided(x, (ho, wo, k, k, c), (st[0] * s, st[1] * s, st[0], st[1], st[2]))


def naive_conv2d(x, f, s):
    if f.shape[0] == 1 and s == 1:
        return x @ f[0, 0]
    return np.tensordot(_patches(x, f.shape[0], s), f, axes=([2, 3, 4], [0, 1, 2]))


def naive_depthwise(x, f, s):
    return np.einsum("hwijc,ijc->hwc", _patches(x, f.shape[0], s), f[:, :, :, 0])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rgb = data.astronaut()
    ours = ssd.detect(rgb)
    with mock.patch.object(layers, "conv2d", naive_conv2d), mock.patch.object(layers, "depthwise", naive_depthwise):
        theirs = ssd.detect(rgb)
        t_base = best_time(lambda: ssd.detect(rgb), args.repeat)
    assert len(ours) == len(theirs) and all(
        max(abs(a - b) for a, b in zip(o.box + (o.score,), t.box + (t.score,))) < 1e-4 for o, t in zip(ours, theirs))
    t_ssd = best_time(lambda: ssd.detect(rgb), args.repeat)
    box = ours[0].box
    t_cls = best_time(lambda: expression.predict(rgb, box), args.repeat)
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} cpus, numpy {np.__version__}")
    print(f"detector (SSD MobileNet v1, 512 px): {t_ssd:.3f} s/image; baseline (strided einsum) {t_base:.3f} s; "
          f"{t_base / t_ssd:.1f}x faster")
    print(f"classifier (FaceExpressionNet, 112 px): {t_cls * 1000:.1f} ms/face")


if __name__ == "__main__":
    main()
