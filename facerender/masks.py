"""Named regions of the face as 0/1 masks over the 66 FAPs, with union, intersection and complement.

The regions are data (``data/masks.csv``): each row selects FAPs by FAP group and side, plus an
explicit list of FAP names. ``get("mouth") | get("eyes")``, ``get("eyes") & get("left")`` and
``~get("head")`` build new masks.
"""
from __future__ import annotations

import csv
import difflib
from functools import lru_cache
from importlib import resources

import numpy as np

from . import faps
from .errors import AlgebraError, FacerenderError

SIDES = ("left", "right", "center")


class MaskError(AlgebraError):
    """A bad mask: wrong length, values other than 0/1, or an unknown region name."""


class Mask:
    """An immutable set of FAPs as 66 booleans (element i is FAP i+3), optionally with a name."""

    __slots__ = ("_bits", "name")

    def __init__(self, bits, name: str | None = None):
        self._bits = as_bits(bits, what=f"mask {name!r}" if name else "mask")
        self.name = name

    @classmethod
    def of(cls, keys, name: str | None = None) -> "Mask":
        """The mask holding exactly these FAPs (names or numbers)."""
        bits = np.zeros(faps.N_FAPS, dtype=bool)
        for k in keys:
            bits[faps.index(k)] = True
        return cls(bits, name)

    @property
    def bits(self) -> np.ndarray:
        """Read-only bool array (66,)."""
        return self._bits

    def faps(self) -> tuple[str, ...]:
        """Names of the FAPs in the mask, state order."""
        return tuple(n for n, b in zip(faps.names(), self._bits) if b)

    def __len__(self) -> int:
        return int(self._bits.sum())

    def __contains__(self, key) -> bool:
        return bool(self._bits[faps.index(key)])

    def _other(self, other) -> np.ndarray:
        return other._bits if isinstance(other, Mask) else as_bits(other, what="mask operand")

    def __or__(self, other) -> "Mask":
        return Mask(self._bits | self._other(other), _join(self, other, "|"))

    __ror__ = __or__

    def __and__(self, other) -> "Mask":
        return Mask(self._bits & self._other(other), _join(self, other, "&"))

    __rand__ = __and__

    def __sub__(self, other) -> "Mask":
        """The FAPs of this mask that are not in ``other``."""
        return Mask(self._bits & ~self._other(other), _join(self, other, "-"))

    def __invert__(self) -> "Mask":
        return Mask(~self._bits, f"~{self.name}" if self.name else None)

    def __eq__(self, other) -> bool:
        if not isinstance(other, Mask):
            return NotImplemented
        return bool(np.array_equal(self._bits, other._bits))

    def __hash__(self) -> int:
        return hash(self._bits.tobytes())

    def __array__(self, dtype=None, copy=None):
        return self._bits.astype(dtype) if dtype is not None else self._bits.copy()

    def __repr__(self) -> str:
        label = f"{self.name}: " if self.name else ""
        return f"Mask({label}{len(self)} FAPs)"


def _join(a: Mask, b, op: str) -> str | None:
    bn = b.name if isinstance(b, Mask) else None
    return f"({a.name} {op} {bn})" if a.name and bn else None


def as_bits(mask, what: str = "mask") -> np.ndarray:
    """A read-only bool array (66,) from a Mask, bools, or 0/1 numbers; ``MaskError`` otherwise."""
    if isinstance(mask, Mask):
        return mask.bits
    if isinstance(mask, str):
        return get(mask).bits
    try:
        arr = np.asarray(mask)
    except (TypeError, ValueError) as exc:
        raise MaskError(f"{what}: cannot read as a mask ({exc})") from None
    if arr.shape != (faps.N_FAPS,):
        raise MaskError(f"{what}: a mask needs {faps.N_FAPS} entries (FAPs {faps.FIRST_FAP}..{faps.LAST_FAP}), "
                        f"got shape {arr.shape}")
    if arr.dtype != bool:
        if arr.dtype.kind not in "iuf":
            raise MaskError(f"{what}: mask entries must be 0/1 or booleans, got {arr.dtype}")
        bad = ~((arr == 0) | (arr == 1))
        if bad.any():
            i = int(np.argmax(bad))
            f = faps.low_level()[i]
            raise MaskError(f"{what}: entry for FAP {f.number} {f.name} is {arr[i].item()!r}; mask entries must be 0 or 1")
        arr = arr == 1
    bits = np.array(arr, dtype=bool)
    bits.setflags(write=False)
    return bits


@lru_cache(maxsize=1)
def _regions() -> dict[str, tuple[Mask, str]]:
    """Read data/masks.csv: name -> (mask, description)."""
    table = faps.low_level()
    out: dict[str, tuple[Mask, str]] = {}
    with resources.files("facerender.data").joinpath("masks.csv").open(newline="") as fh:
        for line_no, r in enumerate(csv.DictReader(fh), start=2):
            try:
                groups = r["groups"].split()
                sides = r["sides"].split()
                if any(s not in SIDES + ("*",) for s in sides):
                    raise ValueError(f"unknown side in {r['sides']!r}")
                want_groups = None if groups == ["*"] else {int(g) for g in groups}
                want_sides = None if sides == ["*"] else set(sides)
                bits = np.array([
                    bool(groups) and (want_groups is None or f.group in want_groups)
                    and (want_sides is None or f.side in want_sides)
                    for f in table
                ])
                for key in r["faps"].split():
                    bits[faps.index(key)] = True
                name = r["name"].strip()
                if not name or name in out:
                    raise ValueError(f"empty or repeated region name {name!r}")
                out[name] = (Mask(bits, name), r["description"])
            except (KeyError, ValueError, FacerenderError) as exc:
                raise MaskError(f"masks.csv line {line_no}: {exc}") from None
    return out


def get(name: str) -> Mask:
    """The named region (see ``names()``); an unknown name raises ``MaskError`` with "did you mean"."""
    regions = _regions()
    key = str(name).strip().lower()
    if key in regions:
        return regions[key][0]
    close = difflib.get_close_matches(key, list(regions), n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    raise MaskError(f"unknown mask {name!r}{hint} (known: {', '.join(regions)})")


def names() -> tuple[str, ...]:
    """Names of the built-in regions, in data-file order."""
    return tuple(_regions())


def describe(name: str) -> str:
    """One line saying what the named region covers."""
    get(name)
    return _regions()[str(name).strip().lower()][1]

