"""The knees (face/knees.py, data/face/knees.csv): the library's states pass them untouched, a lip group
moved past one hands the excess to its own field (the lower lip dropped far carries the chin, a corner
pulled far in shifts the middle of the lips), feature points stay exact, and the map is continuous."""
from __future__ import annotations

import numpy as np
import pytest

from facerender import faps
from facerender.face.deform import deform, deformer
from facerender.face.model import FaceModel
from facerender.language import Definition

from fap_values import state

LOWER_LIP = ("raise_b_midlip", "raise_b_lip_lm", "raise_b_lip_rm", "raise_b_midlip_o", "raise_b_lip_lm_o",
             "raise_b_lip_rm_o")


@pytest.fixture(scope="module")
def model():
    return FaceModel.default()


@pytest.fixture(scope="module")
def knees(model):
    return deformer(model).knees


def _library_states():
    from facerender.library import default_library

    lib = default_library()
    out = {}
    for name in lib.names():
        entry = lib[name]
        if name.startswith("AU") or (isinstance(entry, Definition) and any(p.default is None for p in entry.params)):
            continue  # the FACS entries (Greta's values); the words that need an argument
        out[name] = np.asarray(lib.state(name).values, dtype=np.float64)
    return out


def test_the_library_at_1x_passes_the_knees_untouched_but_viseme_i(model, knees):
    """Every library state at 1x lies within every knee (the same values reach the fields, bit for bit),
    except viseme_i, whose corners spread 200 MW: 30 past the outward stretch knee of 170 (the right
    corner pair folded past 175 MW on its own, knees.csv)."""
    states = _library_states()
    assert len(states) > 20
    inside = np.array([v for n, v in states.items() if n != "viseme_i"])
    V, excess = knees(inside)
    assert V is inside and not np.any(excess)
    V, excess = knees(states["viseme_i"][None])
    assert sorted(np.round(excess[0][excess[0] != 0]).tolist()) == [30.0, 30.0]


def test_a_far_dropped_lower_lip_carries_the_chin_and_the_lip_point_stays_exact(model, knees):
    chin, lip = model.feature_points["2.1"], model.feature_points["2.3"]
    mns = model.fapu["MNS"]
    within = deform(model, state(raise_b_midlip=-700))
    far = deform(model, state(raise_b_midlip=-2600))
    assert far[lip, 1] - model.vertices[lip, 1] == pytest.approx(-2600 * mns, rel=1e-6)
    assert model.vertices[chin, 1] - far[chin, 1] > 0.025  # the chin goes down with the lip (34 mm)
    assert model.vertices[chin, 1] - within[chin, 1] < 0.003  # within the knee the lip's own falloff alone
    teeth = model.regions["teeth_lower"]
    assert np.all(far[teeth, 1] < model.vertices[teeth, 1] - 0.025)  # the lower teeth come along
    # all six dropped together: the same carrying field, each point exact
    all_six = state(**{n: -2000 for n in LOWER_LIP})
    out = deform(model, all_six)
    for n in LOWER_LIP:
        i = model.feature_points[faps.get(faps.index(n) + faps.FIRST_FAP).feature_point]
        assert out[i, 1] - model.vertices[i, 1] == pytest.approx(-2000 * mns, rel=1e-6), n


def test_a_corner_pulled_far_in_shifts_the_whole_mouth_towards_it(model):
    """Past the knee (-130 MW) the middle of the lips shifts with the corner, and the other corner by
    less: the lips are not crushed against a fixed midline."""
    corner, mid, other = (model.feature_points[p] for p in ("2.4", "2.2", "2.5"))
    out = deform(model, state(stretch_l_cornerlip=-400))
    d = (out - model.vertices)[:, 0]
    assert d[corner] == pytest.approx(-400 * model.fapu["MW"], rel=1e-6)
    assert d[mid] < -0.005 and d[corner] < d[mid] < d[other] < 0  # all towards it, less and less
    assert abs(d[other]) < abs(d[corner]) / 4
    inside = deform(model, state(stretch_l_cornerlip=-130))  # within the knee the midline stays put
    assert abs(inside[mid, 0] - model.vertices[mid, 0]) < 1e-9


def test_the_knees_are_continuous(model, knees):
    for name, knee in (("raise_b_midlip", -800), ("stretch_l_cornerlip", 170), ("stretch_r_cornerlip", -130),
                       ("raise_l_i_eyebrow", -100)):
        a = deform(model, state(**{name: knee}))
        b = deform(model, state(**{name: knee * (1 + 1e-6)}))
        assert np.max(np.linalg.norm(a - b, axis=1)) < 1e-6, name


def test_the_excess_is_taken_off_every_value_of_the_group(knees):
    V = np.array([state(raise_b_midlip=-1000, raise_b_lip_lm=-900, raise_b_midlip_o=-950)])
    out, excess = knees(V)
    assert out is not V and excess[0].min() == pytest.approx(-200)
    moved = out - V
    for n in LOWER_LIP:
        assert moved[0, faps.index(n)] == pytest.approx(200)
    assert np.count_nonzero(moved) == len(LOWER_LIP)


def test_a_lower_lip_raised_far_with_the_corners_stretched_folds_no_bag_triangle(model, knees):
    """Greta's AU20 (lip stretcher) raises the outer lower lip 700 MNS with the corners out 130 MW: the
    lower bag, lifted with its lip, passed the upper one behind the corners (6 triangles) until the
    raise past 300 MNS let go of the bag's depths."""
    from facerender.library import default_library

    values = np.asarray(default_library().state("AU20").values, dtype=np.float64)
    V, excess = knees(deformer(model).follow(values[None]))
    assert excess[0, knees.names.index("lower_lip_raise")] == pytest.approx(400)
    out, f = deform(model, values), model.faces
    n0, n = (np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]) for v in (model.vertices, out))
    assert not np.any((np.einsum("ij,ij->i", n, n0) <= 0) & (np.linalg.norm(n0, axis=1) > 1e-12))


@pytest.mark.parametrize("name", [None, "ada", "bruno", "chidi", "mei", "noor"])
def test_a_cheek_lifted_past_its_knee_and_sucked_in_folds_nothing(name):
    """AU6 / cheekSquint's pair (lift 400, puff -100, with the lower lid 100): a sucked-in cheek's knee fades it to
    the lids next to them (mask cheeks_puff), not over the strip the lift compresses (it folded bruno, chidi, mei 51-75)."""
    from facerender.face.registry import resolve_model
    from test_deform import flipped

    m = resolve_model(name)
    one = dict(lift_l_cheek=400, puff_l_cheek=-100, close_b_l_eyelid=100)
    both = dict(one, lift_r_cheek=400, puff_r_cheek=-100, close_b_r_eyelid=100)
    assert list(flipped(m, deform(m, np.stack([state(**one), state(**both)])))) == [0, 0]
