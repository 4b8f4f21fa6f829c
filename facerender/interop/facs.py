"""FACS Action Units as FAP vectors: the AU table, FACS codes such as ``6C+12D``, and the reverse fit.

The table (``data/interop/facs_aus.csv``) is Greta's AU library (the FAP values of each AU at full
intensity) with the per-row decisions of ``docs/interop.md`` and a constructed AU9. FACS combines AUs
by adding muscle actions, so a code is the linear sum of its AUs, each FAP saturated at the
standard's range; ``fit`` inverts that sum by non-negative least squares.
"""
from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from .. import faps
from ..errors import FacerenderError
from ._fit import range_weights, without_alternatives

# FACS intensity letters -> fraction of the table's full-intensity values. The letters are the FACS
# manual's (Ekman, Friesen & Hager 2002: A trace, B slight, C marked/pronounced, D severe/extreme,
# E maximum); the numbers are the 0-5 ordinal coding of AU-intensity databases (DISFA, BP4D:
# A=1 ... E=5) divided by 5, so E is the AU library's full intensity. See docs/interop.md.
INTENSITY = {"A": 0.2, "B": 0.4, "C": 0.6, "D": 0.8, "E": 1.0}
SIDES = {"": "both", "L": "left", "R": "right"}
NO_SIDE = frozenset(range(51, 65))  # head and eye positions: a side means nothing for them
# FACS 2002 table 9-1: positions that cannot be scored together (51@52 ...); 57/58 are merged below
ALTERNATIVES = (("AU51", "AU52"), ("AU53", "AU54"), ("AU55", "AU56"), ("AU61", "AU62"), ("AU63", "AU64"))
MERGED_IN_FIT = {"AU57": "AU54", "AU58": "AU53"}  # identical FAP vectors in the table
_TERM = re.compile(r"(?i)^([LR]?)(?:AU)?(\d+)([A-E]?)$")


class FacsError(FacerenderError, ValueError):
    """A bad Action Unit or FACS code; the message names the offending term."""


@dataclass(frozen=True)
class ActionUnit:
    """One AU: its FACS number, name and muscles, and its FAP values at full intensity (66 floats)."""

    number: int
    name: str
    muscles: str
    values: np.ndarray
    source: str

    @property
    def label(self) -> str:
        return f"AU{self.number}"


@lru_cache(maxsize=1)
def table() -> dict[str, ActionUnit]:
    """All AUs of the packaged table by label (``"AU12"``), in AU order."""
    data = resources.files("facerender.data").joinpath("interop")
    names: dict[str, tuple[str, str]] = {}
    with data.joinpath("au_names.csv").open(newline="", encoding="utf-8") as fh:
        for r in csv.DictReader(fh):
            names[r["au"]] = (r["name"], r["muscle"])
    vecs: dict[str, np.ndarray] = {}
    sources: dict[str, str] = {}
    with data.joinpath("facs_aus.csv").open(newline="", encoding="utf-8") as fh:
        for line, r in enumerate(csv.DictReader(fh), start=2):
            try:
                fap = faps.get(int(r["fap"]))
                if fap.name != r["name"]:
                    raise ValueError(f"FAP {fap.number} is {fap.name}, not {r['name']}")
                vec = vecs.setdefault(r["au"], np.zeros(faps.N_FAPS))
                vec[fap.index] = float(r["value"])
                sources[r["au"]] = r["source"]
            except (KeyError, ValueError, FacerenderError) as exc:  # a corrupt data file must say where
                raise FacsError(f"facs_aus.csv line {line}: {exc}") from None
    out = {}
    for label in sorted(vecs, key=lambda s: int(s[2:])):
        if label not in names:
            raise FacsError(f"facs_aus.csv: {label} has no name in au_names.csv")
        vecs[label].setflags(write=False)
        out[label] = ActionUnit(int(label[2:]), *names[label], vecs[label], sources[label])
    return out


def get(au: str | int) -> ActionUnit:
    """The AU ``"AU12"``, ``"12"`` or ``12``; an AU FACS defines but the table lacks is an error saying so."""
    label = f"AU{int(au)}" if isinstance(au, int) or str(au).isdigit() else str(au).upper()
    unit = table().get(label)
    if unit is None:
        known = ", ".join(table())
        raise FacsError(f"{label} is not in the AU table (it has {known}); see docs/interop.md, "
                        "'what does not map'")
    return unit


def side_vector(unit: ActionUnit, side: str) -> np.ndarray:
    """The AU's values acting on one side: that side's FAPs in full, midline FAPs at half.

    Halving the midline makes ``L12 + R12 == 12`` exactly: the two sides' muscles each pull the
    midline points half of the bilateral distance.
    """
    if side == "both":
        return unit.values
    if unit.number in NO_SIDE:
        raise FacsError(f"{unit.label} ({unit.name}) is a head or eye position; it has no left or right side")
    sides = np.array([f.side for f in faps.low_level()])
    keep = np.where(sides == side, 1.0, np.where(sides == "center", 0.5, 0.0))
    return unit.values * keep


@dataclass(frozen=True)
class Term:
    """One term of a FACS code: an AU, its intensity (0..1, from the letter) and its side."""

    au: str
    intensity: float
    side: str = "both"

    @property
    def code(self) -> str:
        letter = next((k for k, v in INTENSITY.items() if v == self.intensity), "")
        prefix = {"both": "", "left": "L", "right": "R"}[self.side]
        return f"{prefix}{self.au[2:]}{letter}"


def parse_term(text: str) -> Term:
    """``"12D"``, ``"L12"``, ``"AU6C"`` -> Term. No letter means full intensity (as the word ``AU12``)."""
    m = _TERM.match(text.strip())
    if not m:
        raise FacsError(f"{text!r} is not a FACS term: write an AU number with an optional side L/R before it "
                        "and an intensity letter A-E after it, e.g. 12D or L12C")
    side, number, letter = m.group(1).upper(), int(m.group(2)), m.group(3).upper()
    unit = get(number)
    if SIDES[side] != "both" and unit.number in NO_SIDE:
        raise FacsError(f"{text}: {unit.label} ({unit.name}) is a head or eye position; it has no left or right side")
    return Term(unit.label, INTENSITY[letter] if letter else 1.0, SIDES[side])


def parse_code(code: str) -> list[Term]:
    """A FACS code as coders write it, ``"1+2+5B+26"``, ``"6C + 12D"``, ``"L12B+R12D"`` -> its terms."""
    parts = [p.strip() for p in str(code).split("+")]
    if not code or not code.strip() or any(not p for p in parts):
        raise FacsError(f"{code!r} is not a FACS code: write terms joined by +, e.g. 6C+12D")
    terms = [parse_term(p) for p in parts]
    check_terms(terms)
    return terms


def check_terms(terms: list[Term]) -> None:
    """An AU may appear once per side (``12 + 12`` or ``12 + L12`` is an error)."""
    seen: dict[str, set[str]] = {}
    for t in terms:
        sides = seen.setdefault(t.au, set())
        if t.side in sides or "both" in sides or (t.side == "both" and sides):
            raise FacsError(f"{t.au} appears twice in the code (once per side at most)")
        sides.add(t.side)


def linear(terms: list[Term]) -> np.ndarray:
    """The unrounded, unsaturated sum of the terms' FAP vectors (float, 66)."""
    total = np.zeros(faps.N_FAPS)
    for t in terms:
        total += t.intensity * side_vector(get(t.au), t.side)
    return total


def combine(terms: list[Term]) -> np.ndarray:
    """The FAP values (int64, 66) of a FACS code: AUs add, each FAP saturates at the standard's range,
    and the result is rounded once (half to even, as every operator of the algebra)."""
    lo, hi = faps.std_range()
    return np.rint(np.clip(linear(terms), lo, hi)).astype(np.int64)


def state(code: str):
    """The FacialState of a FACS code such as ``"6C+12D"``."""
    from ..algebra import FacialState

    return FacialState(combine(parse_code(code)))


def au_state(au: str | int, intensity: float = 1.0):
    """The FacialState of one AU at an intensity (the word ``AU12`` is ``au_state(12)``)."""
    from ..algebra import FacialState

    return FacialState(combine([Term(get(au).label, float(intensity))]))


def register(library, lazy: bool = False) -> None:
    """Add every AU of the table to a Library as an expression (kind ``au``), so ``AU12`` is a word;
    ``lazy`` (the packaged library) makes each AU's state when the word is first used."""
    for unit in table().values():
        description = f"{unit.name} ({unit.muscles})"
        if lazy:
            library.add_pending_expression(unit.label, lambda label=unit.label: au_state(label), description,
                                           unit.source, kind="au")
        else:
            library.add_expression(unit.label, au_state(unit.label), description, unit.source, kind="au")


# ------------------------------------------------------------------------------------------- the fit

def letter(intensity: float) -> str:
    """The nearest FACS intensity letter of an intensity (values past 1 are E)."""
    return min(INTENSITY, key=lambda k: abs(INTENSITY[k] - min(intensity, 1.0)))


@dataclass(frozen=True)
class Fit:
    """AU intensities fitted to a state, and what they leave unexplained."""

    intensities: dict[str, float]  # AU label -> intensity >= 0 (only AUs above the threshold)
    fitted: np.ndarray  # (66,) the linear sum of the fitted AUs
    residual: np.ndarray  # (66,) state - fitted, in FAP units
    relative: float  # |residual| / |state| in the fit's weighted norm (0 = exact, 1 = nothing explained)

    @property
    def code(self) -> str:
        """The fit as a FACS code, e.g. ``"6D+12E"`` (intensities past 1 are written E)."""
        return "+".join(f"{au[2:]}{letter(v)}" for au, v in self.intensities.items()) or "0"

    def worst(self) -> tuple[str, float]:
        """The FAP with the largest residual relative to its range, and that residual in FAP units."""
        i = int(np.argmax(np.abs(self.residual) * _basis()[2]))
        return faps.low_level()[i].name, float(self.residual[i])


@lru_cache(maxsize=1)
def _basis() -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    labels = tuple(k for k in table() if k not in MERGED_IN_FIT)
    A = np.stack([table()[k].values for k in labels], axis=1)  # (66, K)
    return labels, A, range_weights()  # FAPs weighted by their range: rotations do not outweigh lips


def _least_total(Aw: np.ndarray, x: np.ndarray, *, out: np.ndarray, use: np.ndarray) -> np.ndarray:
    """Among the non-negative intensities giving the same FAPs as ``x``, the ones with the least total.

    The table has antagonists (AU34/35, 38/39, 51/52, 53/54, 55/56, 61/62) and five lid AUs in three lid
    dimensions, so NNLS's answer is not unique there; FACS scores antagonists as alternatives
    (``51@52``), and the least total intensity never reports both.
    """
    from scipy.optimize import linprog

    res = linprog(np.ones(len(x)), A_eq=Aw, b_eq=Aw @ x, bounds=(0, None), method="highs")
    if res.status == 0:  # x itself is feasible, so this always succeeds in practice
        out[use] = np.maximum(res.x, 0.0)
    return out


def _solve(Aw: np.ndarray, bw: np.ndarray, use: np.ndarray) -> np.ndarray:
    from scipy.optimize import nnls

    x = np.zeros(Aw.shape[1])
    sub, _ = nnls(Aw[:, use], bw, maxiter=50 * Aw.shape[1])
    x[use] = sub
    return _least_total(Aw[:, use], x[use], out=x, use=use)


def fit(state, threshold: float = 0.005) -> Fit:
    """Fit non-negative AU intensities to a state (FacialState or 66 values) by NNLS.

    The model is the linear sum (no saturation); AU57/AU58 are identical to AU54/AU53 in the table
    and are reported as those. Intensities below ``threshold`` are dropped from ``intensities``.
    """
    b = np.asarray(getattr(state, "values", state), dtype=np.float64)
    if b.shape != (faps.N_FAPS,) or not np.all(np.isfinite(b)):
        raise FacsError(f"a state of 66 finite FAP values is needed, got shape {b.shape}")
    labels, A, w = _basis()
    Aw, bw = A * w[:, None], b * w
    # FACS scores these as alternatives (head left @ right, eyes up @ down, ...): never both
    pairs = [(labels.index(a), labels.index(c)) for a, c in ALTERNATIVES if a in labels and c in labels]
    x = without_alternatives(lambda use: _solve(Aw, bw, use), Aw, bw, pairs)
    fitted = A @ x
    res = b - fitted
    norm_b = float(np.linalg.norm(b * w))
    rel = float(np.linalg.norm(res * w) / norm_b) if norm_b > 0 else 0.0
    keep = {lab: float(v) for lab, v in zip(labels, x) if v >= threshold}
    return Fit(keep, fitted, res, rel)
