"""Face Animation Parameter Units measured on a neutral face, exactly as the standard defines them.

IRISD0 = 3.1.y - 3.3.y, ES0 = 3.5.x - 3.6.x, ENS0 = 3.5.y - 9.15.y, MNS0 = 9.15.y - 2.2.y,
MW0 = 8.3.x - 8.4.x; each unit is 1/1024 of its distance. AU is fixed at 1e-5 rad.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

AU = 1e-5

#: FAPU name -> (point a, point b, axis, alternative pair): distance = a[axis] - b[axis]
DEFINITIONS: dict[str, tuple[str, str, int, tuple[str, str] | None]] = {
    "IRISD": ("3.1", "3.3", 1, ("3.2", "3.4")),
    "ES": ("3.5", "3.6", 0, None),
    "ENS": ("3.5", "9.15", 1, ("3.6", "9.15")),
    "MNS": ("9.15", "2.2", 1, None),
    "MW": ("8.3", "8.4", 0, None),
}


def measure(points: Mapping[str, np.ndarray]) -> tuple[dict[str, float], dict[str, tuple[str, ...]]]:
    """(fapu, missing): units from feature-point positions; ``missing`` lists, per unit, the points it lacked.

    A unit whose points are missing (or whose distance is not positive) is NaN; the FAPs in that unit
    are then disabled by the model.
    """
    fapu: dict[str, float] = {}
    missing: dict[str, tuple[str, ...]] = {}
    for name, (a, b, axis, alt) in DEFINITIONS.items():
        pair = (a, b)
        if (a not in points or b not in points) and alt and alt[0] in points and alt[1] in points:
            pair = alt
        lack = tuple(p for p in pair if p not in points)
        if lack:
            fapu[name] = float("nan")
            missing[name] = lack
            continue
        d = float(np.asarray(points[pair[0]])[axis] - np.asarray(points[pair[1]])[axis])
        if not d > 0:
            fapu[name] = float("nan")
            missing[name] = ()
            continue
        fapu[name] = d / 1024.0
    fapu["AU"] = AU
    return fapu, missing


def distances(fapu: Mapping[str, float]) -> dict[str, float]:
    """The measured distances (IRISD0, ES0, ...) = 1024 units each; AU is not a distance and is left out."""
    return {f"{k}0": v * 1024.0 for k, v in fapu.items() if k != "AU"}
