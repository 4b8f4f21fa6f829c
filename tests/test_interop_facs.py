"""FACS Action Units: the table as words, the facs(...) code, sides, saturation, and the NNLS fit."""
import csv
import json
from importlib import resources

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from facerender import domains, faps, masks
from facerender.algebra import FacialState, add, amplify
from facerender.cli import cli
from facerender.interop import facs
from facerender.language import LanguageError, evaluate
from facerender.library import default_library

LIB = default_library()
LO, HI = faps.std_range()


def table_state(label, k=1.0):
    return np.rint(np.clip(facs.get(label).values * k, LO, HI)).astype(np.int64)


# ------------------------------------------------------------------------------- the table as words

@pytest.mark.parametrize("label", list(facs.table()))
def test_every_au_is_a_word_of_the_language(label):
    state = evaluate(label, library=LIB)
    assert state.values.tolist() == table_state(label).tolist()
    assert np.any(state.values != 0), f"{label} moves nothing"
    assert LIB.lookup(label).kind == "au"
    assert domains.get("human").contains(state.values)  # a plausible face, as every library entry


def test_words_take_weights_masks_and_operators():
    au12 = evaluate("AU12", library=LIB)
    assert evaluate("0.6 * AU12", library=LIB) == amplify(au12, 0.6)
    left = evaluate("AU12[left]", library=LIB).values
    assert left.tolist() == np.where(masks.get("left").bits, au12.values, 0).tolist()
    # the paper's + still averages: AU6 + AU12 is their mean, not the FACS combination
    assert evaluate("AU6 + AU12", library=LIB) == add(evaluate("AU6"), au12, 0.5)


def test_table_values_lie_in_the_standard_range_and_match_greta_except_documented_rows():
    with resources.files("facerender.data").joinpath("interop/facs_aus.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    changed = []
    for r in rows:
        f = faps.get(int(r["fap"]))
        assert f.std_min <= int(r["value"]) <= f.std_max, r
        if r["greta_value"] and int(r["greta_value"]) != int(r["value"]):
            assert r["note"], f"{r['au']} FAP {r['fap']} changed without a note"
            changed.append((r["au"], int(r["fap"])))
    assert sorted(changed) == [("AU17", 18), ("AU22", 6), ("AU22", 7), ("AU22", 8), ("AU22", 9), ("AU32", 14),
                               ("AU32", 47), ("AU35", 39), ("AU63", 19), ("AU63", 20), ("AU64", 21), ("AU64", 22),
                               ("AU7", 21), ("AU7", 22)]
    assert all(r["note"] for r in rows if r["au"] == "AU9")  # the constructed AU says why per FAP


def test_au9_is_built_from_nose_and_upper_lip_faps():
    au9 = facs.get("AU9").values
    moved = {faps.low_level()[i].name for i in np.flatnonzero(au9)}
    assert {"raise_nose", "stretch_l_nose", "stretch_r_nose", "lower_t_lip_lm", "lower_t_lip_rm"} <= moved
    assert au9[faps.index("raise_nose")] > 0 and au9[faps.index("lower_t_lip_lm")] < 0  # nose up, upper lip up
    # smaller than AU10 on the upper lip, as the nose wrinkler's labial slip is
    au10 = facs.get("AU10").values
    assert abs(au9[faps.index("lower_t_lip_lm")]) < abs(au10[faps.index("lower_t_lip_lm")])


# ------------------------------------------------------------------------------------ the FACS code

def test_a_facs_code_adds_its_aus_at_the_letters_intensities():
    got = evaluate("facs(6C + 12D)", library=LIB).values
    want = np.rint(0.6 * facs.get("AU6").values + 0.8 * facs.get("AU12").values)
    assert got.tolist() == want.astype(int).tolist()
    assert facs.state("6C+12D") == evaluate("facs(6C+12D)")
    # letters and spellings coders use
    assert evaluate("facs(AU6c + au12d)") == evaluate("facs(6C + 12D)")
    assert evaluate("facs(12)") == evaluate("AU12") == evaluate("facs(12E)")
    assert evaluate("facs(12A)") == FacialState(table_state("AU12", 0.2))


def test_sides_split_the_midline_so_left_plus_right_is_the_bilateral_au():
    for au in ("AU12", "AU1", "AU26", "AU22"):
        n = au[2:]
        assert evaluate(f"facs(L{n} + R{n})") == evaluate(au)
    left = evaluate("facs(L12)").values
    right_faps = [f.index for f in faps.low_level() if f.side == "right"]
    assert not left[right_faps].any()
    mid = faps.index("raise_b_midlip")
    assert left[mid] == np.rint(0.5 * facs.get("AU12").values[mid])


def test_aus_moving_the_same_fap_saturate_at_the_standard_range():
    # AU10 (-600), AU12 (-50) and AU22 (-600) all lower_t_lip_lm: -1250 is past the standard's -1200
    i = faps.index("lower_t_lip_lm")
    assert facs.linear(facs.parse_code("10+12+22"))[i] == -1250
    assert evaluate("facs(10 + 12 + 22)").values[i] == -1200
    # and the sentence's domain policy still applies to the result, like any state
    with pytest.raises(LanguageError, match="lower_t_lip_lm"):
        evaluate("facs(10 + 12 + 22)", domain="human")
    assert evaluate("facs(10 + 12 + 22)", domain="human", on_range="clip").values[i] == -600


@pytest.mark.parametrize("text, column, message", [
    ("facs(12 + 12)", 11, "AU12 appears twice"),
    ("facs(12 + L12)", 11, "AU12 appears twice"),
    ("facs(6C + 8C)", 11, "AU8 is not in the AU table"),
    ("facs(L51)", 6, "no left or right side"),
    ("facs(12F)", 8, "unexpected 'F'"),
    ("facs()", 6, "a FACS term such as 12D"),
    ("smile + facs(3)", 14, "AU3 is not in the AU table"),
])
def test_bad_codes_are_errors_at_the_term(text, column, message):
    with pytest.raises(LanguageError) as exc:
        evaluate(text)
    assert exc.value.column == column
    assert message in str(exc.value)


def test_facs_is_a_keyword_but_longer_names_are_not():
    with pytest.raises(LanguageError, match="keyword"):
        default_library().define("facs = smile")
    lib = default_library().define("facsimile = smile")
    assert evaluate("facsimile", library=lib) == evaluate("smile")


def test_parse_code_outside_the_language():
    terms = facs.parse_code("1+2+5B+L12C")
    assert [t.code for t in terms] == ["1E", "2E", "5B", "L12C"]
    with pytest.raises(facs.FacsError, match="not a FACS code"):
        facs.parse_code("6C++12")


# ------------------------------------------------------------------------------------------ the fit

# groups in which the table's AUs are linearly dependent (antagonists; five lid AUs in three lid
# dimensions): a mix with more than one of a group has several exact answers
GROUPS = [("AU34", "AU35"), ("AU38", "AU39"), ("AU51", "AU52"), ("AU53", "AU54"), ("AU55", "AU56"), ("AU61", "AU62"),
          ("AU5", "AU7", "AU43", "AU63", "AU64")]
SINGLE = [a for a in facs.table() if a not in facs.MERGED_IN_FIT and not any(a in g for g in GROUPS)]


@st.composite
def identifiable_mix(draw):
    chosen = draw(st.lists(st.sampled_from(SINGLE), min_size=1, max_size=8, unique=True))
    for g in GROUPS:
        pick = draw(st.sampled_from((None,) + g))
        if pick:
            chosen.append(pick)
    return {a: draw(st.floats(0.1, 1.0)) for a in chosen}


ROTATION = np.array([f.kind == "rotation" for f in faps.low_level()])


def small(residual, translation=1.0):
    """Within rounding: ``translation`` FAP units, or 1e-3 rad (100 units) for a rotation FAP, where the
    range-weighted fit may trade a rounding unit of a lip for a few 1e-5 rad of an eye."""
    return bool(np.all(np.abs(residual) <= np.where(ROTATION, 100.0, translation)))


def synth(mix):
    return np.rint(sum(k * facs.get(a).values for a, k in mix.items())).astype(np.int64)


@settings(max_examples=60, deadline=None)
@given(identifiable_mix())
def test_the_fit_recovers_random_non_negative_au_mixes(mix):
    fit = facs.fit(synth(mix), threshold=0.0)
    got = {a: fit.intensities.get(a, 0.0) for a in facs.table() if a not in facs.MERGED_IN_FIT}
    for a, v in got.items():
        assert abs(v - mix.get(a, 0.0)) < 0.02, (a, v, mix.get(a, 0.0))
    assert small(fit.residual, 2.0)  # only the rounding to whole FAP units is left
    assert fit.relative < 0.05  # rounding of the smallest mixes (0.1 x AU38 = 10, 10) is a few per cent


@settings(max_examples=40, deadline=None)
@given(st.dictionaries(st.sampled_from([a for a in facs.table() if a not in facs.MERGED_IN_FIT]),
                       st.floats(0.0, 1.0), min_size=1, max_size=10))
def test_any_mix_is_reproduced_even_where_the_intensities_are_not_unique(mix):
    fit = facs.fit(synth(mix), threshold=0.0)
    assert small(fit.residual, 2.0)
    for a, c in facs.ALTERNATIVES:  # FACS alternatives are never both reported
        assert not (fit.intensities.get(a, 0) > 0.01 and fit.intensities.get(c, 0) > 0.01)


def test_the_fit_tolerance_catches_a_real_change():
    mix = {"AU6": 0.6, "AU12": 0.8}
    fit = facs.fit(synth(mix))
    assert abs(fit.intensities["AU12"] - 0.8) < 1e-3  # far inside the 0.02 tolerance ...
    wrong = facs.fit(synth({"AU6": 0.6, "AU12": 0.85}))
    assert abs(wrong.intensities["AU12"] - 0.8) > 0.02  # ... and a 0.05 change is outside it
    assert fit.code == "6C+12D"


def test_the_fit_reports_what_the_aus_cannot_explain():
    only_ears = FacialState.from_dict({"raise_l_ear": 50})
    fit = facs.fit(only_ears)
    assert fit.intensities == {} and fit.relative == pytest.approx(1.0)
    assert fit.worst() == ("raise_l_ear", 50.0)
    assert facs.fit(FacialState.neutral()).relative == 0.0


def test_cli_eval_as_au():
    r = CliRunner().invoke(cli, ["eval", "facs(6C + 12D)", "--as", "au"])
    assert r.exit_code == 0, r.output
    assert "AU12  lip corner puller" in r.output and "FACS code: 6C+12D" in r.output
    assert "residual: 0.1%" in r.output or "residual: 0.0%" in r.output
    r = CliRunner().invoke(cli, ["eval", "joy", "--as", "au", "--json"])
    data = json.loads(r.output)
    assert data["intensities"]["AU12"] > 1.0 and 0 < data["residual_relative"] < 1
    r = CliRunner().invoke(cli, ["expressions", "--kind", "au"])
    assert r.output.count("\n") == len(facs.table())
