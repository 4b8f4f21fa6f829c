"""Domains: the standard box from the FAP table, the cartoon and human boxes from data, the policies."""
import csv
from importlib import resources

import numpy as np
import pytest

from facerender import domains, faps
from facerender.algebra import FacialState
from facerender.errors import AlgebraError, DomainError


def test_standard_domain_is_the_fap_tables_range_with_unidirectional_faps_non_negative():
    std = domains.get("standard")
    lo, hi = faps.std_range()
    assert np.array_equal(std.lo, lo) and np.array_equal(std.hi, hi)
    for f, a in zip(faps.low_level(), std.lo):
        if not f.bidirectional:
            assert a == 0, f.name
    assert {"open_jaw", "thrust_jaw", "lift_l_cheek", "lift_r_cheek", "tongue_roll"} == {
        f.name for f in faps.low_level() if not f.bidirectional}


def test_human_inside_cartoon_inside_standard_and_all_contain_neutral():
    std, car, hum = (domains.get(n) for n in ("standard", "cartoon", "human"))
    assert (std.lo <= car.lo).all() and (car.lo <= hum.lo).all()
    assert (hum.hi <= car.hi).all() and (car.hi <= std.hi).all()
    assert (hum.lo <= 0).all() and (hum.hi >= 0).all()
    assert (hum.hi - hum.lo < std.hi - std.lo).all(), "human limits are narrower for every FAP"
    assert ((car.hi - car.lo) < (std.hi - std.lo)).any()
    for d in (std, car, hum):
        assert d.contains(np.zeros(faps.N_FAPS, dtype=np.int64))


def test_every_limit_has_a_rationale_in_the_data_file():
    with resources.files("facerender.data").joinpath("domains.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["name"] for r in rows] == list(faps.names())
    assert all(len(r["rationale"]) > 10 for r in rows)
    assert domains.get("human").rationale[0].startswith("Human:")


def test_contains_on_states_and_batches():
    hum = domains.get("human")
    batch = np.zeros((3, faps.N_FAPS), dtype=np.int64)
    batch[1, 0] = 3000
    assert hum.contains(batch).tolist() == [True, False, True]
    assert domains.get("standard").contains(batch).all()


def test_policies():
    v = np.zeros(faps.N_FAPS, dtype=np.int64)
    v[0] = -7
    v[1] = 5000
    with pytest.raises(DomainError) as exc:
        domains.check(v, "standard", what="my operand")
    msg = str(exc.value)
    assert "my operand: FAP 3 open_jaw = -7" in msg and "[0, 4320]" in msg and "1 more value" in msg
    clipped = domains.check(v, "standard", "clip")
    assert clipped[0] == 0 and clipped[1] == 1200 and v[0] == -7  # input untouched
    assert np.array_equal(domains.check(v, "standard", "allow"), v)


def test_the_error_message_tells_about_unidirectional_faps_only_for_them():
    v = np.zeros(faps.N_FAPS, dtype=np.int64)
    v[faps.index("tongue_roll")] = -1
    with pytest.raises(DomainError, match="tongue_roll is unidirectional"):
        domains.check(v)
    v[:] = 0
    v[faps.index("bend_nose")] = 10000
    with pytest.raises(DomainError) as exc:
        domains.check(v)
    assert "unidirectional" not in str(exc.value)


def test_batch_check_matches_elementwise_check():
    rng = np.random.default_rng(0)
    std = domains.get("standard")
    for n in (1, 7, 8, 9, 100):  # around the folding width of the fast reduction
        batch = rng.integers(std.lo, std.hi + 1, size=(n, faps.N_FAPS))
        domains.check(batch)
        row, col = rng.integers(0, n), rng.integers(0, faps.N_FAPS)
        batch[row, col] = std.hi[col] + 1
        with pytest.raises(DomainError, match=f"state {row}: FAP {col + 3} "):
            domains.check(batch)
        batch[row, col] = std.lo[col] - 1
        with pytest.raises(DomainError, match=f"state {row}: FAP {col + 3} "):
            domains.check(batch)


def test_unknown_domain_and_policy():
    with pytest.raises(DomainError, match="did you mean 'human'"):
        domains.get("humane")
    with pytest.raises(DomainError, match="on_range"):
        domains.check(np.zeros(faps.N_FAPS), on_range="ignore")
    with pytest.raises(DomainError, match="unknown domain"):
        FacialState.neutral() and None or FacialState([0] * 66, domain="toon")


def test_check_rejects_non_integer_values():
    with pytest.raises(AlgebraError, match="is not an integer"):
        domains.check(np.full(faps.N_FAPS, 0.5))


def test_packaged_expressions_lie_in_the_human_domain():
    """The human box must hold real faces: every expression the library ships lies inside it."""
    library = pytest.importorskip("facerender.library")
    hum = domains.get("human")
    exprs = library.default_library().expressions()
    assert exprs
    for e in exprs:
        vals = e.state.values
        bad = [f"{faps.names()[i]}={vals[i]}" for i in np.flatnonzero((vals < hum.lo) | (vals > hum.hi))]
        assert not bad, f"{e.name}: {bad} outside the human domain"
