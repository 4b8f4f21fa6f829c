"""The procedural face model: shipped files, neutral pose, FAPU, mesh sanity, user meshes and bad input."""
from __future__ import annotations

import json
import shutil
import warnings

import numpy as np
import pytest

from facerender.errors import FacerenderError
from facerender.face import fapu as fapu_mod
from facerender.face.deform import deform
from facerender.face.model import JSON_NAME, MESH_NAME, MODELS_DIR, FaceModel, FaceModelError, FaceModelWarning
from facerender.face.regions import SKIN


@pytest.fixture(scope="module")
def built():
    return FaceModel.build()


@pytest.fixture(scope="module")
def model():
    return FaceModel.default()


def test_shipped_files_equal_a_fresh_build(built):
    assert (MODELS_DIR / MESH_NAME).read_bytes() == built.ply_bytes(), "run: facerender model build --force"
    assert (MODELS_DIR / JSON_NAME).read_text() == built.json_text(), "run: facerender model build --force"


def test_default_loads_the_shipped_files_with_the_built_arrays(model, built):
    assert model.source.endswith(MESH_NAME)
    assert np.array_equal(model.vertices, built.vertices)
    assert np.array_equal(model.faces, built.faces)
    assert np.array_equal(model.vertex_colors, built.vertex_colors)
    assert np.array_equal(model.region, built.region)
    assert model.feature_points == built.feature_points
    assert model.fapu == built.fapu
    assert FaceModel.default() is model  # cached per process


def test_fapu_measured_from_own_feature_points_per_definition(model):
    p = model.fp_positions
    assert model.fapu["IRISD"] == (p["3.1"][1] - p["3.3"][1]) / 1024
    assert model.fapu["ES"] == (p["3.5"][0] - p["3.6"][0]) / 1024
    assert model.fapu["ENS"] == (p["3.5"][1] - p["9.15"][1]) / 1024
    assert model.fapu["MNS"] == (p["9.15"][1] - p["2.2"][1]) / 1024
    assert model.fapu["MW"] == (p["8.3"][0] - p["8.4"][0]) / 1024
    assert model.fapu["AU"] == 1e-5
    # the right eye gives the same iris diameter (symmetric face)
    assert p["3.2"][1] - p["3.4"][1] == pytest.approx(p["3.1"][1] - p["3.3"][1], rel=1e-12)
    # human proportions: eye separation about 6 cm, mouth 5-6.5 cm wide at the commissures, iris about 1.2 cm
    d = fapu_mod.distances(model.fapu)
    assert 0.055 < d["ES0"] < 0.07 and 0.045 < d["MW0"] < 0.065 and 0.010 < d["IRISD0"] < 0.013
    assert 0.04 < d["ENS0"] < 0.06 and 0.012 < d["MNS0"] < 0.025


def test_neutral_pose_follows_the_standard(model):
    p = model.fp_positions
    # lips in contact, lip line horizontal at the corners' height
    assert np.array_equal(p["2.2"], p["2.3"])
    assert p["2.4"][1] == p["2.2"][1] == p["2.5"][1]
    for up, lo in (("2.6", "2.8"), ("2.7", "2.9")):
        assert np.array_equal(p[up], p[lo])
    up, lo = model.contours["lip_upper"], model.contours["lip_lower"]
    assert np.array_equal(model.vertices[up], model.vertices[lo])
    for key, top, bot, pupil in (("l", "3.1", "3.3", "3.5"), ("r", "3.2", "3.4", "3.6")):
        E = np.asarray(model.pivots[f"eye_{key}"]["centre"])
        R = model.pivots[f"eye_{key}"]["radius"]
        ids = model.regions[f"eyeball_{key}"]
        local = model.vertices[ids] - E
        gamma = np.arccos(np.clip(local[:, 2] / np.linalg.norm(local, axis=1), -1, 1))
        dark = model.vertex_colors[ids, :3].max(axis=1) < 40
        iris_or_pupil = model.vertex_colors[ids, :3].min(axis=1) < 150
        r_pupil = R * np.sin(gamma[dark].max())
        r_iris = R * np.sin(gamma[iris_or_pupil].max())
        # lids tangent to the iris: the lid gap is the iris diameter, centred on the eye
        assert p[top][1] - p[bot][1] == pytest.approx(2 * r_iris, rel=0.02)
        assert 0.5 * (p[top][1] + p[bot][1]) == pytest.approx(E[1], abs=1e-9)
        # pupil one third of the iris, gaze along +z
        assert r_pupil / r_iris == pytest.approx(1 / 3, rel=0.05)
        g = p[pupil] - E  # the pupil sits on the cornea's bulge, straight ahead of the eyeball centre
        assert np.allclose(g / np.linalg.norm(g), [0, 0, 1], atol=1e-12) and R < np.linalg.norm(g) < 1.05 * R


def test_size_proportions_and_detail(model):
    v = model.vertices
    p = model.fp_positions
    height = p["11.4"][1] - p["2.1"][1]
    assert 0.22 <= height <= 0.25
    assert abs(0.5 * (p["11.4"][1] + p["2.1"][1])) < 0.01  # centred near the origin
    mid = 0.5 * (p["11.4"][1] + p["2.1"][1])
    assert abs(p["3.5"][1] - mid) < 0.05 * height  # eyes at half the head's height
    skin = np.isin(model.region, [model.region_names.index(n) for n in SKIN])
    face = skin & (v[:, 2] > 0.0) & (v[:, 1] > p["2.1"][1] - 0.005)
    assert face.sum() >= 10000


def test_every_part_is_closed_and_wound_outwards(model):
    v, f = model.vertices, model.faces
    for name in ("eyeball_l", "eyeball_r", "teeth_upper", "teeth_lower", "tongue", "ear_l", "ear_r"):
        ids = model.regions[name]
        faces = f[np.isin(f[:, 0], ids)]
        assert np.isin(faces, ids).all(), f"{name} shares faces with another part"
        vol = np.einsum("ij,ij->i", v[faces[:, 0]], np.cross(v[faces[:, 1]], v[faces[:, 2]])).sum() / 6
        assert vol > 0, f"{name} winds inwards"
        edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
        keys = edges[:, 0] * len(v) + edges[:, 1]
        rev = edges[:, 1] * len(v) + edges[:, 0]
        assert len(np.unique(keys)) == len(keys) and np.isin(rev, keys).all(), f"{name} is not closed"


def test_skin_is_one_consistently_wound_surface(model):
    f = model.faces
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    keys = edges[:, 0] * len(model.vertices) + edges[:, 1]
    assert len(np.unique(keys)) == len(keys), "a directed edge is used twice: inconsistent winding"
    assert (f[:, 0] != f[:, 1]).all() and (f[:, 1] != f[:, 2]).all() and (f[:, 0] != f[:, 2]).all()
    # the skin (with the mouth bag) is one connected component
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    skin = np.isin(model.region, [model.region_names.index(n) for n in SKIN + ("mouth_upper", "mouth_lower")])
    fs = f[skin[f[:, 0]]]
    n = len(model.vertices)
    g = coo_matrix((np.ones(len(fs) * 2), (np.r_[fs[:, 0], fs[:, 1]], np.r_[fs[:, 1], fs[:, 2]])), shape=(n, n))
    _, labels = connected_components(g, directed=False)
    assert len(np.unique(labels[skin])) == 1


def test_feature_points_cover_groups_2_to_11(model):
    have = set(model.fp_positions)
    for g, n in {2: 14, 3: 14, 4: 6, 5: 4, 6: 4, 8: 10, 9: 15, 10: 10}.items():
        missing = {f"{g}.{i}" for i in range(1, n + 1)} - have
        assert not missing, missing
    assert {"7.1", "11.1", "11.2", "11.3", "11.4", "11.6"} <= have
    assert model.disabled == {}
    # left points are on the face's left (+x)
    for left, right in (("3.5", "3.6"), ("8.3", "8.4"), ("4.1", "4.2"), ("10.1", "10.2"), ("9.1", "9.2")):
        assert model.fp(left)[0] > 0 > model.fp(right)[0]


# --------------------------------------------------------------------------------------------------
# a user's own mesh and feature-point file
# --------------------------------------------------------------------------------------------------


@pytest.fixture()
def user_files(tmp_path, built):
    mesh = tmp_path / "head.ply"
    meta = tmp_path / "head.json"
    mesh.write_bytes(built.ply_bytes())
    doc = built.metadata(mesh_name="head.ply")
    meta.write_text(json.dumps(doc))
    return mesh, meta, doc


def test_user_mesh_round_trip_deforms_like_the_default(user_files, model):
    mesh, meta, _ = user_files
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        user = FaceModel.load(mesh, meta)
    v = np.zeros(66)
    v[0], v[16] = 300, 100  # open_jaw, raise_l_i_eyebrow... (index 16 = FAP 19)
    assert np.array_equal(deform(user, v), deform(model, v))


def test_user_mesh_through_trimesh_obj(tmp_path, built):
    import trimesh

    obj = tmp_path / "head.obj"
    trimesh.Trimesh(built.vertices, built.faces, process=False).export(obj)
    meta = tmp_path / "head.json"
    meta.write_text(json.dumps(built.metadata(mesh_name="head.obj")))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        user = FaceModel.load(obj, meta)
    assert user.vertices.shape == built.vertices.shape
    assert user.fapu["MW"] == pytest.approx(built.fapu["MW"], rel=1e-6)


def test_missing_feature_points_warn_by_id_and_disable_their_faps(user_files, tmp_path):
    mesh, meta, doc = user_files
    for k in ("2.1", "3.1", "9.15"):
        del doc["feature_points"][k]
    meta.write_text(json.dumps(doc))
    with pytest.warns(FaceModelWarning) as rec:
        user = FaceModel.load(mesh, meta)
    text = " ".join(str(w.message) for w in rec)
    assert "2.1" in text and "open_jaw" in text and "3.1" in text
    assert 3 in user.disabled and 19 in user.disabled  # open_jaw, close_t_l_eyelid
    assert all(num in user.disabled for num in (4, 5, 8))  # MNS cannot be measured without 9.15
    v = np.zeros(66)
    v[0] = 500  # a disabled FAP is ignored, the face still deforms
    out = deform(user, v)
    assert np.array_equal(out, user.vertices)


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d["feature_points"].update({"2.99": {"vertex": 1}}), "unknown feature point id(s) 2.99"),
    (lambda d: d["feature_points"].update({"2.1": {"vertex": 10 ** 7}}), "out of range"),
    (lambda d: d["feature_points"]["2.1"].update({"position": [1.0, 1.0, 1.0]}), "far from the surface"),
    (lambda d: d["regions"].update({"vertex_region": [[0, 5]]}), "covers 5 vertices"),
    (lambda d: d["regions"].update({"names": ["nose", "elbow"]}), "unknown region name(s) elbow"),
    (lambda d: d.update({"feature_points": []}), "'feature_points' object"),
])
def test_bad_feature_point_files_name_the_file_and_problem(user_files, mutate, message):
    mesh, meta, doc = user_files
    mutate(doc)
    meta.write_text(json.dumps(doc))
    with pytest.raises(FaceModelError) as exc:
        FaceModel.load(mesh, meta)
    assert message in str(exc.value) and str(meta) in str(exc.value)
    assert isinstance(exc.value, FacerenderError)


def test_bad_json_and_bad_mesh_are_reported_with_file_names(user_files, tmp_path):
    mesh, meta, _ = user_files
    meta.write_text('{"feature_points": {"2.1": 3,}}')
    with pytest.raises(FaceModelError, match=r"invalid JSON at line 1, column \d+") as exc:
        FaceModel.load(mesh, meta)
    assert str(meta) in str(exc.value)
    junk = tmp_path / "junk.obj"
    junk.write_bytes(b"\x00\x01 this is not a mesh \xff" * 10)
    good_meta = tmp_path / "good.json"
    shutil.copy(MODELS_DIR / JSON_NAME, good_meta)
    with pytest.raises(FaceModelError) as exc:
        FaceModel.load(junk, good_meta)
    assert str(junk) in str(exc.value)
    with pytest.raises(FaceModelError, match="not found"):
        FaceModel.load(tmp_path / "none.ply", good_meta)


def test_loading_never_writes_and_save_refuses_to_overwrite(tmp_path, built):
    before = [(MODELS_DIR / n).stat().st_mtime_ns for n in (MESH_NAME, JSON_NAME)]
    FaceModel.load(MODELS_DIR / MESH_NAME, MODELS_DIR / JSON_NAME)
    assert before == [(MODELS_DIR / n).stat().st_mtime_ns for n in (MESH_NAME, JSON_NAME)]
    built.save(tmp_path)
    with pytest.raises(FaceModelError, match="exists"):
        built.save(tmp_path)
    built.save(tmp_path, overwrite=True)


def test_model_cli_info_export_build(tmp_path):
    from click.testing import CliRunner

    from facerender.cli import cli

    runner = CliRunner()
    res = runner.invoke(cli, ["model", "info"])
    assert res.exit_code == 0, res.output
    assert "vertices:" in res.output and "MNS0 =" in res.output and "2.1" in res.output
    out = tmp_path / "open.ply"
    res = runner.invoke(cli, ["model", "export", str(out), "--faps", "open_jaw=400"])
    assert res.exit_code == 0, res.output
    from facerender.face.meshio import read_own_ply

    verts, faces, _ = read_own_ply(out)
    d = FaceModel.default()
    assert verts[d.feature_points["2.1"], 1] == pytest.approx(d.fp("2.1")[1] - 400 * d.fapu["MNS"], rel=1e-9)
    assert np.array_equal(faces, d.faces)
    res = runner.invoke(cli, ["model", "export", str(out)])
    assert res.exit_code != 0 and "exists" in str(res.exception or res.output)
    res = runner.invoke(cli, ["model", "build", "--check"])
    assert res.exit_code == 0 and "up to date" in res.output
