"""Re-measure facerender/data/face/tested_ranges.csv and tested_pairs.csv on the current face and motion.

Run: python docs/make_tested_ranges.py [--write]

For every FAP alone (and for every inner/outer lip pair moved together, the way MPEG-4 streams move
them), walk out from 0 towards each end of the human domain (data/domains.csv) in 1/32 steps and keep
the last value at which no triangle of the face turns over and neither the lips nor the eyelids pass
through each other.
Prints the table; ``--write`` replaces the two CSV files (they are data the tests read).
"""
from __future__ import annotations

import argparse
import csv
from importlib import resources
from pathlib import Path

import numpy as np

from facerender import faps
from facerender.face.deform import deform
from facerender.face.model import FaceModel

STEPS = 32
DATA = Path(__file__).resolve().parents[1] / "facerender" / "data" / "face"
PAIRS = [(a, a + 47) for a in range(4, 14)]  # inner lip FAP 4..13 and its outer twin 51..60


def human_domain() -> dict[int, tuple[int, int]]:
    with resources.files("facerender.data").joinpath("domains.csv").open(newline="") as fh:
        return {int(r["fap"]): (int(r["human_min"]), int(r["human_max"])) for r in csv.DictReader(fh)}


def clean(model, states: np.ndarray) -> np.ndarray:
    """Per state: True if no triangle turned over and neither the lips nor the lids interpenetrate."""
    f = model.faces
    v0 = model.vertices

    def normals(v):
        return np.cross(v[..., f[:, 1], :] - v[..., f[:, 0], :], v[..., f[:, 2], :] - v[..., f[:, 0], :])

    n0 = normals(v0)
    ok = np.linalg.norm(n0, axis=1) > 1e-12
    up, lo = model.contours["lip_upper"], model.contours["lip_lower"]
    out = deform(model, states)
    flips = ((np.einsum("nij,ij->ni", normals(out), n0) <= 0) & ok).sum(axis=1)
    lips = (out[:, up, 1] >= out[:, lo, 1] - 1e-12).all(axis=1)
    for eye in ("l", "r"):  # nor do the lids: the upper margin never passes below the lower one
        lu, ll = model.contours.get(f"lid_upper_{eye}"), model.contours.get(f"lid_lower_{eye}")
        if lu is not None and ll is not None and len(lu) == len(ll):
            lips &= (out[:, lu, 1] >= out[:, ll, 1] - 1e-12).all(axis=1)
    return (flips == 0) & lips


def clean_range(model, columns: list[int], lo: int, hi: int) -> tuple[int, int]:
    """The largest [a, b] around 0 inside [lo, hi] that is clean at every 1/STEPS step (all columns equal)."""
    result = []
    for end in (lo, hi):
        if end == 0:
            result.append(0)
            continue
        values = np.round(np.linspace(0, end, STEPS + 1)[1:]).astype(int)
        states = np.zeros((len(values), faps.N_FAPS))
        for c in columns:
            states[:, c] = values
        good = clean(model, states)
        bad = np.nonzero(~good)[0]
        result.append(int(values[bad[0] - 1]) if len(bad) and bad[0] > 0 else (0 if len(bad) else int(end)))
    return result[0], result[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="replace the CSV files")
    args = ap.parse_args()
    model = FaceModel.default()
    dom = human_domain()
    rows = []
    for f in faps.low_level():
        lo, hi = dom[f.number]
        a, b = clean_range(model, [f.index], lo, hi)
        full = (a, b) == (lo, hi)
        basis = ("human domain (data/domains.csv): the face deforms cleanly across all of it" if full else
                 f"largest tested fraction of the human domain [{lo}, {hi}] without folded triangles")
        rows.append({"fap": f.number, "name": f.name, "min": a, "max": b, "std_min": f.std_min, "std_max": f.std_max,
                     "basis": basis})
        print(f"{f.number:3d} {f.name:24s} [{a:7d}, {b:7d}] of [{lo}, {hi}]{'' if full else '  *'}")
    pair_rows = []
    for a_num, b_num in PAIRS:
        fa, fb = faps.get(a_num), faps.get(b_num)
        lo, hi = dom[a_num]
        a, b = clean_range(model, [fa.index, fb.index], lo, hi)
        pair_rows.append({"inner": a_num, "outer": b_num, "name": fa.name, "min": a, "max": b,
                          "basis": "both at the same value (a stream's usual inner + outer contour)"})
        print(f"pair {a_num}+{b_num} {fa.name:20s} [{a}, {b}] of [{lo}, {hi}]")
    if args.write:
        for path, table in ((DATA / "tested_ranges.csv", rows), (DATA / "tested_pairs.csv", pair_rows)):
            with path.open("w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=list(table[0].keys()), lineterminator="\n")
                w.writeheader()
                w.writerows(table)
            print("wrote", path)


if __name__ == "__main__":
    main()
