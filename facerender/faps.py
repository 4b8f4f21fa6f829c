"""The MPEG-4 FAP table (FAPs 1..68), loaded once from ``data/faps.csv``, with look-ups by number and name.

A facial state holds the 66 low-level FAPs 3..68; ``index`` maps a FAP to its position (FAP 3 is index 0).
"""
from __future__ import annotations

import csv
import difflib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from .errors import FapError

FIRST_FAP = 3
LAST_FAP = 68
N_FAPS = LAST_FAP - FIRST_FAP + 1  # 66 low-level FAPs in a state

FAPU_NAMES = ("IRISD", "ES", "ENS", "MNS", "MW", "AU")


@dataclass(frozen=True)
class Fap:
    """One row of the FAP table: what the FAP moves, in which unit, which way, and how far it may go."""

    number: int
    name: str
    description: str
    unit: str  # one of FAPU_NAMES, or "na" for the high-level FAPs 1 and 2
    bidirectional: bool
    group: int
    side: str  # "left", "right" or "center" (the face's own sides)
    feature_point: str  # e.g. "2.1"; "6.3;6.4" for tongue_roll
    kind: str  # "translation", "rotation", "scale", "curl" or "high_level"
    vector: tuple[float, float, float]  # unit direction (translation) or rotation axis, +x = face's left
    std_min: int | None  # the standard's range: I-frame quantiser limits x quant step
    std_max: int | None
    player_min: int | None  # a real player's slider limits (Greta), where known
    player_max: int | None
    quant_step: int

    @property
    def index(self) -> int:
        """Position of this FAP in a 66-element state (FAP 3 -> 0); -1 for FAPs 1 and 2."""
        return self.number - FIRST_FAP if self.number >= FIRST_FAP else -1


def _int_or_none(text: str) -> int | None:
    return int(text) if text.strip() else None


@lru_cache(maxsize=1)
def table() -> tuple[Fap, ...]:
    """All 68 FAPs in number order, read from the packaged CSV."""
    rows = []
    with resources.files("facerender.data").joinpath("faps.csv").open(newline="") as fh:
        for line_no, r in enumerate(csv.DictReader(fh), start=2):
            try:
                rows.append(
                    Fap(
                        number=int(r["fap"]),
                        name=r["name"],
                        description=r["description"],
                        unit=r["unit"],
                        bidirectional=r["direction"] == "B",
                        group=int(r["group"]),
                        side=r["side"],
                        feature_point=r["feature_point"],
                        kind=r["kind"],
                        vector=(float(r["vx"]), float(r["vy"]), float(r["vz"])),
                        std_min=_int_or_none(r["std_min"]),
                        std_max=_int_or_none(r["std_max"]),
                        player_min=_int_or_none(r["player_min"]),
                        player_max=_int_or_none(r["player_max"]),
                        quant_step=int(r["quant_step"]),
                    )
                )
            except (KeyError, ValueError) as exc:  # a corrupt data file must say where
                raise FapError(f"faps.csv line {line_no}: {exc}") from None
    if [f.number for f in rows] != list(range(1, 69)):
        raise FapError("faps.csv must list FAPs 1..68 in order")
    return tuple(rows)


def low_level() -> tuple[Fap, ...]:
    """The 66 FAPs of a facial state, FAP 3..68, in state order."""
    return table()[FIRST_FAP - 1 :]


@lru_cache(maxsize=1)
def _by_name() -> dict[str, Fap]:
    return {f.name.lower(): f for f in table()}


def get(key: int | str) -> Fap:
    """The FAP with this number (1..68, also as a digit string) or name (case-insensitive).

    Raises ``FapError`` naming the key, with the closest names as suggestions.
    """
    if isinstance(key, (bool, np.bool_)):
        raise FapError(f"FAP key must be a number or a name, not {key!r}")
    if isinstance(key, (int, np.integer)):
        if 1 <= int(key) <= 68:
            return table()[int(key) - 1]
        raise FapError(f"unknown FAP number {int(key)}: FAP numbers run from 1 to 68")
    if isinstance(key, str):
        text = key.strip()
        if text.isdigit():
            return get(int(text))
        fap = _by_name().get(text.lower())
        if fap is not None:
            return fap
        close = difflib.get_close_matches(text.lower(), list(_by_name()), n=3, cutoff=0.6)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise FapError(f"unknown FAP name {key!r}{hint}")
    raise FapError(f"FAP key must be a number or a name, not {type(key).__name__} {key!r}")


def index(key: int | str) -> int:
    """Position in a 66-element state of a low-level FAP given by number or name."""
    fap = get(key)
    if fap.number < FIRST_FAP:
        raise FapError(f"FAP {fap.number} ({fap.name}) is a high-level FAP and has no place in a facial state")
    return fap.index


def names() -> tuple[str, ...]:
    """Names of the 66 low-level FAPs in state order."""
    return tuple(f.name for f in low_level())


def std_range() -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) int64 arrays of length 66: the standard's range per FAP (unidirectional FAPs start at 0)."""
    lo = np.array([f.std_min for f in low_level()], dtype=np.int64)
    hi = np.array([f.std_max for f in low_level()], dtype=np.int64)
    return lo, hi


def vectors() -> np.ndarray:
    """(66, 3) float array: each FAP's unit direction (translations) or rotation axis."""
    return np.array([f.vector for f in low_level()], dtype=np.float64)
