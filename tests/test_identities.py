"""Identities: the parameter table, identity files and their errors, the model registry, ``model build
--identity``/``model list``/``--model``, and on every shipped identity the checks that hold for the
default face (all feature points, exact feature-point motion, no folds for the library at 1x nor for
single FAPs over their tested ranges, the anthropometric ranges, files equal to a fresh build, a current
field cache).

Every shipped model is loaded once per session (``registry.resolve_model`` caches them); the one fresh
identity build of the CLI tests is module-scoped.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from facerender import faps
from facerender.face import basis
from facerender.face.build import recipe
from facerender.face.compare import compare_files
from facerender.face.deform import deform
from facerender.face.fields import falloff_table
from facerender.face.identity import (IdentityError, identity_from_dict, identity_recipe, parameters,
                                      read_identity)
from facerender.face.model import MODELS_DIR, FaceModel, FaceModelError
from facerender.face.registry import IDENTITY_NAME, list_models, model_dir, resolve_model, shipped_dirs

SHIPPED = sorted(shipped_dirs())


def run(*argv: str) -> tuple[int, str]:
    """``facerender ARGV`` in this process (its renderers and loaded models are reused): exit code, output."""
    import contextlib
    import io

    from facerender.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
        code = main(list(argv))
    return code, buf.getvalue()
SLIDING = {int(r["fap"]) for r in falloff_table() if r["motion"] == "slide"}
ROTATED = {"open_jaw", "close_t_l_eyelid", "close_t_r_eyelid", "close_b_l_eyelid", "close_b_r_eyelid"}


def test_four_to_six_identities_are_shipped_and_span_every_parameter():
    assert 4 <= len(SHIPPED) <= 6, SHIPPED
    used = {k for n in SHIPPED for k, v in read_identity(MODELS_DIR / n / IDENTITY_NAME).values.items() if v}
    assert used == set(parameters()), f"parameters no shipped identity uses: {set(parameters()) - used}"


# ------------------------------------------------------------------------------------------ parameters
@pytest.mark.parametrize("name", list(parameters()))
def test_every_parameter_changes_the_recipe_at_both_ends_and_nothing_at_zero(name):
    p = parameters()[name]
    base = recipe()
    assert identity_recipe(identity_from_dict({"name": "z", "parameters": {name: 0}})) == base
    for end in (p.low, p.high):
        rec = identity_recipe(identity_from_dict({"name": "z", "parameters": {name: end}}))
        assert rec != base, (name, end)
    assert recipe() == base  # the shared recipe is never modified in place


def test_effects_do_what_the_table_says():
    base = recipe()
    rec = identity_recipe(identity_from_dict({"name": "z", "parameters": {"face_width": 5.0}}))
    assert rec["base"]["face"]["axes"][0] == pytest.approx(base["base"]["face"]["axes"][0] * 1.05, rel=1e-12)
    u = parameters()["nose_length"].high
    rec = identity_recipe(identity_from_dict({"name": "z", "parameters": {"nose_length": u}}))
    for (y0, _), (y1, _) in zip(base["nose"]["profile"], rec["nose"]["profile"]):  # stretched about the bridge
        assert y1 == pytest.approx(0.016 + (y0 - 0.016) * (1 + 0.01 * u), rel=1e-12)
    rec = identity_recipe(identity_from_dict({"name": "z", "parameters": {"eye_spacing": 2.0}}))
    assert rec["eye"]["centre"][0] == pytest.approx(base["eye"]["centre"][0] + 0.001, abs=1e-15)
    table = {e["path"]: e["mix"] for e in parameters()["skin_tone"].effects}
    for u, end in ((-1.0, 0), (1.0, 1)):  # the ends are the table's colours exactly
        rec = identity_recipe(identity_from_dict({"name": "z", "parameters": {"skin_tone": u}}))
        assert rec["colours"]["skin"] == table["colours.skin"][end]
    rec = identity_recipe(identity_from_dict({"name": "z", "parameters": {"masculinity": parameters()["masculinity"].high}}))
    assert len(rec["bumps"]["centre"]) == len(base["bumps"]["centre"]) + 2


def test_identity_errors_name_the_file_and_the_key(tmp_path):
    f = tmp_path / "me.json"

    def err(doc) -> str:
        f.write_text(doc if isinstance(doc, str) else json.dumps(doc))
        with pytest.raises(IdentityError) as e:
            read_identity(f)
        return str(e.value)

    msg = err({"name": "me", "parameters": {"nose_widht": 3}})
    assert str(f) in msg and "parameters.nose_widht" in msg and "did you mean 'nose_width'" in msg
    msg = err({"name": "me", "parameters": {"nose_width": 40}})
    p = parameters()["nose_width"]
    assert str(f) in msg and "parameters.nose_width" in msg and f"{p.low:g}..{p.high:g} %" in msg and "alar width" in msg
    msg = err({"name": "me", "parameters": {"skin_tone": "dark"}})
    assert "parameters.skin_tone" in msg and "expected a number" in msg
    msg = err({"name": "Me Too", "parameters": {}})
    assert str(f) in msg and "'name'" in msg
    msg = err({"name": "me", "params": {}})
    assert str(f) in msg and "'params'" in msg
    msg = err('{"name": "me",\n "parameters": {"skin_tone": 0.5,}}')
    assert str(f) in msg and "line 2" in msg
    with pytest.raises(IdentityError, match="not found"):
        read_identity(tmp_path / "missing.json")


def test_a_recipe_path_that_does_not_exist_is_named():
    from facerender.face.identity import Parameter, _effect

    import copy

    p = Parameter("x", "", -1, 1, "", (), ())
    rec = copy.deepcopy(recipe())
    with pytest.raises(IdentityError, match=r"'nose\.wingspan'"):
        _effect(rec, {"path": "nose.wingspan", "scale": 0.1}, 1.0, p)
    _effect(rec, {"path": "nose.wingspan[0]", "scale": 0.1, "optional": True}, 1.0, p)  # skipped: not in this recipe
    assert rec == recipe()


# ------------------------------------------------------------------------------------------ registry
def test_model_list_names_every_shipped_identity_with_its_vertex_count():
    rows = {e.name: e for e in list_models()}
    assert rows["default"].vertices == FaceModel.default().n_vertices
    for n in SHIPPED:
        assert rows[n].vertices == resolve_model(n).n_vertices  # the listed count is the loaded mesh's
        assert rows[n].description == read_identity(MODELS_DIR / n / IDENTITY_NAME).description != ""
    code, out = run("model", "list")
    assert code == 0, out
    for n in ["default", *SHIPPED]:
        assert n in out


def test_unknown_models_are_refused_with_what_exists(tmp_path):
    with pytest.raises(FaceModelError) as e:
        resolve_model("nobody")
    assert "nobody" in str(e.value) and SHIPPED[0] in str(e.value)
    with pytest.raises(FaceModelError, match="not a face model folder"):
        model_dir(tmp_path)
    assert model_dir("default") is None and resolve_model(None) is FaceModel.default()


@pytest.fixture(scope="module")
def built_dir(tmp_path_factory):
    """One identity built through the CLI (the only fresh build of the module's CLI tests)."""
    d = tmp_path_factory.mktemp("ident")
    (d / "wide.json").write_text(json.dumps({"name": "wide", "description": "a wide face",
                                             "parameters": {"face_width": 6.0, "skin_tone": 0.8}}))
    code, out = run("model", "build", "--identity", str(d / "wide.json"), "-o", str(d / "wide"))
    assert code == 0, out
    return d


def test_model_build_identity_writes_the_model_and_refuses_to_overwrite(built_dir):
    d = built_dir / "wide"
    assert {p.name for p in d.iterdir()} >= {"face.ply", "face.json", IDENTITY_NAME, basis.CACHE_NAME}
    before = (d / "face.ply").stat().st_mtime_ns
    code, out = run("model", "build", "--identity", str(built_dir / "wide.json"), "-o", str(d))
    assert code != 0 and "--overwrite" in out and "face.ply" in out
    assert (d / "face.ply").stat().st_mtime_ns == before
    m = resolve_model(d)
    assert not m.disabled
    fields, how = basis.load_fields(m)
    assert how == "cache"  # the cache written by the build is read back (its key matches)
    # wider than the default face across the cheeks, the same feature points
    assert np.ptp(m.vertices[:, 0]) > np.ptp(FaceModel.default().vertices[:, 0]) * 1.03
    assert set(m.fp_positions) == set(FaceModel.default().fp_positions)


def test_render_model_dir_draws_that_face(built_dir, tmp_path):
    from facerender.golden import read_png

    for spec, name in ((str(built_dir / "wide"), "wide.png"), ("default", "default.png")):
        code, out = run("render", "neutral", "--model", spec, "--size", "64", "-o", str(tmp_path / name))
        assert code == 0, out
    a, b = read_png(tmp_path / "wide.png"), read_png(tmp_path / "default.png")
    assert np.abs(a.astype(int) - b.astype(int)).max() > 60  # darker skin, wider face
    code, out = run("render", "neutral", "--model", "nobody", "-o", str(tmp_path / "x.png"))
    assert code != 0 and "unknown model 'nobody'" in out and not (tmp_path / "x.png").exists()


def test_the_python_api_and_the_renderer_take_a_model():
    import facerender
    from facerender.render import get_renderer

    from facerender.language import evaluate

    s = evaluate("joy")
    img = facerender.render(s, size=48, model=SHIPPED[0])
    assert img.shape == (48, 48, 3)
    assert get_renderer(model=SHIPPED[0]).model is resolve_model(SHIPPED[0])
    assert get_renderer(model=SHIPPED[0]) is get_renderer(model=resolve_model(SHIPPED[0]))
    assert get_renderer().model is FaceModel.default()


def test_batch_takes_a_model_column_and_a_default(tmp_path):
    from facerender.batch.manifest import read_manifest

    m = tmp_path / "m.csv"
    m.write_text(f"name,sentence,model\na,joy,{SHIPPED[0]}\nb,joy,\nc,joy,nobody\n")
    rows, errors = read_manifest(m, model=SHIPPED[1])
    assert [r.model for r in rows] == [SHIPPED[0], SHIPPED[1]]
    assert rows[0].inputs()["model"] == SHIPPED[0]
    assert len(errors) == 1 and f"{m}:4" in str(errors[0]) and "model column" in str(errors[0])
    rows, _ = read_manifest(m)
    assert "model" not in rows[1].inputs()  # the default face: records written before models existed still match


# ------------------------------------------------------------------------------------------ every identity
@pytest.fixture(scope="module", params=SHIPPED)
def ident(request):
    return request.param, resolve_model(request.param)


def test_the_identity_carries_every_feature_point_and_no_fap_is_disabled(ident):
    name, m = ident
    assert set(m.fp_positions) == set(FaceModel.default().fp_positions), name
    assert m.disabled == {}, (name, m.disabled)


def test_the_shipped_files_are_a_fresh_build_of_identity_json(ident):
    from facerender.face.identity import build_identity

    name, _ = ident
    d = MODELS_DIR / name
    diff = compare_files(d, build_identity(read_identity(d / IDENTITY_NAME)))
    assert diff.same, (f"run: facerender model build --identity models/{name}/identity.json -o models/{name} "
                       f"--overwrite\n" + diff.summary())


def test_every_anthropometric_measure_is_within_its_range(ident):
    """The default face's measures and ranges (data/face/anthropometry.csv), on every identity: none out
    of range that is in range on the default face (a measure the default face itself misses, a strict
    xfail in test_anthropometry.py, is the recipe's to fix, not the identity's)."""
    from facerender.face import anthropometry

    name, m = ident
    default_out = {f.measure for f in anthropometry.check(FaceModel.default())}
    bad = [f for f in anthropometry.check(m) if f.measure not in default_out]
    assert not bad, f"{name}: " + "; ".join(map(str, bad))
    assert len(anthropometry.ranges()) - len(default_out) >= 20  # the control: most measures are checked


def test_the_shipped_field_cache_is_current(ident):
    name, m = ident
    with np.load(MODELS_DIR / name / basis.CACHE_NAME, allow_pickle=False) as z:
        assert str(z["key"]) == basis.model_key(m), f"stale: rebuild models/{name} (see test above)"


def _state(**values) -> np.ndarray:
    v = np.zeros(faps.N_FAPS)
    for k, x in values.items():
        v[faps.index(k)] = x
    return v


def test_translations_move_their_feature_points_by_value_times_fapu(ident):
    """The same contract as tests/test_deform.py on the default face, in the identity's own FAPU."""
    name, m = ident
    for fap in (f for f in faps.low_level() if f.kind == "translation"):
        value = 211
        got_all = deform(m, _state(**{fap.name: value}))
        i = m.feature_points[fap.feature_point]
        got = got_all[i] - m.vertices[i]
        want = value * m.fapu[fap.unit] * np.asarray(fap.vector)
        where = f"{name}: {fap.name}"
        if fap.name in ROTATED:
            axis = int(np.argmax(np.abs(fap.vector)))
            assert got[axis] == pytest.approx(want[axis], rel=1e-6), where
        elif fap.number in SLIDING:
            vec = np.asarray(fap.vector)
            assert got @ vec == pytest.approx(value * m.fapu[fap.unit], rel=1e-6), where
        else:
            np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * np.linalg.norm(want), err_msg=where)


def _flipped(m, verts) -> np.ndarray:
    f = m.faces

    def normals(v):
        return np.cross(v[..., f[:, 1], :] - v[..., f[:, 0], :], v[..., f[:, 2], :] - v[..., f[:, 0], :])

    n0 = normals(m.vertices)
    ok = np.linalg.norm(n0, axis=1) > 1e-12
    return ((np.einsum("...ij,ij->...i", normals(verts), n0) <= 0) & ok).sum(axis=-1)


def test_a_jaw_opened_thrust_or_shifted_to_the_human_domain_s_end_folds_nothing(ident):
    """open_jaw past the wide jaw field's knee to 2560 MNS, thrust_jaw to 500 MNS and shift_jaw to +-250 MW
    (the human domain's ends): no folded triangle and no lip interpenetration on the identity either (the
    drop folded from 1760-2000 MNS at the lip corners and under the chin before the wide field's even lip
    taper, corner ramp and ease into the neck; the thrust from 400 at the mouth bag's seam behind the
    corners; the shift from about 100 MW in the lower lip beside the corners before its own field,
    ``weights.jaw_shift_weight``)."""
    name, m = ident
    states = [_state(open_jaw=v) for v in np.linspace(900, 2560, 7)] + [_state(thrust_jaw=v) for v in (250, 375, 500)]
    states += [_state(shift_jaw=v) for v in (-250, -175, -100, 100, 175, 250)]
    out = deform(m, np.array(states))
    assert _flipped(m, out).tolist() == [0] * len(states), name
    up, lo = m.contours["lip_upper"], m.contours["lip_lower"]
    assert (out[:, up, 1] >= out[:, lo, 1]).all(), name


# Measured on branch judges (the library tuned across the six models, fold-free at 1x on each): nothing folds
# here. Before, bruno and mei folded 2 triangles at the upper lid in fear (its lids -407 IRISD; now -338).
# Strict xfails, so a fix shows up as XPASS; refresh the list with: python docs/identity_xfails.py (after a
# change of the face, the fields or the library).
FOLDS_KNOWN: dict[str, set[str]] = {}
_FOLDS: dict = {}


def _folds_of(m, names, factor: float = 1.0) -> tuple[dict, bool]:
    """{library state: folded triangles} for ``names`` amplified by ``factor`` (one deform call); lips
    ever crossed?"""
    from facerender.library import default_library

    lib = default_library()
    states = factor * np.array([np.asarray(lib.state(n).values, dtype=np.float64) for n in names])
    out = deform(m, states)
    up, lo = m.contours["lip_upper"], m.contours["lip_lower"]
    folds = {k: int(v) for k, v in zip(names, _flipped(m, out)) if v}
    return folds, bool((out[:, up, 1] < out[:, lo, 1] - 1e-12).any())


def _library_folds(name, m) -> tuple[dict, bool]:
    """{state: folded triangles} for the basic expressions, blink and visemes at 1x; lips ever crossed?"""
    if name not in _FOLDS:
        from facerender.library import default_library

        _FOLDS[name] = _folds_of(m, [e.name for e in default_library().expressions()
                                     if e.kind in ("basic", "other", "viseme")])
    return _FOLDS[name]


def test_the_library_expressions_at_1x_never_cross_the_lips_nor_fold_where_not_known(ident):
    name, m = ident
    folds, crossed = _library_folds(name, m)
    assert not crossed, f"{name}: the lips pass through each other"
    assert set(folds) <= FOLDS_KNOWN.get(name, set()), f"{name}: new folds {folds}"


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(
    n in FOLDS_KNOWN, reason=f"folds a few triangles in {sorted(FOLDS_KNOWN.get(n, ()))} (measured)", strict=True))
    for n in SHIPPED])
def test_the_library_expressions_at_1x_fold_no_skin(name):
    """The basic expressions, the blink and the visemes at 1x, as on the default face (the FACS Action
    Units fold skin on the default face too: docs/face.md, known weak spots)."""
    folds, _ = _library_folds(name, resolve_model(name))
    assert not folds, f"{name}: folded triangles {folds}"



# The basic expressions amplified 2x (as tests/test_deform.py on the default face, where none folds), measured
# after the squeeze's knee took the glabella towards its even fade (knees.csv glabella_even) and the inner
# brows' knee let go of the lower lid's rim: anger folded 6 triangles on ada and noor (was 14 and 18), under
# the brow heads and on the side of the nasal root just above the inner canthus; since browknees (the inner
# brows' knee ramp all but even, its foot sinking 14 mm over 4-20 mm in front of the canthus) 2 on each, at the
# lower edge of the brow heads' band (x 13-14 mm, 10 mm above the canthi); since au4 (the squeeze's knee fields
# kept 70 % level, its pull 1.75 ending at 155 ES) anger folds none on any model; fear's upper lids opened 2 x
# 338 under raised brows on ada folds 2 (docs/face.md; disgust's cheek lift 2 x 132 on bruno folded too until
# identfolds's cheek knee at 140; sadness's lip corners on chidi 1 and joy's on noor 2 until lips3's corner knees).
# Strict xfails; python docs/identity_xfails.py prints the measured list.
FOLDS_KNOWN_2X: dict[str, set[str]] = {"ada": {"fear"}}
BASIC = ("joy", "sadness", "anger", "fear", "disgust", "surprise")
_FOLDS_2X: dict = {}


def _basic_folds_2x(name, m) -> tuple[dict, bool]:
    """{basic expression: folded triangles} at 2x; lips ever crossed?"""
    if name not in _FOLDS_2X:
        _FOLDS_2X[name] = _folds_of(m, BASIC, 2.0)
    return _FOLDS_2X[name]


def test_the_basic_expressions_at_2x_never_cross_the_lips_nor_fold_where_not_known(ident):
    name, m = ident
    folds, crossed = _basic_folds_2x(name, m)
    assert not crossed, f"{name}: the lips pass through each other at 2x"
    assert set(folds) <= FOLDS_KNOWN_2X.get(name, set()), f"{name}: new folds at 2x {folds}"


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(
    n in FOLDS_KNOWN_2X, reason=f"folds a few triangles at 2x in {sorted(FOLDS_KNOWN_2X.get(n, ()))} (measured)",
    strict=True)) for n in SHIPPED])
def test_the_basic_expressions_at_2x_fold_no_skin(name):
    """The six basic expressions amplified 2x, as on the default face."""
    folds, _ = _basic_folds_2x(name, resolve_model(name))
    assert not folds, f"{name}: folded triangles at 2x {folds}"


# Measured on branch identfolds (the neck's flat-starting blend, the lip push interpolated along the lip, the
# cheek lift's knee), rebased on folds2x, on brows3 (the outer brow's knee ramp sinking lateral to the outer
# canthus) and on browknees (the inner and middle brows' knee ramps all but even, the inner one's foot sinking
# 14 mm over 4-20 mm in front of the canthus): every single FAP is clean over its tested range on every
# identity but the inner brow raised to +453 (1 on chidi and noor). Before browknees also the inner and middle
# brows lowered (ada 4 states, chidi 2, noor 4: 1-16 triangles at -219/-234 ENS); before brows3 the outer brow at
# -188 (ada 44, bruno 26, chidi 26, mei 35). Before: also the squeeze at +180 (1, until folds2x), head_pitch at +96000 (2 at the neck's rim,
# mei 190 in the throat), raise_b_lip_lm/_rm/_o at +800 (2-4 beside the nose wing) and lift_l/r_cheek at +281
# (4-6). Strict xfails, so a fix shows up as XPASS; refresh with: python docs/identity_xfails.py (after a
# change of the face, the fields or tested_ranges.csv).
RANGE_FOLDS_KNOWN: dict[str, set[str]] = {
    'chidi': {'raise_l_i_eyebrow', 'raise_r_i_eyebrow'},
    'noor': {'raise_l_i_eyebrow', 'raise_r_i_eyebrow'},
}
_RANGE_FOLDS: dict = {}


def _range_folds(name, m) -> tuple[dict, bool]:
    """{"fap value": folded triangles} for every low-level FAP alone at the low end, the high end and the
    middle of its tested range (``tested_ranges.csv``, found on the default face; 198 states in one
    deform call, each checked on the triangles it moves); lips ever crossed?"""
    if name not in _RANGE_FOLDS:
        import csv
        from importlib import resources

        with resources.files("facerender.data").joinpath("face/tested_ranges.csv").open(newline="") as fh:
            rng = {int(r["fap"]): (int(r["min"]), int(r["max"])) for r in csv.DictReader(fh)}
        labels, rows = [], []
        for f in faps.low_level():
            lo, hi = rng[f.number]
            for v in (lo, hi, (lo + hi) // 2):
                labels.append(f"{f.name} {v:+d}")
                rows.append(_state(**{f.name: v}))
        out = deform(m, np.array(rows))
        f = m.faces
        n0 = np.cross(m.vertices[f[:, 1]] - m.vertices[f[:, 0]], m.vertices[f[:, 2]] - m.vertices[f[:, 0]])
        ok = np.linalg.norm(n0, axis=1) > 1e-12
        folds = {}
        for label, o in zip(labels, out):
            moved = np.nonzero(np.any(o != m.vertices, axis=1)[f].any(axis=1) & ok)[0]
            t = f[moved]
            n = np.cross(o[t[:, 1]] - o[t[:, 0]], o[t[:, 2]] - o[t[:, 0]])
            k = int((np.einsum("ij,ij->i", n, n0[moved]) <= 0).sum())
            if k:
                folds[label] = k
        up, lo = m.contours["lip_upper"], m.contours["lip_lower"]
        _RANGE_FOLDS[name] = folds, bool((out[:, up, 1] < out[:, lo, 1] - 1e-12).any())
    return _RANGE_FOLDS[name]


def _folding_faps(folds: dict) -> set[str]:
    return {k.rsplit(" ", 1)[0] for k in folds}


def test_single_faps_over_their_tested_ranges_never_cross_the_lips_nor_fold_where_not_known(ident):
    name, m = ident
    folds, crossed = _range_folds(name, m)
    assert not crossed, f"{name}: the lips pass through each other"
    new = _folding_faps(folds) - RANGE_FOLDS_KNOWN.get(name, set())
    assert not new, f"{name}: new folds {({k: v for k, v in folds.items() if k.rsplit(' ', 1)[0] in new})}"


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(
    n in RANGE_FOLDS_KNOWN, reason=f"{sorted(RANGE_FOLDS_KNOWN.get(n, ()))} fold in their tested ranges (measured)",
    strict=True)) for n in SHIPPED])
def test_every_single_fap_over_its_tested_range_folds_no_skin(name):
    """Each FAP alone at both ends and the middle of its tested range (tested_ranges.csv: the default face
    is clean there, tests/test_deform.py), on the identity too: the ranges are the face's, not one mesh's."""
    folds, _ = _range_folds(name, resolve_model(name))
    assert not folds, f"{name}: folded triangles {folds}"


# ------------------------------------------------------------------------------------------ field caches
def test_identity_field_caches_go_beside_them_in_a_checkout_and_to_the_user_cache_when_installed(
        monkeypatch, tmp_path):
    from types import SimpleNamespace

    from facerender.face import model as model_mod

    name = SHIPPED[0]
    # a checkout: read and write models/<name>/face_fields.npz
    reads, write = basis._cache_paths(resolve_model(name), "k" * 64)
    assert reads[0] == MODELS_DIR / name / basis.CACHE_NAME and write == reads[0]
    # installed: read the shipped file first, rebuild into the user cache, never into the package
    installed = tmp_path / "site" / "_models"
    (installed / name).mkdir(parents=True)
    monkeypatch.setattr(model_mod, "MODELS_DIR", installed)
    monkeypatch.setattr(model_mod, "default_build_dir", lambda: tmp_path / "user" / "models")
    fake = SimpleNamespace(source=str(installed / name / "face.ply"))
    reads, write = basis._cache_paths(fake, "k" * 64)
    assert reads == [installed / name / basis.CACHE_NAME, tmp_path / "user" / "fields" / name / basis.CACHE_NAME]
    assert write == reads[1]
    # an identity folder the user built elsewhere: read as it is, rebuilt fields keyed in the user cache
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / IDENTITY_NAME).write_text("{}")
    reads, write = basis._cache_paths(SimpleNamespace(source=str(mine / "face.ply")), "ab" * 32)
    assert reads == [mine / basis.CACHE_NAME, tmp_path / "user" / "fields" / ("ab" * 16) / basis.CACHE_NAME]
    assert write == reads[1]
    # ... and its levels of detail go beside the fields (the key places them; without it they were never cached)
    from facerender.face import lod

    lreads, lwrite = lod._cache_paths(SimpleNamespace(source=str(mine / "face.ply")), "ab" * 32)
    assert lreads == [p.with_name(lod.CACHE_NAME) for p in reads] and lwrite == write.with_name(lod.CACHE_NAME)
    # a user's own mesh (no identity.json) keeps its fields in memory, as before
    other = tmp_path / "other"
    other.mkdir()
    assert basis._cache_paths(SimpleNamespace(source=str(other / "face.ply")), "ab" * 32) == ([], None)


def test_sheet_animate_figures_and_batch_take_model(tmp_path):
    """--model on every command that draws the face: the output is that face's, not the default's."""
    from facerender.golden import read_png

    name = SHIPPED[0]
    for model, tag in ((name, "id"), ("default", "def")):
        assert run("sheet", "neutral", "joy", "--size", "48", "--model", model, "-o", str(tmp_path / f"s_{tag}.png"))[0] == 0
        assert run("figures", "paper", "--only", "fig2", "--panel-size", "48", "--model", model,
                   "-o", str(tmp_path / f"f_{tag}"))[0] == 0
    for stem in ("s_{}.png", "f_{}/fig2.png"):
        a, b = read_png(tmp_path / stem.format("id")), read_png(tmp_path / stem.format("def"))
        assert a.shape == b.shape and (a != b).any(), stem
    for model, gif in ((name, "a.gif"), ("default", "a_def.gif")):
        code, out = run("animate", "joy", "--model", model, "--size", "32", "--fps", "10", "--onset", "0.1",
                        "--hold", "0", "--offset", "0.1", "-o", str(tmp_path / gif))
        assert code == 0 and (tmp_path / gif).is_file(), out
    import imageio.v3 as iio

    assert (iio.imread(tmp_path / "a.gif") != iio.imread(tmp_path / "a_def.gif")).any()  # that face's frames
    code, out = run("animate", "joy", "--model", "nobody", "-o", str(tmp_path / "b.gif"))
    assert code != 0 and "unknown model" in out and not (tmp_path / "b.gif").exists()
    (tmp_path / "m.csv").write_text("name,sentence,size\nj,joy,32\n")
    code, out = run("batch", "run", str(tmp_path / "m.csv"), "-o", str(tmp_path / "out"), "--workers", "1",
                    "--model", name, "--no-progress")
    assert code == 0, out
    rec = json.loads((tmp_path / "out" / "batch.jsonl").read_text().splitlines()[-1])
    assert rec["inputs"]["model"] == name
    code, out = run("batch", "run", str(tmp_path / "m.csv"), "-o", str(tmp_path / "out_def"), "--workers", "1",
                    "--no-progress")
    assert code == 0, out
    rec_def = json.loads((tmp_path / "out_def" / "batch.jsonl").read_text().splitlines()[-1])
    assert rec["pixel_hash"] != rec_def["pixel_hash"]  # the picture is that face's, not only the record
