"""Named regions of the face: every vertex belongs to exactly one, and FAP masks are built from them.

The region list is fixed (ids are positions in ``REGIONS``) so model files, masks and tests agree.
"""
from __future__ import annotations

import numpy as np

REGIONS: tuple[str, ...] = (
    "scalp", "forehead", "brow_l", "brow_r",
    "upper_lid_l", "upper_lid_r", "lower_lid_l", "lower_lid_r",
    "nose", "cheek_l", "cheek_r", "upper_lip", "lower_lip", "chin", "jaw_l", "jaw_r", "neck",
    "mouth_upper", "mouth_lower", "teeth_upper", "teeth_lower", "tongue",
    "eyeball_l", "eyeball_r", "ear_l", "ear_r",
)
ID = {name: i for i, name in enumerate(REGIONS)}

SKIN = ("scalp", "forehead", "brow_l", "brow_r", "upper_lid_l", "upper_lid_r", "lower_lid_l", "lower_lid_r",
        "nose", "cheek_l", "cheek_r", "upper_lip", "lower_lip", "chin", "jaw_l", "jaw_r", "neck")
UPPER_MOUTH = ("upper_lip", "mouth_upper")
LOWER_MOUTH = ("lower_lip", "mouth_lower", "chin")
RIGID_PARTS = ("teeth_upper", "teeth_lower", "tongue", "eyeball_l", "eyeball_r", "ear_l", "ear_r")


def ids(names) -> np.ndarray:
    """Region ids of the given region names."""
    return np.array([ID[n] for n in names], dtype=np.int64)


def member(region_of_vertex: np.ndarray, names) -> np.ndarray:
    """Boolean (V,): vertices whose region is one of ``names``."""
    return np.isin(region_of_vertex, ids(names))


def classify_skin(p: np.ndarray, *, y_mouth: float, mouth_corner_x: float, upper_side: np.ndarray,
                  lid: np.ndarray, lid_upper: np.ndarray, nose_w: np.ndarray, brow_w: np.ndarray,
                  y_brow: float, y_hair: np.ndarray, y_chin: float) -> np.ndarray:
    """Region id of each skin vertex from its neutral position and the builder's topological tags.

    ``upper_side`` says which side of the mouth line a vertex is on (hard at the slit), ``lid`` marks the
    lid surfaces (with ``lid_upper`` for the upper lids), ``nose_w``/``brow_w`` are the feature footprints.
    """
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    left = x >= 0
    reg = np.full(len(p), ID["scalp"], dtype=np.int64)
    front = z > -0.005
    reg[front & (y > y_brow - 0.004) & (y < y_hair)] = ID["forehead"]
    cheek = front & (y <= y_brow - 0.004) & (y > y_mouth - 0.045)
    reg[cheek & left] = ID["cheek_l"]
    reg[cheek & ~left] = ID["cheek_r"]
    jaw = (y <= y_mouth - 0.0) & (np.abs(x) > mouth_corner_x + 0.012) & (z > -0.04) & (y > y_chin - 0.012)
    reg[jaw & left] = ID["jaw_l"]
    reg[jaw & ~left] = ID["jaw_r"]
    chin = front & (y <= y_mouth - 0.010) & (np.abs(x) <= mouth_corner_x + 0.012) & (y > y_chin - 0.012)
    reg[chin] = ID["chin"]
    reg[(y < y_chin - 0.012) | ((y < y_mouth - 0.03) & (z < -0.02))] = ID["neck"]
    lips = front & (np.abs(x) <= mouth_corner_x + 0.006) & (y > y_mouth - 0.014) & (y < y_mouth + 0.016) & (z > 0.03)
    reg[lips & upper_side] = ID["upper_lip"]
    reg[lips & ~upper_side] = ID["lower_lip"]
    reg[(nose_w > 0.3) & (y > y_mouth + 0.017)] = ID["nose"]
    brow = front & (brow_w > 0.5) & ~lid  # the brow footprint is frontal: not the same (x, y) at the back
    reg[brow & left] = ID["brow_l"]
    reg[brow & ~left] = ID["brow_r"]
    reg[lid & lid_upper & left] = ID["upper_lid_l"]
    reg[lid & lid_upper & ~left] = ID["upper_lid_r"]
    reg[lid & ~lid_upper & left] = ID["lower_lid_l"]
    reg[lid & ~lid_upper & ~left] = ID["lower_lid_r"]
    return reg
