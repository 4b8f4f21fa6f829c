"""Where the skin creases: the per-vertex crease attribute the face shader reads.

The face shader (``data/shaders/face.frag``) darkens skin by how much it is compressed against its rest
shape: the smallest principal stretch, from screen-space derivatives of the deformed and the rest
position, so nothing is computed per frame on the CPU and the rest state shades exactly as before.
Strong compression darkens any skin (a frown bunching the glabella); lighter compression darkens only
the crease lines laid here on the rest face from its feature points (``data/face/creases.json``):
forehead lines above the brows, the glabella's vertical lines and the nasolabial fold. Lines sit on
the skin, so they travel with it. Rigid parts and the inside of the mouth never crease.
"""
from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources

import numpy as np

from .regions import RIGID_PARTS
from .shapes import raised_cosine

NO_CREASE = RIGID_PARTS + ("mouth_upper", "mouth_lower")  # the rigid parts and the mouth's lining
SIDES = {"l": {"9.5": "9.5", "8.3": "8.3", "brow": ("4.1", "4.3", "4.5"), "sign": 1.0},
         "r": {"9.5": "9.4", "8.3": "8.4", "brow": ("4.2", "4.4", "4.6"), "sign": -1.0}}


@lru_cache(maxsize=1)
def recipe() -> dict:
    with resources.files("facerender.data").joinpath("face/creases.json").open() as fh:
        return json.load(fh)


def _unit(model, name: str) -> float:
    return float(model.fapu[name]) * 1024.0


def _in_regions(model, names) -> np.ndarray:
    ids = [model.region_names.index(n) for n in names if n in model.region_names]
    return np.isin(np.asarray(model.region), ids)


def _has(model, *points) -> bool:
    return all(p in model.fp_positions for p in points)


def forehead_lines(model, v: np.ndarray, spec: dict) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal lines at fixed heights above each side's brow line (brow points, interpolated in x);
    they answer vertical compression."""
    out = np.zeros(len(v))
    ens, es = _unit(model, "ENS"), _unit(model, "ES")
    mask = _in_regions(model, spec["regions"])
    for side in SIDES.values():
        if not _has(model, *side["brow"]):
            continue
        pts = np.array([model.fp(p) for p in side["brow"]])
        xs = side["sign"] * pts[:, 0]
        order = np.argsort(xs)
        sel = mask & (side["sign"] * v[:, 0] >= 0)
        ax = side["sign"] * v[sel, 0]
        h = v[sel, 1] - np.interp(ax, xs[order], pts[order, 1])
        lines = np.zeros(sel.sum())
        for k in range(int(spec["count"])):
            centre = (spec["first_above_brow_ENS"] + k * spec["spacing_ENS"]) * ens
            lines = np.maximum(lines, raised_cosine(np.abs(h - centre) / (spec["half_width_ENS"] * ens)))
        start, end = np.sort(xs)[1], xs.max() + spec["lateral_from_outer_brow_ES"] * es
        fade = raised_cosine(np.maximum(ax - start, 0.0) / (end - start))  # lines end beyond the outer brow
        out[sel] = np.maximum(out[sel], lines * fade)
    return out, np.full(len(v), np.pi / 2)


def glabella_lines(model, v: np.ndarray, spec: dict) -> tuple[np.ndarray, np.ndarray]:
    """Two vertical lines either side of the midline, from above the inner brow heads to the nasal root;
    they answer horizontal compression."""
    if not _has(model, "4.1", "4.2"):
        return np.zeros(len(v)), np.zeros(len(v))
    ens, es = _unit(model, "ENS"), _unit(model, "ES")
    y0 = 0.5 * (model.fp("4.1")[1] + model.fp("4.2")[1])
    lo, hi = y0 - spec["below_inner_brow_ENS"] * ens, y0 + spec["above_inner_brow_ENS"] * ens
    across = raised_cosine(np.abs(np.abs(v[:, 0]) - spec["offset_ES"] * es) / (spec["half_width_ES"] * es))
    mid = 0.5 * (lo + hi)
    along = raised_cosine(np.maximum(np.abs(v[:, 1] - mid) - 0.25 * (hi - lo), 0.0) / (0.25 * (hi - lo)))
    return np.where(_in_regions(model, spec["regions"]), across * along, 0.0), np.zeros(len(v))


def nasolabial_lines(model, v: np.ndarray, spec: dict) -> tuple[np.ndarray, np.ndarray]:
    """Per side a bent line (quadratic Bezier in the front view) from beside the nose wing to beside and
    below the mouth corner, fading in over its first and out over its last fifth; it answers
    compression across the line."""
    out, angle = np.zeros(len(v)), np.zeros(len(v))
    mw, mns = _unit(model, "MW"), _unit(model, "MNS")
    mask = _in_regions(model, spec["regions"])
    for side in SIDES.values():
        a_id, b_id = side[spec["from"]["point"]], side[spec["to"]["point"]]
        if not _has(model, a_id, b_id):
            continue
        s = side["sign"]
        a = model.fp(a_id)[:2] + [s * spec["from"]["out_MW"] * mw, spec["from"]["up_MNS"] * mns]
        b = model.fp(b_id)[:2] + [s * spec["to"]["out_MW"] * mw, spec["to"]["up_MNS"] * mns]
        c = 0.5 * (a + b) + [s * spec["bend"]["out_MW"] * mw, 0.0]
        t = np.linspace(0.0, 1.0, 65)[:, None]
        curve = (1 - t) ** 2 * a + 2 * (1 - t) * t * c + t ** 2 * b
        tangent = 2 * (1 - t) * (c - a) + 2 * t * (b - c)
        hw = spec["half_width_MW"] * mw  # only vertices within reach of the curve (its box widened by hw)
        near = np.all((v[:, :2] > curve.min(axis=0) - hw) & (v[:, :2] < curve.max(axis=0) + hw), axis=1)
        sel = np.nonzero(mask & (s * v[:, 0] > 0) & near)[0]
        d = np.linalg.norm(v[sel, None, :2] - curve[None], axis=2)
        k = np.argmin(d, axis=1)
        tk = t[k, 0]
        ends = raised_cosine(np.maximum(np.abs(tk - 0.5) - 0.3, 0.0) / 0.2)
        out[sel] = raised_cosine(d[np.arange(len(sel)), k] / hw) * ends
        angle[sel] = np.arctan2(tangent[k, 1], tangent[k, 0]) + np.pi / 2
    return out, angle


def crease_lines(model) -> np.ndarray:
    """(V, 2): per vertex the crease line's strength s in [0, 1] times (cos 2θ, sin 2θ), θ the front-view
    direction of the compression it answers (doubled, so θ and θ + π are the same and neighbours
    interpolate smoothly). Where two lines meet, the stronger one wins."""
    v = np.asarray(model.vertices, dtype=np.float64)
    r = recipe()
    strength, angle = np.zeros(len(v)), np.zeros(len(v))
    for name, fn in (("forehead", forehead_lines), ("glabella", glabella_lines), ("nasolabial", nasolabial_lines)):
        if name in r:
            s, a = fn(model, v, r[name])
            take = s > strength
            strength, angle = np.where(take, s, strength), np.where(take, a, angle)
    strength = np.clip(strength, 0.0, 1.0)
    return strength[:, None] * np.stack([np.cos(2 * angle), np.sin(2 * angle)], axis=1)


def crease_attributes(model) -> tuple[np.ndarray, np.ndarray]:
    """(gain (V,), lines (V, 2)) float32 for the shader: gain 0 where the mesh never creases (teeth, tongue,
    eyeballs, mouth bag, ears), 1 on skin; lines as ``crease_lines`` (0 on rigid parts). A model without
    regions creases everywhere, without lines."""
    n = len(model.vertices)
    names, region = getattr(model, "region_names", None), getattr(model, "region", None)
    if names is None or region is None:
        return np.ones(n, dtype=np.float32), np.zeros((n, 2), dtype=np.float32)
    rigid = _in_regions(model, NO_CREASE)
    lines = crease_lines(model)
    lines[rigid] = 0.0
    return (~rigid).astype(np.float32), lines.astype(np.float32)
