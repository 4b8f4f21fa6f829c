"""The translation step's matrix: every translational FAP's field (``fields.py``), cached on disk.

Computing the fields takes seconds (coarse normals, soft masks); the result depends only on the model
and the field recipe, so it is stored next to the shipped face (``models/face_fields.npz``) under a key
that hashes the mesh, its feature points and units, the recipe's data files and the code that computes
them. A missing or stale cache is rebuilt (deterministically, the same arrays) and written to the
checkout's ``models/`` or, for an installed facerender, to its user cache folder (``_cache_paths``); a
user's own model keeps its fields in memory only (loading never writes).
At run time ``translation.py`` lays the fields out as dense float32 blocks, so a batch of frames is a few
matrix products (numpy's BLAS) and no scipy import is needed once the cache exists.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile
from importlib import resources
from pathlib import Path

import numpy as np


CACHE_NAME = "face_fields.npz"
CACHE_FORMAT = "facerender-fields/3"  # 3: sha256 key, stored uncompressed
RECIPE_DATA = ("face/falloff.csv", "face/partitions.csv", "face/knees.csv")
RECIPE_CODE = ("fields.py", "weights.py", "shapes.py", "regions.py", "basis.py", "knees.py")


def hash_arrays(h, *arrays) -> None:
    """Feed each array's dtype, shape and bytes into the hash ``h`` (the mesh part of a cache key)."""
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(memoryview(a).cast("B"))  # the buffer itself: no copy of the mesh


def model_key(model) -> str:
    """Hash of everything the fields depend on: mesh, regions, feature points, units, pivots, recipe, code."""
    h = hashlib.sha256(CACHE_FORMAT.encode())  # with SHA extensions 2.3x blake2b (the mesh is 5 MB)
    hash_arrays(h, model.vertices, model.faces, model.region)
    meta = {"fp": {k: [float(c) for c in v] for k, v in sorted(model.fp_positions.items())},
            "fpv": {k: int(v) for k, v in sorted(model.feature_points.items())},
            "fapu": {k: float(v) for k, v in sorted(model.fapu.items())},
            "pivots": model.pivots, "disabled": sorted(int(k) for k in model.disabled)}
    h.update(json.dumps(meta, sort_keys=True, default=_jsonable).encode())
    data = resources.files("facerender.data")
    for name in RECIPE_DATA:
        h.update(name.encode())
        h.update(data.joinpath(name).read_bytes())
    here = Path(__file__).resolve().parent
    for name in RECIPE_CODE:
        h.update(name.encode())
        h.update((here / name).read_bytes())
    return h.hexdigest()


def _jsonable(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(type(o))


def _cache_paths(model, key: str = "") -> tuple[list[Path], Path | None]:
    """Where a model's fields may be read from, and where a rebuilt cache is written (None: memory only).

    The shipped face reads ``models/face_fields.npz`` beside it, then the user cache; a rebuild is written
    into ``models/`` of a source checkout, else into facerender's user cache folder (never into an
    installed package). A shipped identity (``models/<name>/``) does the same with its own folder and
    ``<user cache>/fields/<name>/``. A face that ``facerender model build`` wrote to the user cache keeps
    its fields beside it; an identity folder it wrote elsewhere is read as it is and rebuilt fields go to
    ``<user cache>/fields/<key>/``. Any other model (a user's own mesh) keeps them in memory: loading
    never writes."""
    from .model import MESH_NAME, MODELS_DIR, default_build_dir

    cache_dir = default_build_dir()
    user = cache_dir / CACHE_NAME
    checkout = (MODELS_DIR / "__init__.py").is_file() and (MODELS_DIR.parent / "pyproject.toml").is_file()
    src = Path(str(model.source))
    if model.source == "built" or (src.name == MESH_NAME and src.resolve().parent == MODELS_DIR.resolve()):
        return [MODELS_DIR / CACHE_NAME, user], (MODELS_DIR / CACHE_NAME if checkout else user)
    if src.name != MESH_NAME:
        return [], None
    here = src.resolve().parent
    own = here / CACHE_NAME
    if here.parent == MODELS_DIR.resolve():  # a shipped identity
        elsewhere = cache_dir.parent / "fields" / here.name / CACHE_NAME
        return [own, elsewhere], (own if checkout else elsewhere)
    if here == cache_dir.resolve() or here.parent == cache_dir.resolve():
        return [own], own
    if (here / "identity.json").is_file() and key:
        elsewhere = cache_dir.parent / "fields" / key[:32] / CACHE_NAME
        return [own, elsewhere], elsewhere
    return [], None


def _pack(fields: dict[int, tuple[np.ndarray, np.ndarray, bool]], key: str) -> dict[str, np.ndarray]:
    nums = sorted(fields)
    ids = [fields[k][0].astype(np.int32) for k in nums]
    vec = [fields[k][1].astype(np.float32) for k in nums]  # float32 on disk and in memory alike
    offsets = np.cumsum([0] + [len(i) for i in ids]).astype(np.int64)
    return {"key": np.array(key), "faps": np.array(nums, dtype=np.int32), "offsets": offsets,
            "ids": np.concatenate(ids) if ids else np.zeros(0, np.int32),
            "vec": np.concatenate(vec) if vec else np.zeros((0, 3), np.float32),
            "slide": np.array([fields[k][2] for k in nums], dtype=bool)}


def _unpack(arrays):
    nums, off, ids, vec, slide = arrays["faps"], arrays["offsets"], arrays["ids"], arrays["vec"], arrays["slide"]
    ids, vec = np.asarray(ids), np.asarray(vec)  # int32 / float32 as stored: no conversion at start-up
    return {int(k): (ids[off[i]:off[i + 1]], vec[off[i]:off[i + 1]], bool(slide[i])) for i, k in enumerate(nums)}


def build_fields(model) -> dict[str, np.ndarray]:
    """The packed fields of ``model``, freshly computed (seconds)."""
    from .fields import translation_fields

    return _pack(translation_fields(model), model_key(model))


def load_fields(model, rebuild: bool = False, key: str | None = None):
    """The model's fields ({FAP number: (ids, vectors, slides?)}) and where they came from (``cache``,
    ``built`` or ``built+saved``); ``key``: the model's ``model_key`` when the caller has it already."""
    key = key or model_key(model)
    reads, write = _cache_paths(model, key)
    if not rebuild:
        found = read_cached(reads, key, _unpack)
        if found is not None:
            return found, "cache"
    packed = build_fields(model)  # float32 like the cache, so a fresh build deforms exactly as a cached one
    return _unpack(packed), ("built+saved" if try_save(packed, write) else "built")


def read_cached(paths, key: str, unpack):
    """``unpack`` of the first archive in ``paths`` that carries ``key``, else None (a missing, unreadable or
    old file is skipped)."""
    for path in paths:
        try:
            with np.load(path, allow_pickle=False) as z:
                if str(z["key"]) == key:
                    return unpack(z)
        except (OSError, ValueError, KeyError):
            continue
    return None


def try_save(packed: dict[str, np.ndarray], path: Path | None) -> bool:
    """``save_packed`` to ``path``; False where there is none or it cannot be written (kept in memory)."""
    if path is None:
        return False
    try:
        save_packed(packed, path)
    except OSError:
        return False
    return True


def save_packed(packed: dict[str, np.ndarray], path: Path) -> None:
    """Write the cache atomically (a concurrent reader sees the old file or the new one, never half).

    Uncompressed: inflating the 4 MB took 16 ms of every cold set-up; git, wheels and sdists compress
    the file anyway."""
    buf = io.BytesIO()
    np.savez(buf, **packed)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".fields-", dir=str(path.parent))
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(buf.getvalue())
        os.chmod(tmp, 0o644)  # mkstemp makes it private; the cache is an ordinary shipped file
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
