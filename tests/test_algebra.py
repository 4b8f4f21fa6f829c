"""FacialState and the operators as an API: construction, conversion, batches, rounding, and every bad input."""
import math

import numpy as np
import pytest

from facerender import faps, masks
from facerender.algebra import (FacialState, Layer, add, add_batch, amplify, amplify_batch, blend, blend_batch,
                                negate, overlap, overlap_all, overlap_batch, reweight, sum_weights)
from facerender.errors import AlgebraError, DomainError, FacerenderError, FapError

N = faps.N_FAPS


def one(**kv):
    return FacialState.from_dict(kv)


# ---------------------------------------------------------------- construction and conversion

def test_from_dict_by_name_and_number_and_repr_lists_only_nonzero():
    s = FacialState.from_dict({"open_jaw": 400, 12: 120, "raise_r_cornerlip": 0})
    assert s.values[0] == 400 and s.values[faps.index(12)] == 120
    assert s.to_dict() == {"open_jaw": 400, "raise_l_cornerlip": 120}
    assert repr(s) == "FacialState(open_jaw=400, raise_l_cornerlip=120)"
    assert repr(FacialState.neutral()) == "FacialState(neutral)"
    assert s["open_jaw"] == 400 and s[12] == 120
    assert FacialState.from_faps({"open_jaw": 300}) == one(open_jaw=300)


def test_values_are_read_only_int64_and_state_is_hashable():
    s = one(open_jaw=10)
    assert s.values.dtype == np.int64 and s.values.shape == (N,)
    with pytest.raises(ValueError):
        s.values[0] = 5
    src = np.zeros(N, dtype=np.int64)
    t = FacialState(src)
    src[0] = 99  # the state owns a copy
    assert t == FacialState.neutral()
    assert len({one(open_jaw=10), one(open_jaw=10), one(open_jaw=11)}) == 2
    assert one(open_jaw=10) != one(open_jaw=11)
    assert not FacialState.neutral() and one(open_jaw=1)


def test_constructors_accept_lists_int_and_integral_float_arrays():
    vals = list(range(N))
    vals[faps.index("open_jaw")] = 7
    a = FacialState(vals)
    assert a == FacialState(np.array(vals, dtype=np.int32)) == FacialState(np.array(vals, dtype=float))


def test_frame68_round_trip_and_high_level_faps():
    s = one(open_jaw=5, pull_r_ear=-3)
    frame = s.to_frame68()
    assert frame.shape == (68,) and frame[0] == frame[1] == 0 and frame[2] == 5 and frame[67] == -3
    assert FacialState.from_frame68(frame) == s
    frame[1] = 4
    with pytest.raises(AlgebraError, match="FAP 2 .expression."):
        FacialState.from_frame68(frame)
    assert FacialState.from_frame68(frame, high_level="ignore") == s
    with pytest.raises(AlgebraError, match="68 values"):
        FacialState.from_frame68(frame[:66])


@pytest.mark.parametrize("bad, pattern", [
    ([0] * 65, "expected 66 FAP values"),
    (["a"] * N, "must be integers"),
    ([0.5] + [0] * 65, "FAP 3 open_jaw = 0.5 is not an integer"),
    ([0] * 10 + [math.nan] + [0] * 55, "FAP 13 raise_r_cornerlip = nan"),
    ([0] * 65 + [math.inf], "FAP 68 pull_r_ear = inf"),
    ([True] * N, "must be integers"),
    (np.zeros((2, N)), "batch"),
])
def test_bad_values_name_the_problem(bad, pattern):
    with pytest.raises(AlgebraError, match=pattern):
        FacialState(bad)


def test_unknown_fap_and_bad_dict_values():
    with pytest.raises(FapError, match="did you mean open_jaw"):
        FacialState.from_dict({"opn_jaw": 1})
    with pytest.raises(FapError, match="69"):
        FacialState.from_dict({69: 1})
    with pytest.raises(FacerenderError, match="high-level"):
        FacialState.from_dict({"viseme": 1})
    with pytest.raises(AlgebraError, match="FAP 3 open_jaw: value must be an integer"):
        FacialState.from_dict({"open_jaw": 1.5})
    with pytest.raises(AlgebraError, match="given twice"):
        FacialState.from_dict({"open_jaw": 1, 3: 2})
    with pytest.raises(AlgebraError, match="mapping"):
        FacialState({"open_jaw": 1})


def test_constructing_out_of_domain_raises_with_policy_hint_unless_asked():
    with pytest.raises(DomainError) as exc:
        one(open_jaw=-5)
    msg = str(exc.value)
    for part in ("facial state", "FAP 3 open_jaw = -5", "[0, 4320]", "unidirectional", "on_range='clip'", "'allow'"):
        assert part in msg
    assert FacialState.from_dict({"open_jaw": -5}, on_range="clip") == FacialState.neutral()
    assert FacialState.from_dict({"open_jaw": -5}, on_range="allow")["open_jaw"] == -5
    with pytest.raises(DomainError, match="human domain"):
        FacialState.from_dict({"open_jaw": 3000}, domain="human")


# ---------------------------------------------------------------- operators on states

def test_add_amplify_blend_values():
    s, t = one(open_jaw=400, raise_l_cornerlip=120), one(open_jaw=100, raise_l_cornerlip=-120)
    assert add(s, t, 0.5) == one(open_jaw=250)
    assert add(s, t, 1) == s and add(s, t, 0) == t
    assert amplify(s, 0.5) == one(open_jaw=200, raise_l_cornerlip=60)
    assert 0.5 * s == s * 0.5 == amplify(s, 0.5)
    assert blend([s, t, FacialState.neutral()], [0.5, 0.25, 0.25]) == one(open_jaw=225, raise_l_cornerlip=30)


def test_python_operators():
    s = one(open_jaw=10)
    assert np.float64(0.5) * s == s * np.int64(1) * 0.5 == one(open_jaw=5)
    with pytest.raises(AlgebraError, match="without a weight"):
        s + s
    with pytest.raises(AlgebraError, match="amplify weight w"):
        np.array([2.0]) * s
    with pytest.raises(TypeError):
        s * s


def test_rounding_is_once_and_half_to_even():
    x = one(raise_l_cornerlip=1)
    three = one(raise_l_cornerlip=3)
    zero = FacialState.neutral()
    assert add(x, zero, 0.5) == zero  # 0.5 -> 0
    assert add(three, zero, 0.5) == one(raise_l_cornerlip=2)  # 1.5 -> 2
    assert amplify(one(raise_l_cornerlip=5), 0.5) == one(raise_l_cornerlip=2)  # 2.5 -> 2
    assert amplify(one(raise_l_cornerlip=-5), 0.5) == one(raise_l_cornerlip=-2)  # symmetric
    # once: per-term rounding would give round(0.5) + round(0.5) = 0 here
    assert add(x, x, 0.5) == x


def test_negation_and_its_domain_error_names_fap_value_range_and_policies():
    s = one(open_jaw=400, raise_l_cornerlip=120)
    with pytest.raises(DomainError) as exc:
        -s
    msg = str(exc.value)
    for part in ("amplify result", "FAP 3 open_jaw = -400", "[0, 4320]", "on_range='clip'", "on_range='allow'"):
        assert part in msg
    assert negate(s, on_range="clip") == one(raise_l_cornerlip=-120)
    assert negate(s, on_range="allow")["open_jaw"] == -400
    t = one(raise_l_cornerlip=120)
    assert -t == one(raise_l_cornerlip=-120) == amplify(t, -1)


@pytest.mark.parametrize("v", [-0.1, 1.0000001, math.nan, math.inf, "0.5", None, True])
def test_bad_sum_weights(v):
    s = one(open_jaw=1)
    with pytest.raises(AlgebraError, match="add weight v"):
        add(s, s, v)


@pytest.mark.parametrize("w", [math.nan, -math.inf, "2", None, False, [1]])
def test_bad_amplify_weights(w):
    with pytest.raises(AlgebraError, match="amplify weight w"):
        amplify(one(open_jaw=1), w)


def test_amplify_overflow_is_an_error_not_a_wrap():
    with pytest.raises(AlgebraError, match="overflows"):
        amplify(one(open_jaw=4000), 1e300, on_range="allow")


@pytest.mark.parametrize("weights, pattern", [
    ([0.5, 0.6], "sum to 1"),
    ([1.5, -0.5], "weight 1 is -0.5"),
    ([math.nan, 1], "weight 0 is nan"),
    ([1], "2 states but 1 weights"),
    (["a", "b"], "real numbers"),
])
def test_bad_blend_weights(weights, pattern):
    s = one(open_jaw=1)
    with pytest.raises(AlgebraError, match=pattern):
        blend([s, s], weights)


def test_operands_that_are_not_states_are_checked():
    with pytest.raises(AlgebraError, match="add operand T"):
        add(one(open_jaw=1), [1, 2, 3])
    with pytest.raises(AlgebraError, match="blend operand 1"):
        blend([one(open_jaw=1), "x"], [0.5, 0.5])
    with pytest.raises(AlgebraError, match="Layer"):
        add(Layer(one(open_jaw=1)), one(open_jaw=1))


def test_sum_weight_pair_is_complementary_and_swap_symmetric():
    for v in (0.0, 0.1, 0.3, 0.5, 0.7, 1 / 3, 1.0, 1e-17):
        ws, wt = sum_weights(v)
        assert ws + wt == 1.0
        assert sum_weights(1.0 - v) == (wt, ws)


def test_reweight_formula():
    c, d = reweight(0.5, 0.5)
    assert c == 0.25 and d == pytest.approx(1 / 3)
    assert reweight(1, 1) == (1.0, 0.0)


# ---------------------------------------------------------------- overlapper API

def test_overlap_masks_priorities_and_result_priorities():
    s = one(open_jaw=400, raise_l_cornerlip=120)
    t = one(raise_l_cornerlip=-120, close_t_l_eyelid=500)
    r = overlap(Layer(s, masks.get("mouth"), 1), Layer(t, None, 2))
    assert r.state == one(open_jaw=400, raise_l_cornerlip=-120, close_t_l_eyelid=500)
    assert r.priority[faps.index("open_jaw")] == 1 and r.priority[faps.index("raise_l_cornerlip")] == 2
    # masked out: t's cornerlip is invisible through an eyes mask, so s wins it with its lower priority
    r2 = overlap(Layer(s, "mouth", 1), Layer(t, masks.get("eyes"), 2))
    assert r2.state == one(open_jaw=400, raise_l_cornerlip=120, close_t_l_eyelid=500)
    assert Layer(s, masks.get("eyes")).state == FacialState.neutral()


def test_overlap_equal_priorities_error_names_the_faps():
    s = one(open_jaw=400, raise_l_cornerlip=120)
    t = one(raise_l_cornerlip=-120, open_jaw=5)
    with pytest.raises(AlgebraError) as exc:
        overlap(Layer(s, priority=3), Layer(t, priority=3))
    msg = str(exc.value)
    assert "FAP 3 open_jaw (A 400, B 5, both priority 3)" in msg and "raise_l_cornerlip" in msg
    # per-FAP priorities settle it
    prio = np.zeros(N, dtype=int)
    prio[faps.index("open_jaw")] = 9
    r = overlap(Layer(s, priority=prio), Layer(t, priority=1))
    assert r.state == one(open_jaw=400, raise_l_cornerlip=-120)


@pytest.mark.parametrize("mask, pattern", [
    ([1] * 65, "66 entries"),
    ([2] + [0] * 65, "FAP 3 open_jaw is 2"),
    ([0.5] * N, "0 or 1"),
    (["x"] * N, "0/1 or booleans"),
    ("mouht", "did you mean mouth"),
])
def test_bad_masks(mask, pattern):
    with pytest.raises(masks.MaskError, match=pattern):
        Layer(one(open_jaw=1), mask)


@pytest.mark.parametrize("prio", [1.5, "high", True, [1, 2], np.zeros(N, dtype=float) + 0.5])
def test_bad_priorities(prio):
    with pytest.raises(AlgebraError, match="layer priority"):
        Layer(one(open_jaw=1), None, prio)


def test_overlap_accepts_states_and_amplify_keeps_layers():
    s = one(open_jaw=10)
    assert overlap(s, FacialState.neutral()).state == s
    lay = Layer(one(raise_l_cornerlip=10), priority=4)
    amp = 2 * lay
    assert isinstance(amp, Layer) and amp.state == one(raise_l_cornerlip=20) and (amp.priority == 4).all()
    assert (-lay).state == one(raise_l_cornerlip=-10)
    with pytest.raises(AlgebraError, match="Layer or a FacialState"):
        overlap(s, [0] * N)


def test_overlap_all_resolves_ties_overridden_by_a_higher_layer():
    a = Layer(one(raise_l_cornerlip=1), priority=1)
    b = Layer(one(raise_l_cornerlip=2), priority=1)
    c = Layer(one(raise_l_cornerlip=3), priority=2)
    assert overlap_all([a, b, c]).state == one(raise_l_cornerlip=3)
    assert overlap(a, overlap(b, c)) == overlap_all([a, b, c])
    with pytest.raises(AlgebraError, match="FAP 12 raise_l_cornerlip"):
        overlap(overlap(a, b), c)  # the binary chain meets the tie before c can settle it
    with pytest.raises(AlgebraError, match="equal top priority"):
        overlap_all([a, b])
    assert overlap_all([]).state == FacialState.neutral()


def test_layer_equality_ignores_priorities_of_zero_faps():
    s = one(open_jaw=1)
    p = np.zeros(N, dtype=int)
    p[5] = 7  # a zero FAP
    assert Layer(s, priority=0) == Layer(s, priority=p)
    assert Layer(s, priority=0) != Layer(s, priority=1)
    assert hash(Layer(s, priority=0)) == hash(Layer(s, priority=p))


# ---------------------------------------------------------------- batches

def _random_batch(rng, n):
    lo, hi = faps.std_range()
    return rng.integers(lo // 4, hi // 4 + 1, size=(n, N))


def test_batches_equal_per_state_results():
    rng = np.random.default_rng(1)
    n = 5000  # more than one kernel chunk
    s, t, u = (_random_batch(rng, n) for _ in range(3))
    got = add_batch(s, t, 0.3)
    amp = amplify_batch(s, -0.7, on_range="allow")
    bl = blend_batch([s, t, u], [0.2, 0.3, 0.5])
    for i in rng.integers(0, n, 40):
        S, T, U = FacialState(s[i]), FacialState(t[i]), FacialState(u[i])
        assert FacialState(got[i]) == add(S, T, 0.3)
        assert FacialState(amp[i], on_range="allow") == amplify(S, -0.7, on_range="allow")
        assert FacialState(bl[i]) == blend([S, T, U], [0.2, 0.3, 0.5])
    # reference: float64 with the documented weight pair, then round-half-even, computed the plain way
    ws, wt = sum_weights(0.3)
    assert np.array_equal(got, np.rint(ws * s + wt * t).astype(np.int64))
    assert np.array_equal(amp, np.rint(-0.7 * s).astype(np.int64))


def test_batch_per_row_weights_broadcast_and_out():
    rng = np.random.default_rng(2)
    s, t = _random_batch(rng, 300), _random_batch(rng, 300)
    v = rng.random(300)
    got = add_batch(s, t, v)
    for i in (0, 17, 299):
        assert np.array_equal(got[i], add_batch(s[i], t[i], float(v[i]))[0])
    one_state = t[0]
    assert np.array_equal(add_batch(s, one_state, 0.5), add_batch(s, np.tile(one_state, (300, 1)), 0.5))
    out = np.empty_like(s)
    assert add_batch(s, t, 0.5, out=out) is out
    with pytest.raises(AlgebraError, match="out="):
        add_batch(s, t, 0.5, out=np.empty((3, N)))
    with pytest.raises(AlgebraError, match="different lengths"):
        add_batch(s, t[:10], 0.5)
    with pytest.raises(AlgebraError, match="state 3: weight"):
        add_batch(s, t, np.where(np.arange(300) == 3, 2.0, 0.5))
    assert add_batch(s[:0], t[:0], 0.5).shape == (0, N)


def test_batch_domain_error_names_the_state_index():
    s = np.zeros((10, N), dtype=np.int64)
    s[7, 0] = 100
    with pytest.raises(DomainError, match="amplify result, state 7: FAP 3 open_jaw = -100"):
        amplify_batch(s, -1)
    clipped = amplify_batch(s, -1, on_range="clip")
    assert (clipped == 0).all()


def test_overlap_batch_matches_layers_and_reports_rows():
    rng = np.random.default_rng(3)
    a = rng.integers(-2, 3, size=(200, N))
    b = rng.integers(-2, 3, size=(200, N))
    pa = rng.integers(0, 3, size=(200, N))
    pb = pa + rng.choice([-1, 1], size=(200, N))  # never equal
    vals, prio = overlap_batch(a, b, masks.get("mouth"), None, pa, pb)
    for i in (0, 99, 199):
        r = overlap(Layer(FacialState(a[i], on_range="allow"), masks.get("mouth"), pa[i]),
                    Layer(FacialState(b[i], on_range="allow"), None, pb[i]))
        assert np.array_equal(vals[i], r.state.values) and np.array_equal(prio[i], r.priority)
    with pytest.raises(AlgebraError, match="state 0: FAP"):
        overlap_batch(a, b, None, None, 0, 0)


def _reference_overlap(a, b, ma, mb, pa, pb):
    """The overlapper written the obvious way (whole-array np.where), to check the chunked kernel."""
    a, b = np.where(ma, a, 0), np.where(mb, b, 0)
    pa, pb = np.broadcast_to(pa, a.shape), np.broadcast_to(pb, a.shape)
    take_b = (b != 0) & ~((a != 0) & (pa > pb))
    prio = np.where(take_b, pb, np.where(a != 0, pa, np.maximum(pa, pb)))
    return np.where(take_b, b, a), prio


@pytest.mark.parametrize("per_row", [False, True])
def test_overlap_batch_equals_a_plain_reference(per_row):
    rng = np.random.default_rng(4)
    n = 5000  # several chunks
    a = rng.integers(-2, 3, size=(n, N)) * rng.integers(1, 100, size=(n, N))
    b = rng.integers(-2, 3, size=(n, N))
    ma = rng.random((n, N)) < 0.7 if per_row else masks.get("mouth") | masks.get("eyes")
    mb = rng.random(N) < 0.5
    shape = (n, N) if per_row else (N,)
    pa = rng.integers(0, 3, size=shape)
    pb = np.where(pa == 1, 2, rng.integers(0, 2, size=shape))
    pb = np.where(pb == pa, pa + 1, pb)
    vals, prio = overlap_batch(a, b, ma, mb, pa, pb)
    ref_v, ref_p = _reference_overlap(a, b, np.asarray(ma), mb, pa, pb)
    assert np.array_equal(vals, ref_v) and np.array_equal(prio, ref_p)
    assert np.array_equal(overlap_batch(a, b, ma, mb, pa, pb, return_priority=False), ref_v)


def test_overlap_batch_conflict_reports_the_state_across_chunks():
    a = np.zeros((5000, N), dtype=np.int64)
    b = np.zeros((5000, N), dtype=np.int64)
    a[4321, 5] = b[4321, 5] = 1
    with pytest.raises(AlgebraError, match="state 4321: FAP 8 lower_t_lip_lm"):
        overlap_batch(a, b)
    with pytest.raises(AlgebraError, match="state 4321: FAP 8"):
        overlap_batch(a, b, None, None, np.zeros((5000, N), dtype=int), 0)


@pytest.mark.parametrize("threads", ["1", "2", "3"])
def test_threaded_kernels_give_the_same_results_and_the_earliest_error(monkeypatch, threads):
    from facerender import algebra

    monkeypatch.setattr(algebra, "_PARALLEL_ROWS", 100)
    monkeypatch.setenv("FACERENDER_THREADS", threads)
    rng = np.random.default_rng(5)
    s, t = _random_batch(rng, 7000), _random_batch(rng, 7000)
    ws, wt = sum_weights(0.3)
    assert np.array_equal(add_batch(s, t, 0.3), np.rint(ws * s + wt * t).astype(np.int64))
    assert np.array_equal(amplify_batch(s, -0.7, on_range="allow"), np.rint(-0.7 * s).astype(np.int64))
    assert np.array_equal(blend_batch([s, t], [0.25, 0.75]), np.rint(0.25 * s + 0.75 * t).astype(np.int64))
    vals = overlap_batch(s, t, None, None, np.arange(N), np.arange(N)[::-1].copy())[0]
    assert np.array_equal(vals, _reference_overlap(s, t, True, True, np.arange(N), np.arange(N)[::-1])[0])
    z = np.zeros_like(s)
    z[6500, 0] = z[1500, 0] = 100  # one in each thread's part
    with pytest.raises(DomainError, match="state 1500: FAP 3 open_jaw = -100 is outside"):
        amplify_batch(z, -1)


def test_bad_thread_setting(monkeypatch):
    from facerender import algebra

    monkeypatch.setattr(algebra, "_PARALLEL_ROWS", 1)
    monkeypatch.setenv("FACERENDER_THREADS", "many")
    with pytest.raises(AlgebraError, match="FACERENDER_THREADS"):
        amplify_batch(np.zeros((3, N), dtype=np.int64), 2)
