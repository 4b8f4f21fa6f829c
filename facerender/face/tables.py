"""The deformer's per-vertex tables (lids, jaw, lips), cached beside the fields.

Computing them takes whole-mesh passes (the jaw's two fields in ``weights.py``, the lids' angles and the
lips' contact neighbours in ``deform.py``): about 50 ms of a cold set-up whose target is 0.1 s. They
depend on the model (the fields' key, ``basis.model_key``) and on the code that computes them, so they are
stored in ``face_tables.npz`` in the same places as the fields' cache (``basis._cache_paths``) under a key
that hashes both. A stale or missing file is recomputed (tens of milliseconds) and rewritten where the
fields would be. Stored as arrays plus a JSON tree of the structure (no pickles).
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Callable

import numpy as np

TABLES_NAME = "face_tables.npz"
TABLES_FORMAT = "facerender-tables/1"
TABLES_CODE = ("deform.py",)  # beside the fields' recipe code, which the fields' key already hashes


def tables_key(fields_key: str) -> str:
    """Hash of the fields' key and the code that computes the tables."""
    h = hashlib.sha256(TABLES_FORMAT.encode())
    h.update(fields_key.encode())
    here = Path(__file__).resolve().parent
    for name in TABLES_CODE:
        h.update(name.encode())
        h.update((here / name).read_bytes())
    return h.hexdigest()


def pack(tables: dict, key: str) -> dict[str, np.ndarray]:
    """``tables`` (nested dicts, lists and tuples of arrays and plain numbers) as a few named arrays: the
    arrays of each dtype end to end (one archive member each: reading 50 small members took 10 ms)."""
    runs: dict[str, list[np.ndarray]] = {}
    sizes: dict[str, int] = {}

    def enc(o):
        if isinstance(o, np.ndarray):
            dt = o.dtype.str
            runs.setdefault(dt, []).append(np.ascontiguousarray(o).ravel())
            start = sizes.get(dt, 0)
            sizes[dt] = start + o.size
            return {"@": [dt, start, list(o.shape)]}
        if isinstance(o, dict):
            return {"d": {str(k): enc(v) for k, v in o.items()}}
        if isinstance(o, (list, tuple)):
            return {"l": [enc(v) for v in o]}
        if isinstance(o, np.generic):
            o = o.item()
        if o is None or isinstance(o, (bool, int, float, str)):
            return {"v": o}
        raise TypeError(f"cannot store a {type(o).__name__} in the tables' cache")

    tree = enc(tables)
    dtypes = sorted(runs)
    return {"key": np.array(key), "tree": np.array(json.dumps({"dtypes": dtypes, "tree": tree})),
            **{f"run{i}": np.concatenate(runs[dt]) for i, dt in enumerate(dtypes)}}


def unpack(z) -> dict:
    """The tables ``pack`` stored (lists where tuples were; arrays are views of the runs)."""
    meta = json.loads(str(z["tree"]))
    runs = {dt: np.asarray(z[f"run{i}"]) for i, dt in enumerate(meta["dtypes"])}

    def dec(node):
        if "@" in node:
            dt, start, shape = node["@"]
            return runs[dt][start:start + int(np.prod(shape, dtype=np.int64))].reshape(shape)
        if "d" in node:
            return {k: dec(v) for k, v in node["d"].items()}
        if "l" in node:
            return [dec(v) for v in node["l"]]
        return node["v"]

    return dec(meta["tree"])


def load_tables(model, fields_key: str, compute: Callable[[], dict]) -> tuple[dict, str]:
    """The model's tables and where they came from (``cache``, ``built`` or ``built+saved``)."""
    from .basis import _cache_paths, read_cached, try_save

    key = tables_key(fields_key)
    reads, write = _cache_paths(model, fields_key)
    found = read_cached([p.with_name(TABLES_NAME) for p in reads], key, unpack)
    if found is not None:
        return found, "cache"
    tables = compute()
    saved = write is not None and try_save(pack(tables, key), write.with_name(TABLES_NAME))
    return tables, ("built+saved" if saved else "built")
