"""Named regions: built from the FAP table's groups and sides, set algebra, and bad masks."""
import numpy as np
import pytest

from facerender import faps, masks
from facerender.masks import Mask, MaskError

REQUIRED = ["mouth", "jaw", "lips", "eyes", "eyebrows", "brows", "cheeks", "tongue", "head", "nose", "ears",
            "upper", "lower", "left", "right", "all"]


def names_of(mask):
    return set(mask.faps())


@pytest.mark.parametrize("name", REQUIRED)
def test_required_regions_exist_and_are_non_empty(name):
    m = masks.get(name)
    assert isinstance(m, Mask) and len(m) > 0 and m.bits.shape == (faps.N_FAPS,)
    assert masks.describe(name)


def test_regions_follow_groups_and_sides_of_the_fap_table():
    by_group = lambda *g: {f.name for f in faps.low_level() if f.group in g}
    assert names_of(masks.get("eyes")) == by_group(3)
    assert names_of(masks.get("eyebrows")) == names_of(masks.get("brows")) == by_group(4)
    assert names_of(masks.get("mouth")) == by_group(2, 8)
    assert names_of(masks.get("tongue")) == by_group(6)
    assert names_of(masks.get("head")) == {"head_pitch", "head_yaw", "head_roll"}
    assert names_of(masks.get("left")) == {f.name for f in faps.low_level() if f.side == "left"}
    assert names_of(masks.get("jaw")) == {"open_jaw", "thrust_jaw", "shift_jaw", "depress_chin"}
    assert len(masks.get("all")) == faps.N_FAPS


def test_mouth_is_lips_and_jaw_and_upper_lower_are_disjoint():
    assert masks.get("mouth") == masks.get("lips") | masks.get("jaw")
    assert len(masks.get("lips") & masks.get("jaw")) == 0
    assert len(masks.get("upper") & masks.get("lower")) == 0
    assert masks.get("upper") == masks.get("eyes") | masks.get("eyebrows")
    assert "open_jaw" in masks.get("lower") and "open_jaw" not in masks.get("upper")
    assert masks.get("left") | masks.get("right") | masks.get("center") == masks.get("all")


def test_every_left_fap_has_its_right_mirror_in_each_region():
    for name in masks.names():
        m = names_of(masks.get(name))
        mirrored = {n.replace("_l_", "_X_").replace("_r_", "_l_").replace("_X_", "_r_") for n in m}
        assert mirrored <= set(faps.names()) and mirrored == m or name in ("left", "right"), name


def test_set_algebra():
    eyes, left = masks.get("eyes"), masks.get("left")
    both = eyes & left
    assert names_of(both) == {n for n in names_of(eyes) if n in names_of(left)}
    assert ~(~eyes) == eyes
    assert (eyes | ~eyes) == masks.get("all")
    assert len(eyes & ~eyes) == 0
    assert eyes - left == eyes & ~left
    assert (eyes | masks.get("mouth")).name == "(eyes | mouth)"
    assert (eyes | [False] * faps.N_FAPS) == eyes
    assert Mask.of(["open_jaw", 14]) == Mask.of([3, "thrust_jaw"])
    assert len({eyes, masks.get("eyes")}) == 1
    assert np.array_equal(np.asarray(eyes), eyes.bits)


def test_mask_bits_are_read_only():
    with pytest.raises(ValueError):
        masks.get("eyes").bits[0] = True


def test_unknown_region_suggests():
    with pytest.raises(MaskError, match="did you mean eyebrows"):
        masks.get("eyebrow")


@pytest.mark.parametrize("bad, pattern", [
    ([True] * 3, "66 entries"),
    ([0, 1, 3] + [0] * 63, "FAP 5 raise_b_midlip is 3"),
    (np.full(66, -1), "0 or 1"),
    ([None] * 66, "0/1 or booleans"),
])
def test_bad_masks(bad, pattern):
    with pytest.raises(MaskError, match=pattern):
        Mask(bad)
