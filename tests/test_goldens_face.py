"""facerender's own goldens: every basic expression in two views, and single-FAP extremes of every FAP group.

Each test renders with facerender and checks against ``golden_images/`` through the ``golden`` fixture
(tier 1 on this machine's renderer signature, tier 2 elsewhere). After an intended change to the face or
the renderer, rewrite them with ``python -m pytest tests/test_goldens_face.py --golden-update`` and look
at the new PNGs before committing.
"""
import pytest

from facerender import faps
from facerender.library import default_library

SIZE = 256
VIEWS = ("front", "three-quarter-left")
BASIC = tuple(e.name for e in default_library().expressions() if e.kind == "basic")

# Single-FAP extremes, at least one per FAP group 2..10: the player's slider limit (faps.csv
# player_min/max) where the table has one, else the standard's limit. Exceptions, by design:
# eyeball and head rotations use 30000-40000 units (17-23 degrees; the player's eyeball limit is the
# standard's +-88 degrees, its head limit +-1 degree), and tongue FAPs are rendered with the jaw open
# (open_jaw 1080) because a closed mouth hides the tongue.
OPEN = {"open_jaw": 1080}
EXTREMES = [
    # (values, view)
    ({"open_jaw": 1080}, "front"),
    ({"stretch_l_cornerlip": 600}, "front"),
    ({"raise_b_midlip": -1860}, "front"),
    ({"depress_chin": 420}, "three-quarter-left"),
    ({"thrust_jaw": 600}, "profile-left"),
    ({"close_t_l_eyelid": 1080}, "front"),
    ({"close_b_r_eyelid": 600}, "front"),
    ({"yaw_l_eyeball": 40000}, "front"),
    ({"pitch_r_eyeball": -30000}, "front"),
    ({"dilate_l_pupil": 420}, "front"),
    ({"raise_l_i_eyebrow": 900}, "front"),
    ({"squeeze_r_eyebrow": 900}, "front"),
    ({"puff_l_cheek": 900}, "front"),
    ({"lift_r_cheek": 900}, "front"),
    ({**OPEN, "raise_tongue_tip": 1080}, "front"),
    ({**OPEN, "thrust_tongue_tip": 1080}, "three-quarter-left"),
    ({**OPEN, "tongue_roll": 153600}, "front"),
    ({"head_pitch": 30000}, "front"),
    ({"head_yaw": -30000}, "front"),
    ({"head_roll": 30000}, "front"),
    ({"raise_l_cornerlip_o": 600}, "front"),
    ({"lower_t_midlip_o": -600}, "front"),
    ({"stretch_r_nose": 540}, "front"),
    ({"raise_nose": 680}, "front"),
    ({"raise_l_ear": 900}, "front"),
    ({"pull_r_ear": 900}, "front"),
]


def extreme_name(values: dict, view: str) -> str:
    """faps/<fap>=<value>[-<view>], naming the FAP the golden is about (not the open jaw under a tongue)."""
    key = [k for k in values if not (k == "open_jaw" and len(values) > 1)][0]
    suffix = "" if view == "front" else f"-{view}"
    return f"faps/{key}_{values[key]}{suffix}"


def test_the_goldens_cover_every_group_and_the_basic_expressions():
    groups = {faps.get(k).group for values, _ in EXTREMES for k in values}
    assert groups == set(range(2, 11)), f"FAP groups without an extreme: {set(range(2, 11)) - groups}"
    assert {"neutral", "smile", "joy", "sadness", "anger", "fear", "disgust", "surprise"} <= set(BASIC)
    names = [extreme_name(v, view) for v, view in EXTREMES]
    assert len(set(names)) == len(names)


@pytest.mark.parametrize("view", VIEWS)
@pytest.mark.parametrize("expression", BASIC)
def test_basic_expression(golden, expression, view):
    golden.render(f"face/{expression}-{view}", expression, view=view, size=SIZE)


@pytest.mark.parametrize("values, view", EXTREMES, ids=[extreme_name(v, w)[5:] for v, w in EXTREMES])
def test_single_fap_extreme(golden, values, view):
    golden.render(extreme_name(values, view), values, view=view, size=SIZE)
