"""Render docs/face_sheet.png: the neutral face and single-FAP extremes for every FAP group.

Run: python docs/make_face_sheet.py   (uses facerender.render, 200 px tiles; about a minute on llvmpipe)
Each FAP is shown at the ends of its tested range (``data/face/tested_ranges.csv``), for rotations a
clearly visible angle inside it.
"""
from __future__ import annotations

import csv
from importlib import resources
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from facerender import faps
from facerender.render import render

TILE = 200
ROWS = [
    ("neutral", [("neutral", {}, "front"), ("neutral", {}, "three-quarter-left"), ("neutral", {}, "profile-right")]),
    ("2 jaw, chin, inner lips", ["open_jaw+", "lower_t_midlip-", "raise_b_midlip-", "stretch_l_cornerlip-",
                                 "raise_l_cornerlip+", "shift_jaw+", "depress_chin+"]),
    ("3 eyes", [("eyes closed (19+21, 20+22 = 1024)", {"close_t_l_eyelid": 700, "close_b_l_eyelid": 324,
                                                       "close_t_r_eyelid": 700, "close_b_r_eyelid": 324}, "front"),
                "close_t_l_eyelid-", "yaw_l_eyeball+", ("look down (25, 26)", {"pitch_l_eyeball": 30000,
                                                                               "pitch_r_eyeball": 30000}, "front"),
                "dilate_l_pupil+", "thrust_l_eyeball+"]),
    ("4 eyebrows", [("all brows raised", {f"raise_{s}_{p}_eyebrow": 400 for s in "lr" for p in "imo"}, "front"),
                    "raise_l_i_eyebrow-", "raise_l_o_eyebrow+", "squeeze_l_eyebrow+"]),
    ("5 cheeks", ["puff_l_cheek+", "puff_l_cheek-", "lift_l_cheek+"]),
    ("6 tongue", [("tongue out (3, 45)", {"open_jaw": 700, "thrust_tongue_tip": 700}, "three-quarter-left"),
                  ("tongue up (3, 44)", {"open_jaw": 700, "raise_tongue_tip": 700}, "front"),
                  ("tongue roll (3, 47)", {"open_jaw": 700, "tongue_roll": 60000}, "front")]),
    ("7 head", [("head_pitch +0.25 rad", {"head_pitch": 25000}, "front"), ("head_yaw +0.4 rad", {"head_yaw": 40000}, "front"),
                ("head_roll +0.25 rad", {"head_roll": 25000}, "front")]),
    ("8 outer lips", ["lower_t_midlip_o-", "raise_b_midlip_o-", "stretch_l_cornerlip_o+", "raise_l_cornerlip_o+",
                      ("smile (53, 54, 59, 60 + inner)", {"stretch_l_cornerlip_o": 110, "stretch_r_cornerlip_o": 110,
                                                          "raise_l_cornerlip_o": 120, "raise_r_cornerlip_o": 120,
                                                          "stretch_l_cornerlip": 110, "stretch_r_cornerlip": 110,
                                                          "raise_l_cornerlip": 120, "raise_r_cornerlip": 120}, "front")]),
    ("9 nose", ["stretch_l_nose+", "raise_nose+", "bend_nose+"]),
    ("10 ears", ["raise_l_ear+", "pull_l_ear+"]),
]


def tested() -> dict[str, tuple[int, int]]:
    with resources.files("facerender.data").joinpath("face/tested_ranges.csv").open(newline="") as fh:
        return {r["name"]: (int(r["min"]), int(r["max"])) for r in csv.DictReader(fh)}


def tile(label: str, values: dict, view: str) -> Image.Image:
    v = np.zeros(faps.N_FAPS)
    for k, x in values.items():
        v[faps.index(k)] = x
    im = Image.fromarray(render(v, size=TILE, view=view))
    ImageDraw.Draw(im).text((4, TILE - 14), label, fill=(0, 0, 0))
    return im


def main() -> None:
    rng = tested()
    rows = []
    for title, items in ROWS:
        tiles = []
        for it in items:
            if isinstance(it, tuple):
                tiles.append(tile(*it))
                continue
            name, sign = it[:-1], it[-1]
            lo, hi = rng[name]
            val = hi if sign == "+" else lo
            view = "three-quarter-left" if name.startswith(("puff", "pull", "thrust", "push")) else "front"
            tiles.append(tile(f"{faps.get(name).number} {name} {val:+d}", {name: val}, view))
        rows.append((title, tiles))
    width = 150 + TILE * max(len(t) for _, t in rows)
    sheet = Image.new("RGB", (width, TILE * len(rows)), "white")
    d = ImageDraw.Draw(sheet)
    for r, (title, tiles) in enumerate(rows):
        d.text((6, r * TILE + TILE // 2), title, fill=(0, 0, 0))
        for c, t in enumerate(tiles):
            sheet.paste(t, (150 + c * TILE, r * TILE))
    out = Path(__file__).with_name("face_sheet.png")
    sheet.save(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
