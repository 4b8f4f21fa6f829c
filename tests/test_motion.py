"""The shape of the motion: skin slides along the head, smiles go up and back, the outline holds, the
cheek lifts the lower lid, and the fields come from a cache that matches a fresh computation."""
from __future__ import annotations

import numpy as np
import pytest

from facerender.face import basis
from facerender.face.deform import DeformError, coupling_matrix, deform, deformer
from facerender.face.model import MODELS_DIR, FaceModel
from facerender.render import frame_camera, framing_vertices, get_view, presets

from fap_values import state


@pytest.fixture(scope="module")
def model():
    m = FaceModel.default()
    deformer(m)
    return m


def library_values(name: str) -> np.ndarray:
    from facerender.library import default_library

    return np.asarray(default_library().state(name).values, dtype=np.float64)


# ---- the cache --------------------------------------------------------------------------------------

def test_shipped_field_cache_is_current_and_equals_a_fresh_build(model):
    """models/face_fields.npz carries the key of the current model and recipe (else every cold start
    would rebuild it) and holds what a fresh computation gives (float32 storage; 1e-9 m per unit is
    1e-4 of the smallest unit's move, far below a float32 ulp's worth of change in a field)."""
    path = MODELS_DIR / basis.CACHE_NAME
    assert path.exists(), "run any deform once to write the cache, and commit it"
    with np.load(path) as z:
        assert str(z["key"]) == basis.model_key(model)
        shipped = basis._unpack(z)
    fresh = basis._unpack(basis.build_fields(FaceModel.load(MODELS_DIR / "face.ply", MODELS_DIR / "face.json")))
    assert sorted(shipped) == sorted(fresh)
    for k in shipped:
        np.testing.assert_array_equal(shipped[k][0], fresh[k][0])
        np.testing.assert_allclose(shipped[k][1], fresh[k][1], rtol=0, atol=1e-9)  # metres per unit: ~1e-5
        assert shipped[k][2] == fresh[k][2]


def test_an_installed_face_rebuilds_its_cache_into_the_user_cache(model, monkeypatch, tmp_path):
    """Outside a source checkout a stale or missing cache is written to the user cache folder, never
    into the installed package; the shipped file is still read first."""
    from facerender.face import model as model_mod

    installed = tmp_path / "site" / "_models"
    installed.mkdir(parents=True)
    monkeypatch.setattr(model_mod, "MODELS_DIR", installed)
    monkeypatch.setattr(model_mod, "default_build_dir", lambda: tmp_path / "user")
    fake = FaceModel.load(MODELS_DIR / "face.ply", MODELS_DIR / "face.json")
    fake.source = str(installed / "face.ply")
    reads, write = basis._cache_paths(fake)
    assert reads == [installed / basis.CACHE_NAME, tmp_path / "user" / basis.CACHE_NAME]
    assert write == tmp_path / "user" / basis.CACHE_NAME


def test_model_key_sees_a_change_of_the_mesh(model):
    other = FaceModel.load(MODELS_DIR / "face.ply", MODELS_DIR / "face.json")
    assert basis.model_key(other) == basis.model_key(model)
    other.vertices = other.vertices.copy()
    other.vertices[0, 0] += 1e-9
    assert basis.model_key(other) != basis.model_key(model)


def test_a_users_model_keeps_its_fields_in_memory(tmp_path, model):
    """A face loaded from elsewhere is never written next to (loading never writes)."""
    import shutil

    for name in ("face.ply", "face.json"):
        shutil.copy(MODELS_DIR / name, tmp_path / name)
    user = FaceModel.load(tmp_path / "face.ply", tmp_path / "face.json")
    assert basis._cache_paths(user) == ([], None)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["face.json", "face.ply"]


# ---- sliding skin -------------------------------------------------------------------------------------

def _mouth_corner_motion(model, values):
    out = deform(model, values)
    fp = model.feature_points
    centre0 = 0.5 * (model.vertices[fp["2.2"]] + model.vertices[fp["2.3"]])
    centre1 = 0.5 * (out[fp["2.2"]] + out[fp["2.3"]])
    res = []
    for k in ("2.4", "2.5"):
        rise = (out[fp[k], 1] - centre1[1]) - (model.vertices[fp[k], 1] - centre0[1])
        res.append((rise, out[fp[k], 2] - model.vertices[fp[k], 2]))
    return res


def test_joy_corners_travel_up_and_back(model):
    """The slit ends of joy rise >= 4 mm over the lip centre and go back >= 2 mm (round the face)."""
    for rise, back in _mouth_corner_motion(model, library_values("joy")):
        assert rise >= 0.004
        assert back <= -0.002


def test_a_sideways_pull_slides_the_corner_back_round_the_face(model):
    """Stretching a corner alone moves it back as well as out: it stays on the skin (a world-space
    translation would leave z unchanged); pulling it in brings it forward."""
    fp = model.feature_points["2.4"]
    out = deform(model, np.stack([state(stretch_l_cornerlip=100, stretch_l_cornerlip_o=100),
                                  state(stretch_l_cornerlip=-100, stretch_l_cornerlip_o=-100)]))
    assert out[0, fp, 2] - model.vertices[fp, 2] < -0.002
    assert out[1, fp, 2] - model.vertices[fp, 2] > 0.001


def _outline(model, vertices):
    """Front view at 512 px (the renderer's own camera, framed on the neutral face): per image row between
    the eyes and the chin, the left- and rightmost projected vertex, in pixels."""
    view = get_view("front")
    cam = presets()["camera"]
    yfov = np.radians(cam["yfov_deg"])
    pose, _, _ = frame_camera(framing_vertices(model, model.vertices), view, yfov, 1.0, float(cam["margin"]))
    f = 0.5 * 512 / np.tan(yfov / 2)

    def project(v):
        loc = (v - pose[:3, 3]) @ pose[:3, :3]
        return np.stack([256 + f * loc[:, 0] / -loc[:, 2], 256 - f * loc[:, 1] / -loc[:, 2]], axis=1)

    p0 = project(model.vertices)
    rows = np.arange(int(np.ceil(p0[model.feature_points["3.5"], 1])), int(p0[model.feature_points["2.1"], 1]))
    p = project(vertices)
    r = np.floor(p[:, 1]).astype(int)
    order = np.argsort(r, kind="stable")
    bounds = np.searchsorted(r[order], np.concatenate([rows, [rows[-1] + 1]]))
    left = np.array([p[order[a:b], 0].min() for a, b in zip(bounds[:-1], bounds[1:])])
    right = np.array([p[order[a:b], 0].max() for a, b in zip(bounds[:-1], bounds[1:])])
    return left, right


def test_outline_holds_for_joy_and_the_doubled_smile(model):
    """Joy widens the front outline by <= 2 px at 512 px and fig. 7's doubled side by <= 5 px."""
    from facerender.figures import panel_states

    l0, r0 = _outline(model, model.vertices)
    l1, r1 = _outline(model, deform(model, library_values("joy")))
    assert max(np.max(r1 - r0), np.max(l0 - l1)) <= 2.0
    l2, r2 = _outline(model, deform(model, np.asarray(panel_states("fig7")[1].values, dtype=np.float64)))
    assert max(np.max(r2 - r0), np.max(l0 - l2)) <= 5.0
    # the measure is live: a world-space push of the cheeks sideways widens it at once
    pushed = model.vertices + np.where((np.abs(model.vertices[:, 0]) > 0.05)[:, None], 0.003 * np.sign(model.vertices[:, :1]) * [1, 0, 0], 0)
    l3, r3 = _outline(model, pushed)
    assert np.max(r3 - r0) > 5.0


# ---- secondary motion -----------------------------------------------------------------------------------

@pytest.mark.parametrize("eye", ["l", "r"])
def test_cheek_lift_raises_the_lower_lid(model, eye):
    lo = model.contours[f"lid_lower_{eye}"]
    up = model.contours[f"lid_upper_{eye}"]
    rises = []
    for v in (100, 200, 400):
        out = deform(model, state(**{f"lift_{eye}_cheek": v}))
        rises.append(float(np.mean(out[lo, 1] - model.vertices[lo, 1])))
        assert (out[up, 1] >= out[lo, 1] - 1e-12).all()  # the lower margin never passes the upper one
    assert 0 < rises[0] < rises[1] < rises[2]
    # closing lids on top of a raised cheek still meets exactly, without a gap: within the cheek's knee, and
    # past it, where the knee's field carries the lower lid up more than the upper one (deform._lids_meet)
    for lift in (120, 300, 500):
        for top, bottom in ((1024, 0), (600, 424)):
            out = deform(model, state(**{f"lift_{eye}_cheek": lift, f"close_t_{eye}_eyelid": top,
                                         f"close_b_{eye}_eyelid": bottom}))
            np.testing.assert_allclose(out[up], out[lo], atol=1e-12)


def test_couplings_name_their_file_and_line(model, monkeypatch):
    import io
    from importlib import resources

    real = resources.files

    class Fake:
        def __init__(self, base):
            self.base = base

        def joinpath(self, name):
            if name == "face/couplings.csv":
                class F:
                    def open(self, newline=None):
                        return io.StringIO("source,target,ratio,note\n41,21,0.2,x\n999,21,0.2,bad\n")
                return F()
            return self.base.joinpath(name)

    monkeypatch.setattr(resources, "files", lambda pkg: Fake(real(pkg)))
    with pytest.raises(DeformError, match=r"couplings.csv line 3"):
        coupling_matrix(model)
