"""The Algebra of Facial Expressions: facial states and the paper's operators (sum, amplifier, overlapper).

A ``FacialState`` is an immutable vector of 66 integers (element i is FAP i+3). The operators:

* sum ``S +_v T = round(v*s + (1-v)*t)``, v in [0, 1] (``add``), and the n-ary ``blend``;
* amplifier ``w * S = round(w*s)`` for any real w (``amplify``; w = -1 is the paper's negation);
* overlapper ``S_{M1,p1} Ω T_{M2,p2}`` on masked, prioritised ``Layer`` s (``overlap``).

Rounding: every result is computed in float64 and rounded ONCE, half to even (IEEE 754's default,
``np.rint``, Python's ``round``). The rule is symmetric, round(-x) = -round(x), so negation commutes
with every operator, and it is unbiased. See docs/algebra.md for every law and how exactly it holds.

Each operator exists twice: a batched function on (N, 66) int arrays (``add_batch``, ``blend_batch``,
``amplify_batch``, ``overlap_batch``), and a thin FacialState wrapper over it. Results are checked
against a domain (``domains``) with an explicit policy: ``on_range="error"`` (default), "clip", "allow".
"""
from __future__ import annotations

import math
import numbers
import os
import threading
from collections.abc import Mapping, Sequence

import numpy as np

from . import domains, faps, masks
from .errors import AlgebraError, FacerenderError

N = faps.N_FAPS
_CHUNK = 2048  # rows per kernel step: the float buffers stay in the L2 cache
_OVERLAP_CHUNK = 512  # the overlap kernel keeps six buffers per step
_PARALLEL_ROWS = 32768  # from this many states on, the kernels split the rows across threads

__all__ = [
    "FacialState", "Layer", "add", "blend", "amplify", "overlap", "overlap_all", "negate",
    "add_batch", "blend_batch", "amplify_batch", "overlap_batch", "sum_weights", "reweight",
]


# --------------------------------------------------------------------------------------------------
# argument checking


def _real(x, what: str) -> float:
    """A finite real number (not a bool, not a string), or AlgebraError naming ``what``."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real):
        raise AlgebraError(f"{what} must be a real number, got {type(x).__name__} {x!r}")
    x = float(x)
    if not math.isfinite(x):
        raise AlgebraError(f"{what} must be finite, got {x!r}")
    return x


def _unit_weight(v, what: str) -> float:
    v = _real(v, what)
    if not 0.0 <= v <= 1.0:
        raise AlgebraError(f"{what} must lie in [0, 1], got {v!r}")
    return v


def _weights_array(v, n_rows: int, what: str) -> np.ndarray:
    """Per-row sum weights (n_rows,) in [0, 1]."""
    try:
        arr = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError):
        raise AlgebraError(f"{what} must be a number or an array of numbers, got {v!r}") from None
    if arr.shape != (n_rows,):
        raise AlgebraError(f"{what}: expected a number or {n_rows} weights (one per state), got shape {arr.shape}")
    bad = ~np.isfinite(arr) | (arr < 0) | (arr > 1)
    if bad.any():
        i = int(np.argmax(bad))
        raise AlgebraError(f"{what}, state {i}: weight {arr[i].item()!r} must be finite and lie in [0, 1]")
    return arr


def sum_weights(v):
    """The (weight of S, weight of T) pair used for ``S +_v T``: exactly complementary and swap-symmetric.

    1 - v is exact in float64 for v >= 0.5 (Sterbenz), so for v < 0.5 we take wt = fl(1 - v) and
    ws = 1 - wt. Then T +_{1-v} S uses the very same pair, and commutativity holds bit for bit.
    Works on a float or a float array.
    """
    wt = 1.0 - v
    ws = np.where(v >= 0.5, v, 1.0 - wt) if isinstance(v, np.ndarray) else (v if v >= 0.5 else 1.0 - wt)
    return ws, wt


def reweight(a: float, b: float) -> tuple[float, float]:
    """The weights (c, d) with (S +_a T) +_b U == S +_c (T +_d U) in exact arithmetic: c = ab, d = (1-a)b/(1-ab)."""
    a, b = _unit_weight(a, "a"), _unit_weight(b, "b")
    c = a * b
    d = (1.0 - a) * b / (1.0 - c) if c < 1.0 else 0.0
    return c, min(max(d, 0.0), 1.0)


def _policy(domain, on_range):
    return domains.get(domain), domains.policy(on_range)


def _batch(x, what: str) -> np.ndarray:
    """An operand as int64 (N, 66) or (66,) (broadcast over the batch)."""
    if isinstance(x, FacialState):
        return x.values
    return domains.as_int_array(x, what)


def _rows(arrays: Sequence[np.ndarray], what: str) -> int:
    n = {a.shape[0] for a in arrays if a.ndim == 2}
    if len(n) > 1:
        raise AlgebraError(f"{what}: batches of different lengths {sorted(n)}")
    return n.pop() if n else 1


def _chunk(a: np.ndarray, i: int, j: int) -> np.ndarray:
    return a[i:j] if a.ndim == 2 else a


def _out(out, n: int, what: str) -> np.ndarray:
    if out is None:
        return np.empty((n, N), dtype=np.int64)
    if not isinstance(out, np.ndarray) or out.shape != (n, N) or out.dtype != np.int64 or not out.flags.writeable:
        raise AlgebraError(f"{what}: out= must be a writeable int64 array of shape ({n}, {N})")
    return out


def _threads() -> int:
    """Worker threads for big batches: FACERENDER_THREADS, else min(2, CPUs); 1 disables."""
    env = os.environ.get("FACERENDER_THREADS", "").strip()
    if env:
        try:
            return max(1, int(env))
        except ValueError:
            raise AlgebraError(f"FACERENDER_THREADS must be a whole number, got {env!r}") from None
    return max(1, min(2, os.cpu_count() or 1))


def _run_rows(n: int, chunk: int, make_step) -> None:
    """Run ``step(i, j)`` over row chunks [i, j) of a batch of ``n`` rows.

    ``make_step()`` builds one step function with its own scratch buffers. Batches of at least
    ``_PARALLEL_ROWS`` rows are split into contiguous parts, one thread each (numpy releases the GIL
    inside ufuncs). Threads are started per call, never pooled, so a later fork stays safe. Each
    row is computed by the same operations either way, so results do not depend on the split; of
    several errors the one for the earliest rows is raised.
    """
    k = _threads() if n >= _PARALLEL_ROWS else 1
    bounds = [round(n * p / k) // chunk * chunk for p in range(k)] + [n]

    def run(part: int, errors: list) -> None:
        try:
            step = make_step()
            for i in range(bounds[part], bounds[part + 1], chunk):
                step(i, min(i + chunk, bounds[part + 1]))
        except BaseException as exc:  # re-raised in the calling thread, in row order
            errors[part] = exc

    errors: list = [None] * k
    workers = [threading.Thread(target=run, args=(p, errors), daemon=True) for p in range(1, k)]
    for w in workers:
        w.start()
    run(0, errors)
    for w in workers:
        w.join()
    for exc in errors:
        if exc is not None:
            raise exc


def _finish(buf: np.ndarray, dst: np.ndarray, dom, on_range: str, what: str, offset: int | None) -> None:
    """Round ``buf`` once (half to even) straight into the int64 ``dst`` and apply the domain policy there.

    Callers make sure the float values fit an int64 (sums and blends are convex combinations of int64
    operands; amplify checks its bound first), so the cast cannot wrap.
    """
    np.rint(buf, out=dst, casting="unsafe")
    domains.enforce(dst, dom, on_range, what, offset)


# --------------------------------------------------------------------------------------------------
# batched operators: (N, 66) int arrays in, (N, 66) int64 out, no Python loop over states


def add_batch(s, t, v=0.5, *, domain="standard", on_range="error", out=None) -> np.ndarray:
    """Sum ``S +_v T = round(v*s + (1-v)*t)`` of two batches (N, 66) (either may be one (66,) state).

    ``v`` is one weight in [0, 1] or one per state (N,). Computed in float64, rounded once half to
    even; the weight pair comes from ``sum_weights`` so that ``add(s, t, v) == add(t, s, 1 - v)``.
    """
    dom, on_range = _policy(domain, on_range)
    s, t = _batch(s, "add operand S"), _batch(t, "add operand T")
    n = _rows((s, t), "add")
    single = s.ndim == 1 and t.ndim == 1
    if not isinstance(v, str) and np.ndim(v) == 1:
        ws, wt = sum_weights(_weights_array(v, n, "add weight v"))
        ws, wt = ws[:, None], wt[:, None]
        per_row = True
    else:
        per_row = False
        ws, wt = sum_weights(_unit_weight(v, "add weight v"))
    res = _out(out, n, "add_batch")
    c = max(1, min(_CHUNK, n))

    def make_step():
        buf, tmp = np.empty((c, N)), np.empty((c, N))

        def step(i, j):
            b, u = buf[: j - i], tmp[: j - i]
            np.multiply(_chunk(s, i, j), _chunk(ws, i, j) if per_row else ws, out=b)
            np.multiply(_chunk(t, i, j), _chunk(wt, i, j) if per_row else wt, out=u)
            b += u
            _finish(b, res[i:j], dom, on_range, "add result", None if single else i)
        return step

    _run_rows(n, c, make_step)
    return res


def amplify_batch(s, w, *, domain="standard", on_range="error", out=None) -> np.ndarray:
    """Amplifier ``w * S = round(w*s)`` of a batch (N, 66) for any real w (w < 0 negates)."""
    dom, on_range = _policy(domain, on_range)
    w = _real(w, "amplify weight w")
    s = _batch(s, "amplify operand S")
    single = s.ndim == 1
    if single:
        s = s[None]
    n = s.shape[0]
    if abs(w) > 1.0 and n:  # the only operator whose result can outgrow its operand: guard the int64 cast
        top = max(abs(int(s.min())), abs(int(s.max())))
        if top * abs(w) >= 2.0**62:
            raise AlgebraError(f"amplify weight {w!r} times a value of {top} overflows a 64-bit integer")
    res = _out(out, n, "amplify_batch")
    c = max(1, min(_CHUNK, n))

    def make_step():
        buf = np.empty((c, N))

        def step(i, j):
            b = buf[: j - i]
            np.multiply(s[i:j], w, out=b)
            _finish(b, res[i:j], dom, on_range, "amplify result", None if single else i)
        return step

    _run_rows(n, c, make_step)
    return res


def _blend_terms(weights, k: int, what: str) -> list[tuple[float, list[int]]]:
    """Validate blend weights; group operands of equal weight, distinct weights ascending.

    Summing equal-weight operands in integers first and adding the groups in a fixed order makes the
    float result independent of the order in which the (state, weight) pairs are given.
    """
    try:
        w = [float(x) for x in weights]
    except (TypeError, ValueError):
        raise AlgebraError(f"{what}: weights must be real numbers, got {weights!r}") from None
    if any(isinstance(x, (bool, np.bool_, str)) for x in weights):
        raise AlgebraError(f"{what}: weights must be real numbers, got {list(weights)!r}")
    if len(w) != k:
        raise AlgebraError(f"{what}: {k} states but {len(w)} weights")
    if k == 0:
        raise AlgebraError(f"{what}: needs at least one state")
    for i, x in enumerate(w):
        if not math.isfinite(x) or x < 0:
            raise AlgebraError(f"{what}: weight {i} is {x!r}; weights must be finite and >= 0")
    total = math.fsum(w)
    if abs(total - 1.0) > 1e-9:
        raise AlgebraError(f"{what}: weights must sum to 1, they sum to {total!r}")
    groups: dict[float, list[int]] = {}
    for i, x in enumerate(w):
        if x > 0:
            groups.setdefault(x, []).append(i)
    return sorted(groups.items())


def blend_batch(states, weights, *, domain="standard", on_range="error", out=None) -> np.ndarray:
    """n-ary weighted sum ``round(sum_k w_k * s_k)`` of K batches (each (N, 66) or (66,)), weights >= 0 summing to 1.

    ``states`` is a sequence of K arrays or one (K, N, 66) array. Rounded once, half to even. The
    result does not depend on the order of the (state, weight) pairs.
    """
    dom, on_range = _policy(domain, on_range)
    ops = [_batch(x, f"blend operand {i}") for i, x in enumerate(states)]
    terms = _blend_terms(weights, len(ops), "blend")
    n = _rows(ops, "blend")
    single = all(x.ndim == 1 for x in ops)
    res = _out(out, n, "blend_batch")
    c = max(1, min(_CHUNK, n))

    def make_step():
        buf, tmp = np.empty((c, N)), np.empty((c, N))
        acc = np.empty((c, N), dtype=np.int64)

        def step(i, j):
            b, u, a = buf[: j - i], tmp[: j - i], acc[: j - i]
            b.fill(0.0)
            for w, members in terms:  # a few distinct weights, not states
                np.copyto(a, _chunk(ops[members[0]], i, j))
                for m in members[1:]:
                    a += _chunk(ops[m], i, j)
                np.copyto(u, a)
                u *= w
                b += u
            _finish(b, res[i:j], dom, on_range, "blend result", None if single else i)
        return step

    _run_rows(n, c, make_step)
    return res


def _priorities(p, n_rows: int | None, what: str) -> np.ndarray:
    """Priorities as int64, scalar, (66,) or (N, 66)."""
    if isinstance(p, (bool, np.bool_)):
        raise AlgebraError(f"{what} must be an integer or one integer per FAP, got {p!r}")
    arr = np.asarray(p)
    if arr.dtype.kind not in "iu":
        if arr.dtype.kind == "f" and np.all(np.isfinite(arr)) and np.all(arr == np.round(arr)):
            arr = arr.astype(np.int64)
        else:
            raise AlgebraError(f"{what} must be integers, got {arr.dtype} {p!r}")
    ok = arr.ndim == 0 or arr.shape == (N,) or (n_rows is not None and arr.shape == (n_rows, N))
    if not ok:
        raise AlgebraError(f"{what}: expected one integer, {N} (one per FAP) or ({n_rows}, {N}), got shape {arr.shape}")
    return arr.astype(np.int64, copy=False)


def _mask_array(m, n_rows: int | None, what: str) -> np.ndarray | None:
    if m is None:
        return None
    if isinstance(m, np.ndarray) and m.ndim == 2:
        if m.shape != (n_rows, N):
            raise masks.MaskError(f"{what}: expected ({n_rows}, {N}) masks, got shape {m.shape}")
        if m.dtype != bool:
            if m.dtype.kind not in "iuf" or not np.all((m == 0) | (m == 1)):
                raise masks.MaskError(f"{what}: mask entries must be 0 or 1")
            m = m == 1
        return m
    return masks.as_bits(m, what)


def _conflict_message(values_a, values_b, prio, rows, cols, what_a, what_b, batch: bool, offset: int = 0) -> str:
    names = []
    for r, i in list(zip(rows, cols))[:5]:
        f = faps.low_level()[int(i)]
        at = f"state {int(r) + offset}: " if batch else ""
        names.append(f"{at}FAP {f.number} {f.name} ({what_a} {int(values_a[r, i])}, "
                     f"{what_b} {int(values_b[r, i])}, both priority {int(prio[r, i])})")
    more = f" and {len(rows) - 5} more" if len(rows) > 5 else ""
    return ("overlap: both operands are non-zero with equal priority at " + "; ".join(names) + more +
            "; give one operand a higher priority or mask one of them out there")


def overlap_batch(a, b, mask_a=None, mask_b=None, prio_a=0, prio_b=0, *, names=("A", "B"),
                  return_priority=True, out=None):
    """Overlapper on batches: per FAP the non-zero masked operand wins; if both are non-zero, the higher priority.

    Returns ``(values, priority)``, both int64 (N, 66) (only ``values`` with ``return_priority=False``):
    ``priority`` is, per FAP, the priority of the operand the value came from (for FAPs zero in both:
    the larger of the two, which never matters). Masks are (66,) or (N, 66) 0/1, priorities scalar,
    (66,) or (N, 66). Equal priorities where both masked operands are non-zero raise ``AlgebraError``
    naming the state and the FAPs.
    """
    a, b = _batch(a, f"overlap operand {names[0]}"), _batch(b, f"overlap operand {names[1]}")
    n = _rows((a, b), "overlap")
    batch = a.ndim == 2 or b.ndim == 2
    ma = _mask_array(mask_a, n, f"overlap mask of {names[0]}")
    mb = _mask_array(mask_b, n, f"overlap mask of {names[1]}")
    pa = _priorities(prio_a, n, f"overlap priority of {names[0]}")
    pb = _priorities(prio_b, n, f"overlap priority of {names[1]}")
    per_row_prio = pa.ndim == 2 or pb.ndim == 2
    if not per_row_prio:  # one priority per FAP for every state: compare them once
        pa, pb = np.broadcast_to(pa, (N,)), np.broadcast_to(pb, (N,))
        gt_all, tie_cols = pa > pb, np.flatnonzero(pa == pb)
        pmax = np.maximum(pa, pb)
    values = _out(out, n, "overlap_batch")
    priority = np.empty((n, N), dtype=np.int64) if return_priority else None
    c = max(1, min(_OVERLAP_CHUNK, n))
    if not per_row_prio:
        dprio = pa - pb

    def make_step():
        buf_a, buf_b = np.empty((c, N), dtype=np.int64), np.empty((c, N), dtype=np.int64)
        nza_buf, nzb_buf = np.empty((c, N), dtype=bool), np.empty((c, N), dtype=bool)
        x_buf, y_buf = np.empty((c, N), dtype=bool), np.empty((c, N), dtype=bool)
        w_buf, d_buf = np.empty((c, N), dtype=np.int64), np.empty((c, N), dtype=np.int64)

        def step(i, j):
            k = j - i
            A, B = np.broadcast_to(_chunk(a, i, j), (k, N)), np.broadcast_to(_chunk(b, i, j), (k, N))
            if ma is not None:
                A = np.multiply(A, _chunk(ma, i, j), out=buf_a[:k])
            if mb is not None:
                B = np.multiply(B, _chunk(mb, i, j), out=buf_b[:k])
            nza, nzb = np.not_equal(A, 0, out=nza_buf[:k]), np.not_equal(B, 0, out=nzb_buf[:k])
            if per_row_prio:
                PA, PB = np.broadcast_to(_chunk(pa, i, j), (k, N)), np.broadcast_to(_chunk(pb, i, j), (k, N))
                gt = PA > PB
                tie = nza & nzb & (PA == PB)
                if tie.any():
                    rows, cols = np.nonzero(tie)
                    raise AlgebraError(_conflict_message(A, B, PA, rows, cols, names[0], names[1], batch, i))
            else:
                gt = gt_all
                if tie_cols.size:
                    tie = nza[:, tie_cols] & nzb[:, tie_cols]
                    if tie.any():
                        rows, cc = np.nonzero(tie)
                        cols = tie_cols[cc]
                        order = np.lexsort((cols, rows))
                        raise AlgebraError(_conflict_message(A, B, np.broadcast_to(pa, (k, N)), rows[order],
                                                             cols[order], names[0], names[1], batch, i))
            # A wins where it is present and B is not, or where A has the higher priority and B is
            # absent or both are present; for FAPs absent from both this picks the larger priority.
            x = np.greater(nza, nzb, out=x_buf[:k])  # A present, B absent
            y = np.greater_equal(nza, nzb, out=y_buf[:k])  # not (B present, A absent)
            np.logical_and(y, gt, out=y)
            a_wins = np.logical_or(x, y, out=x)
            # Select with bit masks, B + ((A - B) & m) with m = 0 or -1 (all bits): masked copies
            # (np.where, copyto where=) branch per element and are ~10x slower on irregular masks.
            m = w_buf[:k]
            np.copyto(m, a_wins)
            np.negative(m, out=m)
            d = np.subtract(A, B, out=d_buf[:k])
            np.bitwise_and(d, m, out=d)
            np.add(d, B, out=values[i:j])
            if return_priority:
                pdst = priority[i:j]
                if per_row_prio:
                    np.subtract(PA, PB, out=d)
                    np.bitwise_and(d, m, out=d)
                    np.add(d, PB, out=pdst)
                else:
                    np.bitwise_and(m, dprio, out=pdst)
                    np.add(pdst, pb, out=pdst)
        return step

    _run_rows(n, c, make_step)
    return (values, priority) if return_priority else values


# --------------------------------------------------------------------------------------------------
# FacialState


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.int64)  # own copy
    a.setflags(write=False)
    return a


class FacialState:
    """An immutable facial state: 66 integer FAP values (element i is FAP i+3), neutral = all zeros.

    ``FacialState(values)`` checks the values against ``domain`` (default: the standard's ranges)
    with the policy ``on_range`` ("error" by default).
    """

    __slots__ = ("_values", "_hash")

    def __init__(self, values, *, domain="standard", on_range="error"):
        if isinstance(values, FacialState):
            values = values.values
        elif isinstance(values, Mapping):
            raise AlgebraError("FacialState(values) takes 66 numbers; use FacialState.from_dict for a mapping")
        arr = domains.as_int_array(values, "facial state")
        if arr.ndim != 1:
            raise AlgebraError(f"facial state: expected {N} values, got a batch of shape {arr.shape}; "
                               f"use the *_batch functions for batches")
        arr = domains.check(arr, domain, on_range, "facial state")
        self._values = _frozen(arr)
        self._hash = None

    @classmethod
    def _trusted(cls, arr: np.ndarray) -> "FacialState":
        """Wrap an int64 (66,) array already checked by an operator (no second domain check)."""
        obj = object.__new__(cls)
        obj._values = _frozen(arr)
        obj._hash = None
        return obj

    @classmethod
    def neutral(cls) -> "FacialState":
        """The neutral face: every FAP zero (the identity of the overlapper)."""
        return cls._trusted(np.zeros(N, dtype=np.int64))

    @classmethod
    def from_dict(cls, mapping: Mapping, *, domain="standard", on_range="error") -> "FacialState":
        """A state from {FAP name or number: integer value}; FAPs not given are zero.

        Unknown FAPs raise ``FapError`` with "did you mean"; the same FAP given twice (e.g. by
        name and by number) or a non-integer value raises ``AlgebraError`` naming it.
        """
        if not isinstance(mapping, Mapping):
            raise AlgebraError(f"FacialState.from_dict needs a mapping of FAP -> value, got {type(mapping).__name__}")
        arr = np.zeros(N, dtype=np.int64)
        seen: dict[int, object] = {}
        for key, value in mapping.items():
            i = faps.index(key)
            f = faps.low_level()[i]
            if i in seen:
                raise AlgebraError(f"FAP {f.number} {f.name} is given twice ({seen[i]!r} and {key!r})")
            seen[i] = key
            arr[i] = _int_value(value, f"FAP {f.number} {f.name}")
        return cls(arr, domain=domain, on_range=on_range)

    from_faps = from_dict

    @classmethod
    def from_frame68(cls, frame, *, high_level="error", domain="standard", on_range="error") -> "FacialState":
        """A state from a full 68-FAP frame (FAP 1..68). FAPs 1 and 2 (high-level) must be zero unless
        ``high_level="ignore"``: a state cannot hold them and dropping them silently would be wrong."""
        try:
            arr = np.asarray(frame)
        except (TypeError, ValueError) as exc:
            raise AlgebraError(f"68-FAP frame: cannot read ({exc})") from None
        if arr.shape != (68,):
            raise AlgebraError(f"68-FAP frame: expected 68 values (FAP 1..68), got shape {arr.shape}")
        if high_level not in ("error", "ignore"):
            raise AlgebraError(f"high_level must be 'error' or 'ignore', got {high_level!r}")
        if high_level == "error":
            for k in (0, 1):
                if arr[k] != 0:
                    raise AlgebraError(f"68-FAP frame: FAP {k + 1} ({faps.get(k + 1).name}) is {arr[k].item()!r}; a facial "
                                       f"state holds only FAPs 3..68 (pass high_level='ignore' to drop it)")
        return cls(arr[2:], domain=domain, on_range=on_range)

    @property
    def values(self) -> np.ndarray:
        """The 66 values, a read-only int64 array (element i is FAP i+3)."""
        return self._values

    def to_dict(self) -> dict[str, int]:
        """{FAP name: value} for the non-zero FAPs, in state order."""
        names = faps.names()
        return {names[i]: int(self._values[i]) for i in np.flatnonzero(self._values)}

    def to_frame68(self) -> np.ndarray:
        """A writable int64 array of 68 values for FAP 1..68 (FAPs 1 and 2 zero)."""
        frame = np.zeros(68, dtype=np.int64)
        frame[2:] = self._values
        return frame

    def __getitem__(self, key) -> int:
        """The value of one FAP by name or number."""
        return int(self._values[faps.index(key)])

    def __eq__(self, other) -> bool:
        if not isinstance(other, FacialState):
            return NotImplemented
        return bool(np.array_equal(self._values, other._values))

    def __hash__(self) -> int:
        if self._hash is None:
            self._hash = hash(self._values.tobytes())
        return self._hash

    def __bool__(self) -> bool:
        """False for the neutral state."""
        return bool(self._values.any())

    def __repr__(self) -> str:
        items = self.to_dict()
        if not items:
            return "FacialState(neutral)"
        return "FacialState(" + ", ".join(f"{k}={v}" for k, v in items.items()) + ")"

    # Python operators: the amplifier reads naturally as w * S; negation is -S. numpy must not try to
    # broadcast over a state (np.array([2.0]) * S would make an object array): defer to our methods.
    __array_ufunc__ = None

    def __add__(self, other):
        raise AlgebraError("S + T has no meaning without a weight: use add(S, T, v) for the paper's S +_v T, "
                           "or blend([...], [...]) for a weighted mean")

    __radd__ = __sub__ = __rsub__ = __add__

    def __mul__(self, w) -> "FacialState":
        if isinstance(w, (FacialState, Layer)):
            return NotImplemented
        return amplify(self, w)

    __rmul__ = __mul__

    def __neg__(self) -> "FacialState":
        return amplify(self, -1)

    def __pos__(self) -> "FacialState":
        return self


def _int_value(value, what: str) -> int:
    """One FAP value from a mapping: an integer (or an integral float) that fits an int64."""
    if isinstance(value, (bool, np.bool_)):
        raise AlgebraError(f"{what}: value must be an integer, got {value!r}")
    if isinstance(value, numbers.Real) and not isinstance(value, numbers.Integral):
        if not (math.isfinite(value) and float(value).is_integer()):
            raise AlgebraError(f"{what}: value must be an integer, got {type(value).__name__} {value!r}")
    elif not isinstance(value, numbers.Integral):
        raise AlgebraError(f"{what}: value must be an integer, got {type(value).__name__} {value!r}")
    if abs(int(value)) >= 2**62:
        raise AlgebraError(f"{what}: value {int(value)} is too large for a FAP")
    return int(value)


def _state(x, what: str) -> FacialState:
    if isinstance(x, FacialState):
        return x
    if isinstance(x, Layer):
        raise AlgebraError(f"{what} is a Layer; use layer.state, or overlap() for layers")
    try:
        return FacialState(x, on_range="allow")
    except FacerenderError as exc:
        raise AlgebraError(f"{what}: {exc}") from None


# --------------------------------------------------------------------------------------------------
# FacialState operators: thin wrappers over the batch kernels


def add(s, t, v=0.5, *, domain="standard", on_range="error") -> FacialState:
    """The paper's sum ``S +_v T = round(v*s + (1-v)*t)``, v in [0, 1]; rounded once, half to even."""
    s, t = _state(s, "add operand S"), _state(t, "add operand T")
    return FacialState._trusted(add_batch(s.values, t.values, v, domain=domain, on_range=on_range)[0])


def blend(states, weights, *, domain="standard", on_range="error") -> FacialState:
    """n-ary weighted sum ``round(sum_k w_k s_k)``, weights >= 0 summing to 1; rounded once."""
    states = list(states)
    vals = [_state(x, f"blend operand {i}").values for i, x in enumerate(states)]
    return FacialState._trusted(blend_batch(vals, weights, domain=domain, on_range=on_range)[0])


def amplify(s, w, *, domain="standard", on_range="error"):
    """The amplifier ``w * S = round(w*s)`` for any real w; w = -1 is negation. A Layer stays a Layer
    (same mask and priorities)."""
    if isinstance(s, Layer):
        vals = amplify_batch(s.state.values, w, domain=domain, on_range=on_range)[0]
        return Layer._make(vals, s.priority, s.mask)
    s = _state(s, "amplify operand S")
    return FacialState._trusted(amplify_batch(s.values, w, domain=domain, on_range=on_range)[0])


def negate(s, *, domain="standard", on_range="error"):
    """``-S = (-1) * S``."""
    return amplify(s, -1, domain=domain, on_range=on_range)


class Layer:
    """An operand of the overlapper: a state seen through a mask, with a priority per FAP.

    ``Layer(state, mask=None, priority=0)``: ``mask`` is a ``masks.Mask``, a region name, or 66
    bools/0-1 (None = every FAP); FAPs outside the mask read as zero. ``priority`` is one integer or
    one per FAP. Two layers are equal when their states are equal and their priorities agree on
    every non-zero FAP (the priority of a zero FAP never affects an overlap).
    """

    __slots__ = ("_state", "_priority", "_mask")

    def __init__(self, state, mask=None, priority=0):
        st = _state(state, "layer state")
        bits = None if mask is None else masks.as_bits(mask, "layer mask")
        vals = st.values if bits is None else np.where(bits, st.values, 0)
        prio = np.broadcast_to(_priorities(priority, None, "layer priority"), (N,))
        self._state = st if bits is None else FacialState._trusted(vals)
        self._priority = _frozen(prio)
        self._mask = masks.Mask(np.ones(N, bool) if bits is None else bits,
                                mask.name if isinstance(mask, masks.Mask) else (mask if isinstance(mask, str) else None))

    @classmethod
    def _make(cls, values, priority, mask) -> "Layer":
        obj = object.__new__(cls)
        obj._state = FacialState._trusted(values)
        obj._priority = _frozen(priority)
        obj._mask = mask
        return obj

    @property
    def state(self) -> FacialState:
        """The masked (or overlapped) values."""
        return self._state

    @property
    def priority(self) -> np.ndarray:
        """Read-only int64 (66,): per FAP the priority of the operand its value came from."""
        return self._priority

    @property
    def mask(self) -> masks.Mask:
        """The FAPs this layer covers (the union of the operands' masks for an overlap result)."""
        return self._mask

    def _key(self):
        nz = self._state.values != 0
        return self._state.values.tobytes(), np.where(nz, self._priority, 0).tobytes()

    def __eq__(self, other) -> bool:
        if not isinstance(other, Layer):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    __array_ufunc__ = None  # numpy defers to the operators below

    def __mul__(self, w) -> "Layer":
        if isinstance(w, (FacialState, Layer)):
            return NotImplemented
        return amplify(self, w)

    __rmul__ = __mul__

    def __neg__(self) -> "Layer":
        return amplify(self, -1)

    def __repr__(self) -> str:
        nz = np.flatnonzero(self._state.values)
        prios = sorted({int(p) for p in self._priority[nz]})
        m = f", mask={self._mask.name}" if self._mask.name else ""
        return f"Layer({self._state!r}{m}, priority={prios[0] if len(prios) == 1 else prios})"


def _layer(x, what: str) -> Layer:
    if isinstance(x, Layer):
        return x
    if isinstance(x, FacialState):
        return Layer(x)
    raise AlgebraError(f"{what} must be a Layer or a FacialState, got {type(x).__name__}")


def overlap(a, b) -> Layer:
    """The overlapper ``A Ω B`` of two layers (a FacialState counts as an unmasked layer of priority 0).

    Per FAP: where only one masked operand is non-zero it wins; where both are, the higher priority
    wins; equal priorities there raise ``AlgebraError`` naming the FAPs. The result carries, per FAP,
    the priority it came from, so chains of overlaps are associative and commutative.
    """
    a, b = _layer(a, "overlap operand A"), _layer(b, "overlap operand B")
    vals, prio = overlap_batch(a.state.values, b.state.values, None, None, a.priority, b.priority)
    return Layer._make(vals[0], prio[0], masks.Mask(a.mask.bits | b.mask.bits))


def overlap_all(layers) -> Layer:
    """n-ary overlapper: per FAP the non-zero operand with the highest priority wins; an error only if
    that highest priority is shared by two non-zero operands (a tie that a higher layer overrides is
    fine). Equals any binary chain of ``overlap`` whenever that chain succeeds."""
    ls = [_layer(x, f"overlap operand {i}") for i, x in enumerate(layers)]
    if not ls:
        return Layer(FacialState.neutral())
    vals = np.stack([l.state.values for l in ls])
    prio = np.stack([l.priority for l in ls])
    nz = vals != 0
    eff = np.where(nz, prio, np.iinfo(np.int64).min)
    top = eff.max(axis=0)
    winners = nz & (eff == top)
    count = winners.sum(axis=0)
    if (count > 1).any():
        cols = np.flatnonzero(count > 1)
        parts = []
        for i in cols[:5]:
            f = faps.low_level()[int(i)]
            who = ", ".join(f"operand {k} = {int(vals[k, i])}" for k in np.flatnonzero(winners[:, i]))
            parts.append(f"FAP {f.number} {f.name} (priority {int(top[i])}: {who})")
        more = f" and {len(cols) - 5} more" if len(cols) > 5 else ""
        raise AlgebraError("overlap: operands are non-zero with equal top priority at " + "; ".join(parts) + more)
    k = np.argmax(winners, axis=0)
    any_nz = nz.any(axis=0)
    cols = np.arange(N)
    out_vals = np.where(any_nz, vals[k, cols], 0)
    out_prio = np.where(any_nz, prio[k, cols], prio.max(axis=0))
    union = np.logical_or.reduce([l.mask.bits for l in ls])
    return Layer._make(out_vals, out_prio, masks.Mask(union))
