"""The laws of the algebra, as property tests (hypothesis), each with a proof that it can fail.

Every law is a predicate ``law_*(ops, ...) -> bool`` over an operator set ``ops``. The property tests
run it with facerender's operators (``REAL``) on generated states; the meta-tests at the end run the
same predicate with a deliberately wrong operator set on a concrete counterexample and check that it
fails. Where a law holds only in a corrected form (re-weighted, or up to rounding), the corrected form
is a property test and the uncorrected form is a test that exhibits a concrete counterexample.
docs/algebra.md tabulates all of this.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from facerender import domains, faps, masks
from facerender.algebra import (FacialState, Layer, add_batch, amplify_batch, blend_batch, overlap, overlap_all,
                                reweight)
from facerender.errors import AlgebraError

N = faps.N_FAPS
# Applied to each property test (not as a global profile, which would change other modules' tests).
law = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
ZERO = np.zeros(N, dtype=np.int64)


# ------------------------------------------------------------------ operator sets

@dataclass(frozen=True)
class Ops:
    add: Callable  # (s, t, v) -> (66,) int
    amplify: Callable  # (s, w) -> (66,) int
    blend: Callable  # (states, weights) -> (66,) int
    overlap: Callable  # (layer, layer) -> Layer   (Layer: .state.values, .priority)


def _layer_amplify(layer, w, amp):
    return Layer(FacialState(amp(layer.state.values, w), on_range="allow"), None, layer.priority)


REAL = Ops(
    add=lambda s, t, v: add_batch(s, t, v, on_range="allow")[0],
    amplify=lambda s, w: amplify_batch(s, w, on_range="allow")[0],
    blend=lambda states, w: blend_batch(states, w, on_range="allow")[0],
    overlap=overlap,
)


def amp_layer(ops, layer, w):
    return _layer_amplify(layer, w, ops.amplify)


# ------------------------------------------------------------------ strategies


def _seeded(make):
    """A strategy of arrays built by numpy from a drawn seed: fast for 66-element states."""
    return st.integers(0, 2**32 - 1).map(lambda seed: make(np.random.default_rng(seed)))


def states(domain="standard"):
    """States inside ``domain``: a mix of zeros, small values (ties, overlaps) and the full range."""
    d = domains.get(domain)

    def make(zero_p, small_p):
        def build(r):
            full = r.integers(d.lo, d.hi + 1)
            small = np.clip(r.integers(-3, 4, N), d.lo, d.hi)
            pick = r.random(N)
            return np.where(pick < zero_p, 0, np.where(pick < zero_p + small_p, small, full)).astype(np.int64)
        return _seeded(build)

    return st.one_of(st.just(np.zeros(N, dtype=np.int64)),
                     *[make(z, m) for z in (0.0, 0.5, 0.9) for m in (0.0, 0.5)])


def sparse_states():
    def build(r):
        v = np.where(r.random(N) < 0.5, r.integers(-3, 4, N), r.integers(1, 1000, N))
        return np.where(r.random(N) < 0.6, 0, v).astype(np.int64)
    return _seeded(build)


unit = st.one_of(st.sampled_from([0.0, 0.125, 0.25, 0.5, 0.75, 1.0, 0.1, 0.3, 1 / 3]), st.floats(0, 1))
reals = st.one_of(st.sampled_from([-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0, 3.0]), st.floats(-4, 4))
priority = st.one_of(st.integers(0, 3), _seeded(lambda r: r.integers(0, 4, N)))
mask = st.one_of(st.none(), st.sampled_from(masks.names()).map(masks.get), _seeded(lambda r: r.random(N) < 0.5))


@st.composite
def layers(draw, state=sparse_states()):
    s = FacialState(draw(state), on_range="allow")
    return Layer(s, draw(mask), draw(priority))


@st.composite
def distinct_priority_layers(draw, k):
    """k layers with k distinct scalar priorities: no overlap of them can conflict."""
    prios = draw(st.permutations(range(k)))
    return [Layer(FacialState(draw(sparse_states()), on_range="allow"), draw(mask), p) for p in prios]


@st.composite
def per_fap_distinct_layers(draw, k):
    """k layers whose priorities differ at every FAP but in a different order per FAP: the case that
    needs the per-FAP priority record of an overlap result."""
    order = draw(_seeded(lambda r: np.argsort(r.random((k, N)), axis=0)))
    return [Layer(FacialState(draw(sparse_states()), on_range="allow"), draw(mask), order[i]) for i in range(k)]


def eq(a, b) -> bool:
    return bool(np.array_equal(a, b))


def maxdiff(a, b) -> int:
    return int(np.max(np.abs(np.asarray(a, dtype=np.int64) - np.asarray(b, dtype=np.int64))))


def attempt(fn):
    """(result, None) or (None, error) for an operation that may raise AlgebraError (equal priorities)."""
    try:
        return fn(), None
    except AlgebraError as exc:
        return None, exc


# ------------------------------------------------------------------ the laws as predicates

def law_sum_closed(ops, dom, s, t, v):
    return domains.get(dom).contains(ops.add(s, t, v))


def law_sum_commutative(ops, s, t, v):  # S +_v T = T +_{1-v} S
    return eq(ops.add(s, t, v), ops.add(t, s, 1.0 - v))


def law_sum_commutative_uncorrected(ops, s, t, v):  # S +_v T = T +_v S  (false)
    return eq(ops.add(s, t, v), ops.add(t, s, v))


def law_sum_idempotent(ops, s, v):  # S +_v S = S
    return eq(ops.add(s, s, v), s)


def law_sum_between(ops, s, t, v):  # min(s, t) <= S +_v T <= max(s, t), per FAP
    r = ops.add(s, t, v)
    return bool(((np.minimum(s, t) <= r) & (r <= np.maximum(s, t))).all())


def law_sum_identities(ops, s, t):  # S +_1 T = S, S +_0 T = T
    return eq(ops.add(s, t, 1.0), s) and eq(ops.add(s, t, 0.0), t)


def _assoc_sides(ops, s, t, u, a, b):
    c, d = reweight(a, b)
    return ops.add(ops.add(s, t, a), u, b), ops.add(s, ops.add(t, u, d), c)


def law_sum_associative_reweighted(ops, s, t, u, a, b, tol=1):  # (S +_a T) +_b U = S +_ab (T +_d U) (+-1)
    left, right = _assoc_sides(ops, s, t, u, a, b)
    return maxdiff(left, right) <= tol


def law_sum_associative_uncorrected(ops, s, t, u, a, b):  # (S +_a T) +_b U = S +_a (T +_b U)  (false)
    return eq(ops.add(ops.add(s, t, a), u, b), ops.add(s, ops.add(t, u, b), a))


def law_sum_chain_is_blend(ops, s, t, u, a, b):  # both groupings are within 1 of the 3-way blend
    left, right = _assoc_sides(ops, s, t, u, a, b)
    exact = ops.blend([s, t, u], [a * b, (1 - a) * b, 1 - b]) if abs(a * b + (1 - a) * b + (1 - b) - 1) < 1e-12 else left
    return maxdiff(left, exact) <= 1 and maxdiff(right, exact) <= 1


def law_sum_with_neutral_is_amplify(ops, s, v):  # S +_v 0 = v * S
    return eq(ops.add(s, ZERO, v), ops.amplify(s, v))


def law_amp_closed(ops, dom, s, w):
    return domains.get(dom).contains(ops.amplify(s, w))


def law_amp_identities(ops, s):  # 1 S = S, 0 S = 0
    return eq(ops.amplify(s, 1.0), s) and eq(ops.amplify(s, 0.0), ZERO)


def law_amp_odd(ops, s, w):  # (-w) S = -(w S): the tie rule is symmetric
    return eq(ops.amplify(s, -w), -ops.amplify(s, w))


def law_negation_involution(ops, s):  # -(-S) = S
    return eq(ops.amplify(ops.amplify(s, -1.0), -1.0), s)


def law_negation_inverse(ops, s):  # S +_1/2 (-S) = 0
    return eq(ops.add(s, ops.amplify(s, -1.0), 0.5), ZERO)


def law_amp_compose(ops, s, w1, w2, tol=None):  # w1 (w2 S) = (w1 w2) S, up to |w1|/2 + 1
    # left: the inner rounding (<= 1/2) scaled by w1, plus the outer (1/2); right: one rounding (1/2)
    bound = abs(w1) / 2 + 1 if tol is None else tol
    return maxdiff(ops.amplify(ops.amplify(s, w2), w1), ops.amplify(s, w1 * w2)) <= bound


def law_amp_over_sum(ops, s, t, v, w, tol=None):  # w (S +_v T) = (w S) +_v (w T), up to |w|/2 + 3/2
    # left: the inner rounding (<= 1/2) is scaled by w, plus the outer (1/2); right: two roundings (1/2 + 1/2)
    bound = abs(w) / 2 + 1.5 if tol is None else tol
    return maxdiff(ops.amplify(ops.add(s, t, v), w), ops.add(ops.amplify(s, w), ops.amplify(t, w), v)) <= bound


def law_amp_over_overlap(ops, a, b, w):  # w (A Ω B) = (w A) Ω (w B)
    left = amp_layer(ops, ops.overlap(a, b), w)
    right = ops.overlap(amp_layer(ops, a, w), amp_layer(ops, b, w))
    return left == right


def law_overlap_closed(ops, dom, a, b):
    return domains.get(dom).contains(ops.overlap(a, b).state.values)


def law_overlap_commutative(ops, a, b):  # A Ω B = B Ω A, and both fail together
    (ab, e1), (ba, e2) = attempt(lambda: ops.overlap(a, b)), attempt(lambda: ops.overlap(b, a))
    return (e1 is None) == (e2 is None) and (e1 is not None or ab == ba)


def law_overlap_associative(ops, a, b, c):  # (A Ω B) Ω C = A Ω (B Ω C) whenever both are defined
    (l, e1), (r, e2) = attempt(lambda: ops.overlap(ops.overlap(a, b), c)), attempt(lambda: ops.overlap(a, ops.overlap(b, c)))
    return e1 is not None or e2 is not None or l == r


def law_overlap_identity(ops, a, p):  # 0 Ω A = A Ω 0 = A, any priority of the neutral operand
    z = Layer(FacialState.neutral(), None, p)
    return ops.overlap(z, a) == a and ops.overlap(a, z) == a


def law_overlap_splice(ops, s, t, m, p):  # S_{M,p} Ω T_{~M,p} = S on M, T elsewhere (never a conflict)
    r = ops.overlap(Layer(FacialState(s, on_range="allow"), m, p), Layer(FacialState(t, on_range="allow"), ~m, p))
    return eq(r.state.values, np.where(m.bits, s, t))


def law_overlap_dominant_distributes_over_sum(ops, a, b, c, v):
    """A Ω (B +_v C) = (A Ω B) +_v (A Ω C), B +_v C taking B's priority (values compared).

    Holds when A's priority is above B's and C's; fails in general."""
    bc = ops.add(b.state.values, c.state.values, v)
    left = ops.overlap(a, Layer(FacialState(bc, on_range="allow"), None, b.priority)).state.values
    right = ops.add(ops.overlap(a, b).state.values, ops.overlap(a, c).state.values, v)
    return eq(left, right)


def law_blend_permutation(ops, sts, ws, perm):
    return eq(ops.blend(sts, ws), ops.blend([sts[i] for i in perm], [ws[i] for i in perm]))


def law_blend_between(ops, sts, ws):
    r = ops.blend(sts, ws)
    stack = np.stack(sts)
    return bool(((stack.min(axis=0) <= r) & (r <= stack.max(axis=0))).all())


def law_blend_two_is_add(ops, s, t, v):
    return eq(ops.blend([s, t], [v, 1.0 - v]), ops.add(s, t, v))


# ------------------------------------------------------------------ property tests: the sum

@pytest.mark.parametrize("dom", domains.names())
@law
@given(data=st.data(), v=unit)
def test_sum_closed_on_each_domain(dom, data, v):
    assert law_sum_closed(REAL, dom, data.draw(states(dom)), data.draw(states(dom)), v)


@law
@given(s=states(), t=states(), v=unit)
def test_sum_commutative_with_complementary_weight_exactly(s, t, v):
    assert law_sum_commutative(REAL, s, t, v)


@law
@given(s=states(), v=unit)
def test_sum_idempotent_exactly(s, v):
    assert law_sum_idempotent(REAL, s, v)


@law
@given(s=states(), t=states(), v=unit)
def test_sum_between_operands_exactly(s, t, v):
    assert law_sum_between(REAL, s, t, v)


@law
@given(s=states(), t=states())
def test_sum_identities_exactly(s, t):
    assert law_sum_identities(REAL, s, t)


@law
@given(s=states(), t=states(), u=states(), a=unit, b=unit)
def test_sum_associative_after_reweighting_up_to_one(s, t, u, a, b):
    assert law_sum_associative_reweighted(REAL, s, t, u, a, b)
    assert law_sum_chain_is_blend(REAL, s, t, u, a, b)


def test_sum_reweighted_associativity_is_not_exact():
    """Counterexample: the two groupings round at different places, so they can differ by 1."""
    s, t, u = np.full(N, -3), np.full(N, -2), np.zeros(N, dtype=np.int64)
    assert not law_sum_associative_reweighted(REAL, s, t, u, 0.5, 0.5, tol=0)
    assert law_sum_associative_reweighted(REAL, s, t, u, 0.5, 0.5, tol=1)
    left, right = _assoc_sides(REAL, s, t, u, 0.5, 0.5)
    assert (left[0], right[0]) == (-1, -2)  # (-2.5 -> -2, then -1) vs (-2/3 -> -1, then -1.5 -> -2)


def test_sum_not_associative_without_reweighting():
    """Counterexample: (S +_1/2 T) +_1/2 U weighs S by 1/4, S +_1/2 (T +_1/2 U) weighs it by 1/2."""
    s, t, u = np.full(N, 100), ZERO, ZERO
    assert not law_sum_associative_uncorrected(REAL, s, t, u, 0.5, 0.5)
    assert REAL.add(REAL.add(s, t, 0.5), u, 0.5)[0] == 25 and REAL.add(s, REAL.add(t, u, 0.5), 0.5)[0] == 50


def test_sum_not_commutative_with_the_same_weight():
    s, t = np.full(N, 4), ZERO
    assert not law_sum_commutative_uncorrected(REAL, s, t, 0.25)  # 1 vs 3


@law
@given(s=states(), v=st.floats(0.5, 1))
def test_sum_with_neutral_is_amplify_for_v_at_least_half(s, v):
    assert law_sum_with_neutral_is_amplify(REAL, s, v)


@law
@given(s=states(), v=unit)
def test_sum_with_neutral_is_amplify_up_to_one(s, v):
    assert maxdiff(REAL.add(s, ZERO, v), REAL.amplify(s, v)) <= 1


def test_sum_with_neutral_differs_from_amplify_at_a_tie_below_half():
    """For v < 1/2 the sum's weight is 1 - fl(1 - v) (one ulp off v) to keep commutativity exact."""
    s = np.full(N, 15)
    assert not law_sum_with_neutral_is_amplify(REAL, s, 0.1)
    assert (REAL.add(s, ZERO, 0.1)[0], REAL.amplify(s, 0.1)[0]) == (1, 2)


# ------------------------------------------------------------------ property tests: the amplifier

@pytest.mark.parametrize("dom", domains.names())
@law
@given(data=st.data(), w=st.one_of(st.sampled_from([0.0, 0.5, 1.0]), st.floats(0, 1)))
def test_amplify_closed_for_weights_in_unit_interval(dom, data, w):
    assert law_amp_closed(REAL, dom, data.draw(states(dom)), w)


@pytest.mark.parametrize("dom", domains.names())
def test_amplify_not_closed_for_negative_or_large_weights(dom):
    d = domains.get(dom)
    jaw = np.zeros(N, dtype=np.int64)
    jaw[0] = 100
    assert not law_amp_closed(REAL, dom, jaw, -1.0)  # open_jaw is unidirectional
    top = d.hi.copy()
    assert not law_amp_closed(REAL, dom, top, 2.0)


@law
@given(s=states())
def test_amplify_identities_exactly(s):
    assert law_amp_identities(REAL, s)


@law
@given(s=states(), w=reals)
def test_amplify_is_odd_exactly(s, w):
    assert law_amp_odd(REAL, s, w)


@law
@given(s=states())
def test_negation_involution_and_inverse_exactly(s):
    assert law_negation_involution(REAL, s)
    assert law_negation_inverse(REAL, s)


@law
@given(s=states(), w1=reals, w2=reals)
def test_amplify_composes_up_to_rounding(s, w1, w2):
    assert law_amp_compose(REAL, s, w1, w2)
    assert law_amp_compose(REAL, s, -1.0, w2, tol=0)  # exact when the outer weight is -1
    assert law_amp_compose(REAL, s, w1, -1.0, tol=0)  # or the inner one


def test_amplify_composition_is_not_exact():
    s = np.full(N, 1)
    assert not law_amp_compose(REAL, s, 2.0, 0.5, tol=0)  # 2 * round(0.5) = 0, round(1.0) = 1


@law
@given(s=states(), t=states(), v=unit, w=reals)
def test_amplify_distributes_over_sum_up_to_rounding(s, t, v, w):
    assert law_amp_over_sum(REAL, s, t, v, w)
    assert law_amp_over_sum(REAL, s, t, v, -1.0, tol=0)  # negation distributes exactly


def test_amplify_over_sum_is_not_exact():
    s, t = np.full(N, 1), ZERO
    assert not law_amp_over_sum(REAL, s, t, 0.5, 2.0, tol=0)  # 2 * round(0.5) = 0 vs round(0.5 * 2) = 1


@law
@given(data=st.data(), w=st.one_of(st.sampled_from([0.0, -1.0, 0.5000001, -0.75, 2.0]),
                                   st.floats(0.5, 4, exclude_min=True), st.floats(-4, -0.5, exclude_max=True)))
def test_amplify_distributes_over_overlap_exactly_for_weights_beyond_half(data, w):
    a, b = data.draw(st.one_of(distinct_priority_layers(2), per_fap_distinct_layers(2)))
    assert law_amp_over_overlap(REAL, a, b, w)


def test_amplify_does_not_distribute_over_overlap_for_small_weights():
    """0.5 * 1 rounds to 0: the top layer vanishes on one side only, so the lower layer shows through."""
    a = Layer(FacialState.from_dict({"raise_l_cornerlip": 1}), None, 2)
    b = Layer(FacialState.from_dict({"raise_l_cornerlip": 5}), None, 1)
    assert not law_amp_over_overlap(REAL, a, b, 0.5)
    assert law_amp_over_overlap(REAL, a, b, 0.51)


# ------------------------------------------------------------------ property tests: the overlapper

@pytest.mark.parametrize("dom", domains.names())
@law
@given(data=st.data())
def test_overlap_closed_on_each_domain(dom, data):
    a = Layer(FacialState(data.draw(states(dom)), domain=dom), data.draw(mask), 0)
    b = Layer(FacialState(data.draw(states(dom)), domain=dom), data.draw(mask), 1)
    assert law_overlap_closed(REAL, dom, a, b)


@law
@given(a=layers(), b=layers())
def test_overlap_commutative_exactly(a, b):
    assert law_overlap_commutative(REAL, a, b)


@law
@given(ls=st.one_of(distinct_priority_layers(2), per_fap_distinct_layers(2)))
def test_overlap_commutative_without_conflicts(ls):
    assert law_overlap_commutative(REAL, *ls)
    assert REAL.overlap(*ls) == REAL.overlap(*ls[::-1])


@law
@given(a=layers(), b=layers(), c=layers())
def test_overlap_associative_whenever_defined(a, b, c):
    assert law_overlap_associative(REAL, a, b, c)
    (l, e1) = attempt(lambda: overlap(overlap(a, b), c))
    (r, e2) = attempt(lambda: overlap(a, overlap(b, c)))
    (n, e3) = attempt(lambda: overlap_all([a, b, c]))
    if e1 is None or e2 is None:  # the n-ary overlap succeeds whenever some grouping does, and agrees
        assert e3 is None and n == (l if e1 is None else r)
    if e3 is not None:
        assert e1 is not None and e2 is not None


@law
@given(ls=st.one_of(distinct_priority_layers(3), per_fap_distinct_layers(3)))
def test_overlap_associative_exactly_with_distinct_priorities(ls):
    a, b, c = ls
    left, right = overlap(overlap(a, b), c), overlap(a, overlap(b, c))
    assert left == right == overlap_all(ls) == overlap(overlap(c, a), b)


def test_overlap_definedness_is_not_associative():
    """Equal priorities are an error, but a binary chain meets them only in some groupings."""
    a = Layer(FacialState.from_dict({"raise_l_cornerlip": 1}), None, 1)
    b = Layer(FacialState.from_dict({"raise_l_cornerlip": 2}), None, 1)
    c = Layer(FacialState.from_dict({"raise_l_cornerlip": 3}), None, 2)
    assert attempt(lambda: overlap(overlap(a, b), c))[1] is not None
    assert overlap(a, overlap(b, c)).state["raise_l_cornerlip"] == 3


@law
@given(a=layers(), p=priority)
def test_overlap_identity_is_the_neutral_state(a, p):
    assert law_overlap_identity(REAL, a, p)


@law
@given(s=states(), t=states(), m=st.sampled_from(masks.names()).map(masks.get), p=priority)
def test_overlap_splices_complementary_masks(s, t, m, p):
    assert law_overlap_splice(REAL, s, t, m, p)


def test_overlap_of_a_layer_with_itself_is_an_error_unless_priorities_differ():
    s = FacialState.from_dict({"open_jaw": 10})
    with pytest.raises(AlgebraError):
        overlap(Layer(s), Layer(s))
    assert overlap(Layer(s, None, 1), Layer(s, None, 0)).state == s


@law
@given(a=layers(), b=layers(), c=layers(), v=unit)
def test_dominant_overlap_distributes_over_sum(a, b, c, v):
    a = Layer(a.state, None, 10)
    b, c = Layer(b.state, None, 0), Layer(c.state, None, 0)
    assert law_overlap_dominant_distributes_over_sum(REAL, a, b, c, v)


def test_overlap_does_not_distribute_over_sum_in_general():
    """A lower-priority A: where B +_v C is non-zero it hides A, but B and C alone need not."""
    a = Layer(FacialState.from_dict({"raise_l_cornerlip": 6}), None, 0)
    b = Layer(FacialState.from_dict({"raise_l_cornerlip": 4}), None, 5)
    c = Layer(FacialState.neutral(), None, 5)
    assert not law_overlap_dominant_distributes_over_sum(REAL, a, b, c, 0.5)  # 2 vs round(2 + 3) = 5


def test_sum_does_not_distribute_over_overlap():
    """(A Ω B) +_v C != (A +_v C) Ω (B +_v C): the sum makes a FAP absent from A present, so A wins it."""
    a = Layer(FacialState.neutral(), None, 2)
    b = Layer(FacialState.from_dict({"raise_l_cornerlip": 4}), None, 1)
    c = FacialState.from_dict({"raise_l_cornerlip": 2}).values
    left = REAL.add(overlap(a, b).state.values, c, 0.5)
    ac = Layer(FacialState(REAL.add(a.state.values, c, 0.5)), None, 2)
    bc = Layer(FacialState(REAL.add(b.state.values, c, 0.5)), None, 1)
    right = overlap(ac, bc).state.values
    assert left[faps.index("raise_l_cornerlip")] == 3 and right[faps.index("raise_l_cornerlip")] == 1


# ------------------------------------------------------------------ property tests: the n-ary blend

blend_args = st.integers(1, 4).flatmap(lambda k: st.tuples(
    st.lists(states(), min_size=k, max_size=k),
    st.lists(st.one_of(st.integers(0, 4), st.just(1)), min_size=k, max_size=k).filter(lambda x: sum(x) > 0),
    st.permutations(range(k))))


def _normalised(ints):
    total = sum(ints)
    return [x / total for x in ints]


@law
@given(args=blend_args)
def test_blend_order_independent_exactly(args):
    sts, raw, perm = args
    ws = _normalised(raw)
    assume(abs(sum(ws) - 1) < 1e-9)
    assert law_blend_permutation(REAL, sts, ws, perm)
    assert law_blend_between(REAL, sts, ws)


@pytest.mark.parametrize("dom", domains.names())
@law
@given(data=st.data())
def test_blend_closed_on_each_domain(dom, data):
    sts = data.draw(st.lists(states(dom), min_size=1, max_size=3))
    ws = _normalised(data.draw(st.lists(st.integers(1, 5), min_size=len(sts), max_size=len(sts))))
    assert domains.get(dom).contains(REAL.blend(sts, ws))


@law
@given(s=states(), t=states(), v=st.floats(0.5, 1))
def test_blend_of_two_is_the_sum_for_v_at_least_half(s, t, v):
    assert law_blend_two_is_add(REAL, s, t, v)


@law
@given(s=states(), t=states(), v=unit)
def test_blend_of_two_is_the_sum_up_to_one(s, t, v):
    assert maxdiff(REAL.blend([s, t], [v, 1.0 - v]), REAL.add(s, t, v)) <= 1


# ------------------------------------------------------------------ meta-tests: every law test can fail
# Each uses a plausible wrong operator and a concrete counterexample.

def _rint(x):
    return np.rint(x).astype(np.int64)


PER_TERM = Ops(  # rounds each term: the mistake DESIGN.md warns about
    add=lambda s, t, v: _rint(v * s) + _rint((1 - v) * t), amplify=REAL.amplify, blend=REAL.blend, overlap=overlap)
NAIVE_WEIGHTS = Ops(  # v and fl(1 - v), without the swap-symmetric pair
    add=lambda s, t, v: _rint(v * s + (1 - v) * t), amplify=REAL.amplify, blend=REAL.blend, overlap=overlap)
SWAPPED_WEIGHTS = Ops(  # v applied to T instead of S
    add=lambda s, t, v: _rint((1 - v) * s + v * t), amplify=REAL.amplify, blend=REAL.blend, overlap=overlap)
VECTOR_SUM = Ops(  # the misreading "S + T" as a plain vector sum
    add=lambda s, t, v: s + t, amplify=REAL.amplify, blend=REAL.blend, overlap=overlap)
HALF_UP = Ops(  # floor(x + 0.5): not symmetric
    add=REAL.add, amplify=lambda s, w: np.floor(w * s + 0.5).astype(np.int64), blend=REAL.blend, overlap=overlap)
TRUNCATE = Ops(  # int(w * s): loses small non-zero values
    add=REAL.add, amplify=lambda s, w: np.trunc(w * s).astype(np.int64), blend=REAL.blend, overlap=overlap)
SILENT_CLIP = Ops(  # clamps into the standard domain without being asked
    add=REAL.add, amplify=lambda s, w: np.clip(_rint(w * s), *faps.std_range()), blend=REAL.blend, overlap=overlap)
ONE_SIDED_NEGATION = Ops(  # -S drops unidirectional FAPs instead of negating
    add=REAL.add, amplify=lambda s, w: np.clip(_rint(w * s), faps.std_range()[0], None), blend=REAL.blend, overlap=overlap)


def _sequential_blend(states, ws):
    acc = np.zeros(N)
    for s, w in zip(states, ws):
        acc = acc + w * s
    return _rint(acc)


SEQUENTIAL_BLEND = Ops(add=REAL.add, amplify=REAL.amplify, blend=_sequential_blend, overlap=overlap)


def _overlap_no_priority_carry(a, b):
    """Picks per FAP correctly, but gives the whole result the larger priority (no per-FAP record)."""
    r = overlap(a, b)
    return Layer(r.state, None, int(max(a.priority.max(), b.priority.max())))


def _overlap_left_wins(a, b):
    av, bv = a.state.values, b.state.values
    return Layer(FacialState(np.where(av != 0, av, bv), on_range="allow"), None, 0)


def _overlap_ignores_zero(a, b):
    """Treats a zero FAP of the higher layer as present: the neutral layer is no identity."""
    take_b = b.priority > a.priority
    return Layer(FacialState(np.where(take_b, b.state.values, a.state.values), on_range="allow"), None,
                 np.maximum(a.priority, b.priority))


def _overlap_right_wins(a, b):
    av, bv = a.state.values, b.state.values
    return Layer(FacialState(np.where(bv != 0, bv, av), on_range="allow"), None, 0)


NO_CARRY = Ops(add=REAL.add, amplify=REAL.amplify, blend=REAL.blend, overlap=_overlap_no_priority_carry)
LEFT_WINS = Ops(add=REAL.add, amplify=REAL.amplify, blend=REAL.blend, overlap=_overlap_left_wins)
ZERO_OPAQUE = Ops(add=REAL.add, amplify=REAL.amplify, blend=REAL.blend, overlap=_overlap_ignores_zero)
RIGHT_WINS = Ops(add=REAL.add, amplify=REAL.amplify, blend=REAL.blend, overlap=_overlap_right_wins)


def _one(**kv):
    return FacialState.from_dict(kv, on_range="allow").values


def _lay(p, **kv):
    return Layer(FacialState.from_dict(kv, on_range="allow"), None, p)


def test_meta_sum_laws_fail_for_wrong_sums():
    one, zero = np.full(N, 1), ZERO
    assert not law_sum_idempotent(PER_TERM, one, 0.5)  # round(.5) + round(.5) = 0
    assert not law_sum_between(PER_TERM, one, one, 0.5)
    assert not law_sum_commutative(NAIVE_WEIGHTS, np.full(N, 15), zero, 0.1)  # 2 vs 1
    assert not law_sum_closed(VECTOR_SUM, "standard", _one(open_jaw=4000), _one(open_jaw=4000), 0.5)
    assert not law_sum_identities(VECTOR_SUM, one, one)
    hundred = np.full(N, 100)
    assert not law_sum_associative_reweighted(SWAPPED_WEIGHTS, hundred, zero, zero, 0.5, 0.5)  # 25 vs 75
    assert not law_sum_chain_is_blend(VECTOR_SUM, one, one, one, 0.5, 0.5)
    assert not law_blend_two_is_add(VECTOR_SUM, one, one, 0.5)


def test_meta_amplifier_laws_fail_for_wrong_amplifiers():
    one = np.full(N, 1)
    assert not law_amp_odd(HALF_UP, one, 0.5)  # floor(1) = 1 but floor(0) = 0
    assert not law_negation_involution(ONE_SIDED_NEGATION, _one(open_jaw=5))
    assert not law_negation_inverse(ONE_SIDED_NEGATION, _one(open_jaw=5))
    assert not law_amp_identities(Ops(REAL.add, lambda s, w: _rint(w * s) + 1, REAL.blend, overlap), one)
    assert not law_amp_closed(Ops(REAL.add, lambda s, w: _rint(2 * w * s), REAL.blend, overlap), "standard",
                              _one(open_jaw=4000), 1.0)
    assert not law_amp_over_sum(SILENT_CLIP, _one(open_jaw=4000), ZERO, 0.5, 3.0)
    assert not law_amp_compose(SILENT_CLIP, _one(open_jaw=4000), 0.25, 4.0)
    assert not law_amp_over_overlap(TRUNCATE, _lay(2, raise_l_cornerlip=1), _lay(1, raise_l_cornerlip=5), 0.9)
    assert not law_sum_with_neutral_is_amplify(HALF_UP, one, 0.5)


def test_meta_overlap_laws_fail_for_wrong_overlappers():
    a, b, c = _lay(1, raise_l_cornerlip=1), _lay(3, raise_r_cornerlip=1), _lay(2, raise_l_cornerlip=2)
    assert law_overlap_associative(REAL, a, b, c)
    assert not law_overlap_associative(NO_CARRY, a, b, c)  # 1 vs 2 on raise_l_cornerlip
    assert not law_overlap_commutative(LEFT_WINS, _lay(0, open_jaw=1), _lay(5, open_jaw=2))
    assert not law_overlap_identity(ZERO_OPAQUE, _lay(0, open_jaw=1), 3)
    m = masks.get("mouth")
    assert not law_overlap_splice(ZERO_OPAQUE, _one(open_jaw=1), _one(close_t_l_eyelid=2), m, 0)
    assert not law_overlap_closed(Ops(REAL.add, REAL.amplify, REAL.blend,
                                      lambda x, y: Layer(FacialState(x.state.values + y.state.values, on_range="allow"))),
                                  "standard", _lay(0, open_jaw=4000), _lay(1, open_jaw=4000))
    assert not law_overlap_dominant_distributes_over_sum(RIGHT_WINS, _lay(10, raise_l_cornerlip=6),
                                                         _lay(0, raise_l_cornerlip=4), _lay(0), 0.5)  # 2 vs 5


def test_meta_blend_order_independence_fails_for_a_sequential_float_sum():
    sts = [np.full(N, -11), np.full(N, 11), np.full(N, -18)]
    ws = [0.1, 0.2, 0.7]
    assert law_blend_permutation(REAL, sts, ws, [2, 1, 0])
    assert not law_blend_permutation(SEQUENTIAL_BLEND, sts, ws, [2, 1, 0])  # -12 vs -11
    assert not law_blend_between(Ops(REAL.add, REAL.amplify, lambda sts, w: sum(sts), overlap),
                                 [np.full(N, 1), np.full(N, 1)], [0.5, 0.5])
