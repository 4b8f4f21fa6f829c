"""Domains of facial states (standard, cartoon-like, human-like) and the policy for values outside them.

A domain is a box: per FAP an integer interval ``[lo, hi]``. The standard domain is the MPEG-4 range
of each FAP (``faps.std_range()``, unidirectional FAPs start at 0). The cartoon-like and human-like
domains are narrower boxes read from ``data/domains.csv``, each limit with its rationale.

A result outside the chosen domain is handled by an explicit policy, never silently:
``"error"`` (the default) raises ``DomainError`` naming the operand, the FAP, the value and the range;
``"clip"`` clamps into the box; ``"allow"`` keeps the value as it is.
"""
from __future__ import annotations

import csv
import difflib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from . import faps
from .errors import AlgebraError, DomainError

POLICIES = ("error", "clip", "allow")
DOMAIN_NAMES = ("standard", "cartoon", "human")
# Largest magnitude a result may have under on_range="allow": it must still fit an int64.
_INT_LIMIT = float(2**62)


@dataclass(frozen=True, eq=False)
class Domain:
    """A box of allowed FAP values: ``lo[i] <= value[i] <= hi[i]`` for FAP i+3, with the reason per FAP."""

    name: str
    description: str
    lo: np.ndarray  # int64 (66,), read-only
    hi: np.ndarray  # int64 (66,), read-only
    rationale: tuple[str, ...]  # one line per FAP, state order

    def contains(self, values) -> np.ndarray | bool:
        """True where a state (66,) or each row of a batch (N, 66) lies inside the box."""
        v = np.asarray(values)
        inside = (v >= self.lo) & (v <= self.hi)
        return bool(inside.all()) if v.ndim == 1 else inside.all(axis=-1)

    def __repr__(self) -> str:
        return f"Domain({self.name!r})"


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.int64)
    a.setflags(write=False)
    return a


@lru_cache(maxsize=1)
def _standard() -> Domain:
    lo, hi = faps.std_range()
    why = tuple(
        f"MPEG-4 range {f.std_min}..{f.std_max}" + ("" if f.bidirectional else " (unidirectional: >= 0)")
        for f in faps.low_level()
    )
    return Domain("standard", "every FAP within the MPEG-4 standard's range (unidirectional FAPs >= 0)",
                  _frozen(lo), _frozen(hi), why)


_DESCRIPTIONS = {
    "cartoon": "exaggerated but intact faces: wide mouth and brow motion, eyes may pop, "
               "no rotation past a profile view, nothing that turns the face inside out",
    "human": "what a real adult face can do: muscle-driven ranges measured in mm or degrees "
             "on a typical face, converted to FAPU",
}


@lru_cache(maxsize=1)
def _from_csv() -> dict[str, Domain]:
    """Read the cartoon and human boxes from data/domains.csv and check them against the standard range."""
    std = _standard()
    names = faps.names()
    cols = {"cartoon": ([], []), "human": ([], [])}
    why: list[str] = []
    with resources.files("facerender.data").joinpath("domains.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if [r.get("name") for r in rows] != list(names):
        raise DomainError("domains.csv must list FAPs 3..68 by name in state order")
    for line_no, (i, r) in zip(range(2, 2 + len(rows)), enumerate(rows)):
        try:
            for d in cols:
                lo, hi = int(r[f"{d}_min"]), int(r[f"{d}_max"])
                if not (std.lo[i] <= lo <= hi <= std.hi[i]):
                    raise ValueError(f"{d} range {lo}..{hi} is not inside the standard range "
                                     f"{std.lo[i]}..{std.hi[i]}")
                cols[d][0].append(lo)
                cols[d][1].append(hi)
            why.append(r["rationale"])
        except (KeyError, ValueError) as exc:
            raise DomainError(f"domains.csv line {line_no} ({r.get('name')}): {exc}") from None
    return {d: Domain(d, _DESCRIPTIONS[d], _frozen(lo), _frozen(hi), tuple(why)) for d, (lo, hi) in cols.items()}


def get(domain: str | Domain = "standard") -> Domain:
    """The domain called ``domain`` ("standard", "cartoon" or "human"); a Domain is returned as is."""
    if isinstance(domain, Domain):
        return domain
    if domain == "standard":
        return _standard()
    if domain in ("cartoon", "human"):
        return _from_csv()[domain]
    close = difflib.get_close_matches(str(domain), DOMAIN_NAMES, n=1, cutoff=0.5)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise DomainError(f"unknown domain {domain!r}: choose one of {', '.join(DOMAIN_NAMES)}{hint}")


def names() -> tuple[str, ...]:
    """Names of the built-in domains."""
    return DOMAIN_NAMES


def policy(on_range: str) -> str:
    """Validate an out-of-range policy name."""
    if on_range not in POLICIES:
        raise DomainError(f"unknown on_range policy {on_range!r}: choose one of {', '.join(POLICIES)}")
    return on_range


def _describe(dom: Domain, values: np.ndarray, what: str, row_offset: int | None) -> str:
    """The message for the first out-of-domain value in ``values`` (66,) or (N, 66)."""
    v = values.reshape(-1, faps.N_FAPS)
    bad = (v < dom.lo) | (v > dom.hi)
    rows, cols = np.nonzero(bad)
    r, i = int(rows[0]), int(cols[0])
    f = faps.low_level()[i]
    value = v[r, i]
    value_text = f"{int(value)}" if np.issubdtype(v.dtype, np.integer) or abs(value) < 1e18 else f"{value:g}"
    where = f"{what}, state {row_offset + r}" if values.ndim == 2 and row_offset is not None else what
    uni = "" if f.bidirectional else f" ({f.name} is unidirectional: only values >= 0)"
    more = ""
    if len(rows) > 1:
        more = f" (and {len(rows) - 1} more value{'s' if len(rows) > 2 else ''} outside"
        if values.ndim == 2 and row_offset is not None:
            more += f" in states {row_offset}..{row_offset + len(v) - 1}"
        more += ")"
    return (f"{where}: FAP {f.number} {f.name} = {value_text} is outside the {dom.name} domain "
            f"[{int(dom.lo[i])}, {int(dom.hi[i])}]{uni}{more}; pass on_range='clip' (--on-range clip) to clamp it "
            f"or on_range='allow' (--on-range allow) to keep it")


_FOLD = 8  # rows folded into one reduction row: a 528-wide inner loop instead of 66-wide is ~2.5x faster


def _column_min_max(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-FAP min and max of a C-contiguous (N, 66) array, without temporaries the size of the input."""
    n = values.shape[0]
    k = n - n % _FOLD
    parts_min, parts_max = [], []
    if k and values.flags.c_contiguous:
        folded = values[:k].reshape(k // _FOLD, _FOLD * values.shape[1])
        parts_min.append(folded.min(axis=0).reshape(_FOLD, -1).min(axis=0))
        parts_max.append(folded.max(axis=0).reshape(_FOLD, -1).max(axis=0))
    else:
        k = 0
    if k < n:
        parts_min.append(values[k:].min(axis=0))
        parts_max.append(values[k:].max(axis=0))
    return np.minimum.reduce(parts_min), np.maximum.reduce(parts_max)


def enforce(values: np.ndarray, dom: Domain, on_range: str, what: str, row_offset: int | None = 0) -> None:
    """Apply the policy to ``values`` (66,) or (N, 66), float or int, IN PLACE (clip writes into it).

    ``row_offset`` is the batch index of the first row, for the message; None for a single state.
    The hot-path helper of the algebra: uses column-wise min/max reductions (no boolean temporaries)
    and only builds a message when something is outside.
    """
    if values.size == 0:
        return
    if on_range == "allow":
        return
    if on_range == "clip":
        np.clip(values, dom.lo, dom.hi, out=values)
        return
    if values.ndim == 1:
        outside = bool(((values < dom.lo) | (values > dom.hi)).any())
    else:
        cmin, cmax = _column_min_max(values)
        outside = bool((cmin < dom.lo).any() or (cmax > dom.hi).any())
    if outside:
        raise DomainError(_describe(dom, values, what, row_offset))


def as_int_array(values, what: str = "value") -> np.ndarray:
    """``values`` as an int64 array of shape (66,) or (N, 66); integral floats are accepted.

    Raises ``AlgebraError`` naming ``what`` and the first offending FAP for a wrong shape, a
    non-numeric or boolean array, NaN/inf or a non-integer value. Int64 input is not copied.
    """
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError) as exc:
        raise AlgebraError(f"{what}: cannot read FAP values ({exc})") from None
    if arr.ndim not in (1, 2) or arr.shape[-1] != faps.N_FAPS:
        raise AlgebraError(f"{what}: expected {faps.N_FAPS} FAP values (FAPs {faps.FIRST_FAP}..{faps.LAST_FAP}) "
                           f"or an (N, {faps.N_FAPS}) batch, got shape {arr.shape}")
    if arr.dtype.kind in "iu":
        if arr.dtype == np.uint64 and arr.size and arr.max() >= 2**63:
            raise AlgebraError(f"{what}: a value ({arr.max()}) does not fit a 64-bit signed integer")
        return arr if arr.dtype == np.int64 else arr.astype(np.int64)
    if arr.dtype.kind != "f":
        raise AlgebraError(f"{what}: FAP values must be integers, got {arr.dtype} values")
    bad = ~np.isfinite(arr) | (arr != np.round(arr)) | (np.abs(arr) > _INT_LIMIT)
    if bad.any():
        idx = np.argwhere(bad)[0]
        f = faps.low_level()[int(idx[-1])]
        where = f"{what}, state {int(idx[0])}" if arr.ndim == 2 else what
        raise AlgebraError(f"{where}: FAP {f.number} {f.name} = {arr[tuple(idx)].item()!r} is not an integer")
    return arr.astype(np.int64)


def check(values, domain: str | Domain = "standard", on_range: str = "error", what: str = "value") -> np.ndarray:
    """Return ``values`` (66,) or (N, 66) as int64 after applying the policy for the chosen domain.

    ``what`` names the operand in the error message, e.g. ``"add result"``. With ``"clip"`` a clamped
    copy is returned; the input is never modified.
    """
    dom = get(domain)
    policy(on_range)
    arr = as_int_array(values, what)
    if on_range == "clip":
        arr = arr.copy()
    enforce(arr, dom, on_range, what)
    return arr
