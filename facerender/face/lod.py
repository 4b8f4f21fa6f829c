"""Level-of-detail render meshes: lighter triangulations of a face over a subset of its own vertices.

A level keeps some of the model's vertices and re-triangulates the others away by edge collapse
(meshoptimizer's simplifier, which only ever collapses onto existing vertices). Because every kept
vertex is an original one, a frame deforms the full model as usual and draws the kept rows: the
deformation is exact wherever there is a vertex, and nothing needs carrying over. Kept whole (recipe in
``data/lod.json``): the listed regions (eyes, lids, lips, mouth, teeth, brows), every feature point and
contour vertex, and every triangle on a region or mesh border, so borders stay where they are.

Levels are derived from any ``FaceModel`` and cached beside it like the deformation fields (same places,
``face_lod.npz``, keyed by a hash of the mesh, its regions, points, contours and this recipe). Without
the simplifier (the ``lod`` extra) and without a cache, a model has no levels and renders at full
resolution; ``levels_note`` says why.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import FacerenderError

CACHE_NAME = "face_lod.npz"
CACHE_FORMAT = "facerender-lod/1"
DETAILS = ("full", "auto")  # besides the level names of data/lod.json


class LODError(FacerenderError, ValueError):
    """A bad detail setting (unknown level name)."""


@dataclass(frozen=True)
class RenderMesh:
    """One level: ``keep`` (K,) sorted original vertex indices, ``faces`` (F, 3) indices into ``keep``."""

    name: str
    keep: np.ndarray
    faces: np.ndarray
    full_normals: bool = False  # shade with the full mesh's vertex normals (the recipe's "normals": "full")

    @property
    def n_triangles(self) -> int:
        return int(len(self.faces))


@lru_cache(maxsize=1)
def recipe() -> dict:
    """The level recipe from ``data/lod.json``."""
    return json.loads(_recipe_bytes())


@lru_cache(maxsize=1)
def _recipe_bytes() -> bytes:
    return resources.files("facerender.data").joinpath("lod.json").read_bytes()


def level_names() -> tuple[str, ...]:
    """The levels of the recipe, lightest first (by their ``max_size``)."""
    levels = recipe()["levels"]
    return tuple(sorted(levels, key=lambda k: levels[k]["max_size"]))


def check_detail(detail: str) -> str:
    """``detail`` lower-cased if it is "full", "auto" or a level name; else a ``LODError`` listing them."""
    key = str(detail).strip().lower()
    if key not in DETAILS + level_names():
        raise LODError(f"unknown detail {detail!r}: choose {', '.join(DETAILS + level_names())}")
    return key


def choose(detail: str, width: int, height: int) -> str:
    """The level to draw for ``detail`` at this picture size: "full" or a level name.

    "auto" takes the lightest level whose ``max_size`` covers the picture's larger side, else "full"."""
    key = check_detail(detail)
    if key != "auto":
        return key
    side = max(int(width), int(height))
    levels = recipe()["levels"]
    for name in level_names():
        if side <= levels[name]["max_size"]:
            return name
    return "full"


def lod_key(model) -> str:
    """Hash of everything a level depends on: mesh, regions, feature points, contours, recipe and code."""
    from .basis import hash_arrays

    h = hashlib.blake2b(CACHE_FORMAT.encode(), digest_size=32)
    hash_arrays(h, model.vertices, model.faces, model.region)
    meta = {"fpv": {k: int(v) for k, v in sorted(model.feature_points.items())},
            "contours": {k: [int(i) for i in v] for k, v in sorted(model.contours.items())},
            "regions": list(model.region_names)}
    h.update(json.dumps(meta, sort_keys=True).encode())
    h.update(_recipe_bytes())
    h.update(Path(__file__).read_bytes())
    return h.hexdigest()


# ------------------------------------------------------------------------------------------ building
def _simplify_fn():
    """meshoptimizer's ``simplify`` and its lock-border flag, or None when the ``lod`` extra is missing."""
    try:
        import meshoptimizer
    except ImportError:
        return None
    return meshoptimizer.simplify, int(meshoptimizer.SIMPLIFY_LOCK_BORDER)


def simplifier_available() -> bool:
    return _simplify_fn() is not None


def locked_vertices(model) -> np.ndarray:
    """(V,) bool: vertices no level may remove (kept regions, feature points, contours)."""
    lock = np.isin(model.region, [model.region_names.index(n) for n in recipe()["keep_regions"]
                                  if n in model.region_names])
    lock[np.fromiter(model.feature_points.values(), dtype=np.int64, count=len(model.feature_points))] = True
    for c in model.contours.values():
        lock[np.asarray(c, dtype=np.int64)] = True
    return lock


def build_level(model, name: str) -> RenderMesh:
    """Level ``name`` of ``model``, freshly simplified (a fraction of a second); needs the ``lod`` extra."""
    fn = _simplify_fn()
    if fn is None:
        raise LODError("building a level of detail needs meshoptimizer: pip install 'facerender[lod]'")
    simplify, lock_border = fn
    spec = recipe()["levels"][name]
    faces = np.asarray(model.faces, dtype=np.int64)
    positions = np.ascontiguousarray(model.vertices, dtype=np.float32)
    lock = locked_vertices(model)
    reg = np.asarray(model.region)[faces]
    col = np.asarray(model.vertex_colors, dtype=np.int64)[:, :3][faces]  # (F, 3 corners, rgb)
    flat = (col.max(axis=1) - col.min(axis=1)).max(axis=1) <= int(recipe().get("colour_tolerance", 0))
    free = ~lock[faces].any(axis=1) & (reg[:, 0] == reg[:, 1]) & (reg[:, 1] == reg[:, 2]) & flat
    parts = [faces[~free]]  # kept whole: locked vertices, region borders
    for r in np.unique(reg[free, 0]):
        group = faces[free & (reg[:, 0] == r)]
        indices = np.ascontiguousarray(group.ravel(), dtype=np.uint32)
        target = 3 * max(1, int(round(spec["ratio"] * len(group))))
        dest = np.zeros(len(indices), dtype=np.uint32)
        n = simplify(dest, indices, positions, target_index_count=target, target_error=float(spec["error"]),
                     options=lock_border)
        parts.append(dest[:n].reshape(-1, 3).astype(np.int64))
    tri = np.concatenate(parts)
    tri = tri[np.argsort(_face_order(tri), kind="stable")]  # a fixed order, whatever the groups' order
    keep = np.unique(tri)
    pos = np.full(len(model.vertices), -1, dtype=np.int64)
    pos[keep] = np.arange(len(keep))
    return RenderMesh(name, keep, pos[tri], spec.get("normals") == "full")


def _face_order(tri: np.ndarray) -> np.ndarray:
    """A sort key keeping each triangle near its neighbours (by its smallest vertex index)."""
    return tri.min(axis=1)


def build_levels(model) -> dict[str, RenderMesh]:
    return {name: build_level(model, name) for name in level_names()}


# ------------------------------------------------------------------------------------------ cache
def _pack(levels: dict[str, RenderMesh], key: str) -> dict[str, np.ndarray]:
    out = {"key": np.array(key), "names": np.array(list(levels))}
    for name, lv in levels.items():
        out[f"{name}.keep"] = lv.keep.astype(np.int32)
        out[f"{name}.faces"] = lv.faces.astype(np.int32)
    return out


def _unpack(z) -> dict[str, RenderMesh]:
    levels = recipe()["levels"]
    return {str(n): RenderMesh(str(n), np.asarray(z[f"{n}.keep"], dtype=np.int64),
                               np.asarray(z[f"{n}.faces"], dtype=np.int64),
                               levels.get(str(n), {}).get("normals") == "full") for n in z["names"]}


def _cache_paths(model, key: str) -> tuple[list[Path], Path | None]:
    """The field cache's places (``basis._cache_paths``, which needs the key to place a user's identity
    folder's cache) with this cache's file name."""
    from .basis import _cache_paths as field_paths

    reads, write = field_paths(model, key)
    return [p.with_name(CACHE_NAME) for p in reads], (write.with_name(CACHE_NAME) if write is not None else None)


def load_levels(model, rebuild: bool = False) -> tuple[dict[str, RenderMesh], str]:
    """The model's levels and where they came from: ``cache``, ``built``, ``built+saved``, or ``none: why``
    (no simplifier and no cache: the model renders at full resolution)."""
    cached = model._cache.get("lod")
    if cached is not None and not rebuild:
        return cached
    key = lod_key(model)
    reads, write = _cache_paths(model, key)
    result = None
    if not rebuild:
        for path in reads:
            try:
                with np.load(path, allow_pickle=False) as z:
                    if str(z["key"]) == key:
                        result = (_unpack(z), "cache")
                        break
            except (OSError, ValueError, KeyError):
                continue
    if result is None:
        if not simplifier_available():
            result = ({}, "none: no level cache for this model and meshoptimizer is not installed "
                          "(pip install 'facerender[lod]'); rendering at full resolution")
        else:
            levels = build_levels(model)
            how = "built"
            if write is not None:
                try:
                    from .basis import save_packed  # the field cache's atomic writer

                    save_packed(_pack(levels, key), write)
                    how = "built+saved"
                except OSError:
                    pass
            result = (levels, how)
    model._cache["lod"] = result
    return result


def render_mesh(model, detail: str, width: int, height: int) -> RenderMesh | None:
    """The level to draw for ``detail`` at this size, or None for the full mesh (also when the model has
    no levels: see ``load_levels``)."""
    name = choose(detail, width, height)
    if name == "full":
        return None
    levels, _ = load_levels(model)
    return levels.get(name)
