"""Levels of detail (face/lod.py): subsets of the model's own vertices, the sensitive regions kept whole,
cached beside the model, chosen by --detail; the full mesh stays the default picture."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import facerender as fr
from facerender import golden
from facerender.face import lod
from facerender.face.deform import deform
from facerender.face.model import MODELS_DIR, FaceModel
from facerender.render import RenderError, Renderer, get_renderer

HAVE_SIMPLIFIER = lod.simplifier_available()
needs_simplifier = pytest.mark.skipif(not HAVE_SIMPLIFIER, reason="meshoptimizer (the lod extra) is not installed")


@pytest.fixture(scope="module")
def model():
    return FaceModel.default()


@pytest.fixture(scope="module")
def levels(model):
    found, how = lod.load_levels(model)
    assert found, how
    return found


def test_levels_keep_original_vertices_and_the_sensitive_regions_whole(model, levels):
    faces = np.asarray(model.faces)
    locked = lod.locked_vertices(model)
    keep_ids = [model.region_names.index(n) for n in lod.recipe()["keep_regions"]]
    whole = np.isin(model.region[faces], keep_ids).all(axis=1)  # triangles inside the kept regions
    as_set = lambda tri: {tuple(sorted(t)) for t in tri.tolist()}  # noqa: E731
    previous = None
    for name in lod.level_names():  # lightest first
        lv = levels[name]
        assert np.all(np.diff(lv.keep) > 0) and lv.keep.min() >= 0 and lv.keep.max() < len(model.vertices)
        assert lv.faces.min() >= 0 and lv.faces.max() < len(lv.keep)
        assert np.all(np.isin(np.nonzero(locked)[0], lv.keep))  # feature points, contours, kept regions
        tri = lv.keep[lv.faces]  # back in the model's vertex numbers
        assert as_set(faces[whole]) <= as_set(tri)  # eyes, lids, lips, mouth, brows: every triangle
        assert lv.n_triangles < 0.6 * len(faces)
        if previous is not None:
            assert lv.n_triangles > previous  # the levels get heavier as max_size grows
        previous = lv.n_triangles


def test_detail_names_and_auto_choice():
    levels = lod.recipe()["levels"]
    low, medium = lod.level_names()
    assert lod.choose("auto", 64, 64) == low
    assert lod.choose("auto", levels[low]["max_size"] + 1, 32) == medium
    assert lod.choose("auto", 2048, 2048) == "full"
    assert lod.choose("FULL", 64, 64) == "full" and lod.choose(medium, 2048, 2048) == medium
    with pytest.raises(RenderError, match="unknown detail 'fine'.*full, auto"):
        fr.render.render(fr.evaluate("joy"), size=32, detail="fine")


def test_full_detail_is_the_default_picture():
    r = get_renderer()
    s = fr.evaluate("joy")
    a = r.render(s, size=96)
    b = r.render(s, size=96, detail="full")
    assert np.array_equal(a, b) and r.level(96) == "full"


def test_a_level_draws_the_exact_deformation_at_its_vertices(model, levels):
    r = get_renderer()
    s = fr.evaluate("surprise")
    name = lod.level_names()[0]
    image = r.render(s, size=64, detail=name)
    assert r._active.name == name
    expected = deform(model, s.values)[levels[name].keep].astype(np.float32)
    np.testing.assert_array_equal(r._active.interleaved[:, :3], expected)
    assert image.shape == (64, 64, 3)


def test_one_deform_serves_every_render_mesh(model, levels):
    """A state drawn on the full mesh and then on a level (the studio's full picture after a draft) deforms
    once; a new state deforms again; each mesh still draws that state's exact vertices."""
    r = Renderer()
    calls = []
    real = r._deform
    r._deform = lambda m, v: calls.append(1) or real(m, v)
    name = lod.level_names()[0]
    try:
        s = fr.evaluate("surprise")
        r.render(s, size=64)
        r.render(s, size=64, detail=name)
        assert len(calls) == 1
        np.testing.assert_array_equal(r._active.interleaved[:, :3],
                                      deform(model, s.values)[levels[name].keep].astype(np.float32))
        r.render(fr.evaluate("joy"), size=64, detail=name)
        assert len(calls) == 2
    finally:
        r.close()


@pytest.mark.parametrize("sentence", ["neutral", "joy", "anger", "surprise", "{open_jaw: 800}",
                                      "{close_t_l_eyelid: 1024, close_t_r_eyelid: 1024}"])
def test_levels_look_like_the_full_mesh(sentence):
    """Near-identical, not identical: the mean SSIM over the face stays above 0.985 (the measured minimum
    over the basic expressions and single-FAP extremes is in docs/face.md; with crease shading the low
    level's coarser forehead draws the raised brows' lines softer: 0.9896 for surprise and fear at 128 px)
    and few pixels move much; a real change of expression (the neutral face against it) fails the same
    measure."""
    r = get_renderer()
    s = fr.evaluate(sentence)
    full = r.render(s, size=128, detail="full")
    for name in lod.level_names():
        c = golden.compare(r.render(s, size=128, detail=name), full, tier=2)
        assert c.ssim_mean > 0.985, (name, c.summary())
    other = golden.compare(r.render(fr.evaluate("neutral" if sentence != "neutral" else "joy"), size=128), full,
                           tier=2)
    assert other.ssim_mean < 0.985 or sentence.startswith("{close")  # the control: a different face is caught


def test_pipeline_frames_equal_plain_renders_at_a_level():
    from facerender.batch import pipeline

    r = get_renderer()
    states = np.zeros((3, 66), dtype=np.int64)
    states[:, fr.faps.index("open_jaw")] = [0, 300, 600]
    name = lod.level_names()[0]
    piped = list(pipeline.frames(r, states, size=48, detail=name))
    plain = [r.render(s, size=48, detail=name) for s in states]
    assert all(np.array_equal(a, b) for a, b in zip(piped, plain))


def test_shipped_lod_cache_is_current(model):
    """models/face_lod.npz carries the key of the current model and recipe (a stale one is rebuilt on
    first use when meshoptimizer is installed; without it the face would render at full resolution)."""
    path = MODELS_DIR / lod.CACHE_NAME
    assert path.exists(), "render once with --detail auto to write the cache, and commit it"
    with np.load(path) as z:
        assert str(z["key"]) == lod.lod_key(model)


@needs_simplifier
def test_a_fresh_build_equals_the_cache(model, levels):
    fresh = lod.build_levels(model)
    for name, lv in levels.items():
        np.testing.assert_array_equal(fresh[name].keep, lv.keep)
        np.testing.assert_array_equal(fresh[name].faces, lv.faces)


def test_a_model_without_simplifier_or_cache_renders_full(model, monkeypatch, tmp_path):
    user = dataclasses.replace(model, source=str(tmp_path / "mine.ply"), _cache={})  # a user's own mesh: no cache
    monkeypatch.setattr(lod, "_simplify_fn", lambda: None)
    found, how = lod.load_levels(user)
    assert found == {} and how.startswith("none:") and "meshoptimizer" in how
    assert lod.render_mesh(user, "auto", 64, 64) is None
    with Renderer(model=user, deform_fn=lambda m, v: deform(model, v)) as r:
        assert r.level(64, "auto") == "full"
        a = r.render(fr.evaluate("joy"), size=48, detail="auto")
        b = r.render(fr.evaluate("joy"), size=48, detail="full")
    assert np.array_equal(a, b)
    assert not list(tmp_path.iterdir())  # nothing written for a user's mesh


@needs_simplifier
def test_a_user_mesh_gets_levels_in_memory_and_a_changed_mesh_a_new_key(model, tmp_path):
    moved = model.vertices.copy()
    moved[:, 1] += 0.001
    user = dataclasses.replace(model, vertices=moved, source=str(tmp_path / "mine.ply"), _cache={})
    assert lod.lod_key(user) != lod.lod_key(model)
    found, how = lod.load_levels(user)
    assert how == "built" and set(found) == set(lod.level_names())
    assert not list(tmp_path.iterdir())


def test_cli_detail_is_byte_identical_on_egl_and_osmesa_and_bad_names_are_refused(tmp_path):
    import os
    import shutil
    import subprocess
    import sys

    from PIL import Image

    exe = shutil.which("facerender", path=os.path.dirname(sys.executable)) or "facerender"
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    pictures = {}
    for backend in ("egl", "osmesa"):
        out = tmp_path / f"{backend}.png"
        proc = subprocess.run([exe, "render", "surprise", "--detail", "auto", "--size", "128", "-o", str(out),
                               "--backend", backend], capture_output=True, text=True, env=env, timeout=120)
        assert proc.returncode == 0, proc.stderr
        with Image.open(out) as im:
            pictures[backend] = np.asarray(im)
    assert np.array_equal(pictures["egl"], pictures["osmesa"])
    full = get_renderer().render(fr.evaluate("surprise"), size=128)
    assert not np.array_equal(pictures["egl"], full)  # it is the level, not the full mesh
    proc = subprocess.run([exe, "render", "joy", "--detail", "fine", "-o", str(tmp_path / "x.png")],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode != 0 and "unknown detail 'fine'" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "x.png").exists()
