"""The deformer's per-vertex tables (lids, jaw, lips, neck) come from a cache beside the fields that is
current, equals a fresh computation, and is recomputed when stale; a deformer built from it moves the face
exactly as one that computed its tables."""
from __future__ import annotations

import numpy as np
import pytest

from facerender.face import basis, tables
from facerender.face.deform import Deformer
from facerender.face.model import MODELS_DIR, FaceModel
from facerender.face.registry import resolve_model, shipped_dirs

from fap_values import state

# Floats of a fresh computation on another machine may differ from the shipped ones by a few ulps (libm's
# arctan2, BLAS-free but SIMD-dependent sums); the tables are angles in radians, weights in [0, 1] and
# metres, so 1e-12 is a few hundred ulps of the largest and a 1e-9 m (1e-6 mm) change would still show.
FLOAT_ATOL = 1e-12


def _leaves(o, path=""):
    """(path, value) of every leaf of a nested table (lists and tuples alike)."""
    if isinstance(o, dict):
        for k in sorted(o):
            yield from _leaves(o[k], f"{path}/{k}")
    elif isinstance(o, (list, tuple)):
        for i, v in enumerate(o):
            yield from _leaves(v, f"{path}/{i}")
    else:
        yield path, o


def _assert_same_tables(a: dict, b: dict, atol: float) -> None:
    la, lb = dict(_leaves(a)), dict(_leaves(b))
    assert la.keys() == lb.keys()
    for k in la:
        x, y = la[k], lb[k]
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            x, y = np.asarray(x), np.asarray(y)
            assert x.dtype == y.dtype and x.shape == y.shape, k
            if x.dtype.kind == "f":
                np.testing.assert_allclose(x, y, rtol=0, atol=atol, err_msg=k)
            else:
                np.testing.assert_array_equal(x, y, err_msg=k)
        elif isinstance(x, float):
            assert abs(x - y) <= atol, k
        else:
            assert x == y and type(x) is type(y), k


@pytest.mark.parametrize("name", [None, *sorted(shipped_dirs())])
def test_the_shipped_tables_are_current_and_equal_a_fresh_computation(name):
    m = resolve_model(name)
    folder = MODELS_DIR if name is None else MODELS_DIR / name
    path = folder / tables.TABLES_NAME
    assert path.exists(), "run any deform once to write the tables, and commit them"
    with np.load(path, allow_pickle=False) as z:
        assert str(z["key"]) == tables.tables_key(basis.model_key(m)), f"stale: rebuild {path}"
        shipped = tables.unpack(z)
    d = Deformer(m)
    fresh = d._compute_tables()
    assert set(fresh) == set(Deformer.TABLES)
    _assert_same_tables(shipped, fresh, FLOAT_ATOL)


def test_the_tolerance_holds_against_ulps_and_catches_a_real_change():
    """The comparison above passes a few ulps' noise and fails a 1e-9 m move of one jaw weight's vertex."""
    d = Deformer(FaceModel.default())
    fresh = d._compute_tables()
    noisy = {k: (np.nextafter(np.nextafter(v, np.inf), np.inf) if isinstance(v, np.ndarray) and v.dtype.kind == "f"
                 else v) for k, v in fresh.items()}
    _assert_same_tables(noisy, fresh, FLOAT_ATOL)
    changed = dict(fresh, hinge=fresh["hinge"] + np.array([0.0, 1e-9, 0.0]))
    with pytest.raises(AssertionError):
        _assert_same_tables(changed, fresh, FLOAT_ATOL)


def test_pack_and_unpack_keep_dtypes_shapes_numbers_and_structure():
    t = {"a": np.arange(6, dtype=np.int32).reshape(2, 3), "b": [{"x": np.linspace(0, 1, 4), "n": 3, "f": 0.1,
         "ok": True, "none": None}], "c": (np.zeros((0, 3)), np.array([True, False]))}
    z = tables.pack(t, "k")
    assert str(z["key"]) == "k" and len([k for k in z if k.startswith("run")]) == 3  # one run per dtype (int32, float64, bool)
    back = tables.unpack(z)
    _assert_same_tables(back, t, 0.0)
    assert back["b"][0]["f"] == 0.1 and back["b"][0]["n"] == 3 and back["b"][0]["none"] is None


def test_stale_or_missing_tables_are_recomputed_and_written_where_the_fields_go(monkeypatch, tmp_path):
    m = FaceModel.default()
    target = tmp_path / basis.CACHE_NAME
    monkeypatch.setattr(basis, "_cache_paths", lambda model, key="": ([target], target))
    calls = []

    def compute():
        calls.append(1)
        return {"w": np.ones(3)}

    key = basis.model_key(m)
    got, how = tables.load_tables(m, key, compute)
    assert how == "built+saved" and calls == [1] and (tmp_path / tables.TABLES_NAME).is_file()
    got, how = tables.load_tables(m, key, compute)
    assert how == "cache" and calls == [1]
    got, how = tables.load_tables(m, "another model's key", compute)  # stale: the key does not match
    assert how == "built+saved" and calls == [1, 1]
    (tmp_path / tables.TABLES_NAME).write_bytes(b"not an archive")  # unreadable: recomputed, not an error
    got, how = tables.load_tables(m, key, compute)
    assert how == "built+saved" and calls == [1, 1, 1]


def test_a_deformer_from_the_cached_tables_moves_the_face_as_one_that_computed_them(monkeypatch):
    m = FaceModel.default()
    values = np.array([state(open_jaw=700, close_t_l_eyelid=500, close_b_r_eyelid=300, raise_b_midlip=400,
                             head_pitch=20000, lower_t_midlip=-150),
                       state(open_jaw=2400, close_t_r_eyelid=-500, head_yaw=-30000)])
    cached = Deformer(m)
    assert cached.tables_source == "cache"
    monkeypatch.setattr(tables, "load_tables", lambda model, key, compute: (compute(), "built"))
    monkeypatch.setattr("facerender.face.deform.load_tables", tables.load_tables)
    computed = Deformer(m)
    assert computed.tables_source == "built"
    np.testing.assert_allclose(cached(values), computed(values), rtol=0, atol=1e-12)
