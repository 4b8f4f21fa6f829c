"""The expression library: the packaged data's content and provenance, user files, and the CLI commands."""
import json

import numpy as np
import pytest

from facerender import domains, faps
from facerender.cli import main
from facerender.language import Definition, LanguageError, evaluate
from facerender.library import Expression, Library, default_library

BASIC = ["neutral", "smile", "joy", "sadness", "anger", "fear", "disgust", "surprise"]
VISEMES = ["viseme_pbm", "viseme_fv", "viseme_th", "viseme_td", "viseme_kg", "viseme_ch", "viseme_sz",
           "viseme_nl", "viseme_r", "viseme_aa", "viseme_e", "viseme_i", "viseme_q", "viseme_u"]


@pytest.fixture(scope="module")
def lib():
    return default_library()


def value(lib, name, fap):
    return lib.lookup(name).state[fap]


# ---------------------------------------------------------------- packaged data

def test_packaged_names_and_provenance(lib):
    for name in BASIC + VISEMES:
        entry = lib.lookup(name)
        assert isinstance(entry, Expression), name
        assert entry.description and entry.source, name
    assert [e.name for e in lib.expressions() if e.kind == "viseme"] == VISEMES
    assert lib.lookup("neutral").state.values.tolist() == [0] * 66
    assert lib.describe("asym").startswith("Asymmetric expression")


def test_every_packaged_expression_is_a_plausible_human_face(lib):
    human = domains.get("human")
    for e in lib.expressions():
        assert human.contains(e.state.values), e.name


def test_basic_expressions_move_what_the_sources_agree_on(lib):
    brows = ["raise_l_i_eyebrow", "raise_r_i_eyebrow", "raise_l_m_eyebrow", "raise_r_m_eyebrow"]
    assert all(value(lib, "anger", f) < 0 for f in brows)  # all three sources lower the brows
    assert all(value(lib, "surprise", f) > 0 for f in brows + ["raise_l_o_eyebrow", "raise_r_o_eyebrow"])
    # sadness: the inner brow rises most (AU1; the sources agree), the outer end not above it
    assert value(lib, "sadness", "raise_l_i_eyebrow") > max(0, value(lib, "sadness", "raise_l_o_eyebrow"))
    assert value(lib, "fear", "close_t_l_eyelid") < 0 and value(lib, "surprise", "close_t_l_eyelid") < 0
    for e in ("smile", "joy"):
        assert value(lib, e, "raise_l_cornerlip") > 0 and value(lib, e, "raise_r_cornerlip") > 0
    for e in ("sadness", "disgust"):
        assert value(lib, e, "raise_l_cornerlip") < 0
    assert value(lib, "joy", "lift_l_cheek") > 0 and value(lib, "smile", "lift_l_cheek") == 0


def test_smile_is_closed_mouthed_and_symmetric(lib):
    s = lib.lookup("smile").state
    assert s["open_jaw"] == 0
    # the inner lips move together: the lower lip rises at least as much as the upper one does
    assert -s["lower_t_midlip"] <= s["raise_b_midlip"]
    for left, right in [(6, 7), (8, 9), (10, 11), (12, 13), (53, 54), (57, 58), (59, 60)]:
        assert s[left] == s[right]


def test_visemes_are_low_level_mouth_vectors(lib):
    mouth_and_tongue = {f.number for f in faps.low_level() if f.group in (2, 6, 8)}
    for name in VISEMES:
        s = lib.lookup(name).state
        assert s, name
        assert set(faps.get(k).number for k in s.to_dict()) <= mouth_and_tongue, name
    jaws = {n: value(lib, n, "open_jaw") for n in VISEMES}
    assert max(jaws, key=jaws.get) == "viseme_aa"
    assert jaws["viseme_pbm"] == 0 and value(lib, "viseme_pbm", "raise_b_midlip") > 0
    assert value(lib, "viseme_u", "stretch_l_cornerlip") < 0 < value(lib, "viseme_i", "stretch_l_cornerlip")


def test_default_library_is_a_fresh_copy_each_time():
    a = default_library()
    a.define("mine = 2 * smile")
    assert "mine" in a and "mine" not in default_library()


# ---------------------------------------------------------------- user files

def test_load_definitions_file_with_comments_and_continuations(tmp_path):
    f = tmp_path / "mine.fr"
    f.write_text("# a small grin\n"
                 "grin(w=1) = w * smile[mouth]   # trailing comment\n"
                 "\n"
                 "# grin and frown\n"
                 "mixed(v=0.5) =\n"
                 "    grin(2) +[v]\n"
                 "    anger[brows]\n"
                 "fixed = {open_jaw: 120}\n", encoding="utf-8")
    lib = default_library().load(f)
    assert lib.describe("grin") == "a small grin"
    assert lib.describe("mixed") == "grin and frown"
    assert isinstance(lib.lookup("mixed"), Definition) and lib.lookup("mixed").signature == "mixed(v=0.5)"
    assert evaluate("mixed(0.25)", library=lib) == evaluate("(2 * smile[mouth]) +[0.25] anger[brows]")
    assert evaluate("fixed", library=lib)["open_jaw"] == 120
    assert evaluate("fixed()", library=lib)["open_jaw"] == 120


def test_errors_in_a_file_name_the_file_and_line(tmp_path):
    f = tmp_path / "bad.fr"
    f.write_text("ok = smile\n\n# broken\nbroken(E) = E +\n", encoding="utf-8")
    with pytest.raises(LanguageError) as info:
        default_library().load(f)
    text = str(info.value)
    assert text.startswith(f"{f}: line 4, column 16: the definition ends too early")
    assert "broken(E) = E +" in text


@pytest.mark.parametrize("text, fragment", [
    ("a = b\nb = a\n", "recursive definition: a -> b -> a"),
    ("loop(E) = loop(E) + E\n", "recursive definition: loop -> loop"),
    ("smile = joy\n", "'smile' is already defined (expressions.csv, line 3)"),
    ("x = 1 * joy\nx = 2 * joy\n", "'x' is already defined"),
    ("blend = joy\n", "keyword"),
    ("f(E, E) = E\n", "appears twice"),
    ("f(a=1, b) = b\n", "without a default follows"),
    ("f(E) = E + smlie\n", "did you mean smile"),
    ("  f = joy\n", "indented line"),
    ("f = joy[mouth\n", "ends too early"),
])
def test_bad_definition_files(text, fragment):
    lib = default_library()
    with pytest.raises(LanguageError) as info:
        lib.load_text(text, source="user.fr")
    assert fragment in str(info.value)
    assert "f" not in lib or lib.lookup("f") is None  # a bad file adds nothing


def test_load_csv_expressions(tmp_path):
    f = tmp_path / "mine.csv"
    f.write_text('name,kind,description,faps,source\n'
                 'gape,user,jaw wide open,"{open_jaw: 900, 5: -300}",measured on my face\n', encoding="utf-8")
    lib = default_library().load(f)
    assert lib.describe("gape") == "jaw wide open"
    assert evaluate("gape", library=lib).to_dict() == {"open_jaw": 900, "raise_b_midlip": -300}


@pytest.mark.parametrize("content, fragment", [
    ("name,faps\nx,{}\n", "missing columns kind, description, source"),
    ('name,kind,description,faps,source\nx,user,d,"{open_jow: 1}",s\n', "line 2"),
    ('name,kind,description,faps,source\nx,user,d,"{open_jaw: 99999}",s\n', "outside the standard domain"),
    ('name,kind,description,faps,source\n2x,user,d,{},s\n', "not a valid name"),
    ('name,kind,description,faps,source\nx,user,d,smile,s\n', "FAP literal"),
])
def test_bad_csv_files(tmp_path, content, fragment):
    f = tmp_path / "bad.csv"
    f.write_text(content, encoding="utf-8")
    with pytest.raises(LanguageError, match=None) as info:
        default_library().load(f)
    assert fragment in str(info.value)


def test_unreadable_library_files(tmp_path):
    with pytest.raises(LanguageError, match="not found"):
        default_library().load(tmp_path / "missing.fr")
    with pytest.raises(LanguageError, match="directory"):
        default_library().load(tmp_path)
    (tmp_path / "latin1.fr").write_bytes(b"caf\xe9 = joy\n")
    with pytest.raises(LanguageError, match="UTF-8"):
        default_library().load(tmp_path / "latin1.fr")


def test_python_api_adds_expressions():
    from facerender.algebra import FacialState

    lib = Library().add_expression("j", FacialState.from_dict({"open_jaw": 5}), "five")
    assert lib.names() == ("j",) and lib.describe("j") == "five"
    with pytest.raises(LanguageError, match="FacialState"):
        lib.add_expression("k", {"open_jaw": 5})


# ---------------------------------------------------------------- commands

def run(capsys, *args):
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_eval_command_prints_nonzero_faps_by_name(capsys):
    code, out, _ = run(capsys, "eval", "2 * {open_jaw: 100, raise_l_cornerlip: -20}")
    assert code == 0
    assert out.split("\n")[:2] == ["  3  open_jaw                   200", " 12  raise_l_cornerlip          -40"]
    code, out, _ = run(capsys, "eval", "neutral")
    assert "neutral" in out


def test_eval_command_json_has_all_66_faps(capsys):
    code, out, _ = run(capsys, "eval", "asym(smile)", "--json")
    data = json.loads(out)
    assert code == 0 and list(data) == list(faps.names())
    assert np.array_equal(list(data.values()), evaluate("asym(smile)").values)


def test_eval_command_domain_options_and_errors(capsys):
    code, _, err = run(capsys, "eval", "8 * surprise")
    assert code == 1 and "outside the standard domain" in err and "^" in err
    code, out, _ = run(capsys, "eval", "8 * surprise", "--domain", "human", "--on-range", "clip", "--json")
    assert code == 0 and domains.get("human").contains(list(json.loads(out).values()))
    code, _, err = run(capsys, "eval", "smle")
    assert code == 1 and "did you mean smile" in err and "Traceback" not in err


def test_commands_take_a_library_file(tmp_path, capsys):
    f = tmp_path / "w.fr"
    f.write_text("# my grin\ngrin(w=1) = w * smile[mouth]\n", encoding="utf-8")
    code, out, _ = run(capsys, "eval", "grin(2)", "--library", str(f))
    assert code == 0 and "raise_l_cornerlip" in out
    code, out, _ = run(capsys, "expressions", "--library", str(f))
    assert code == 0 and "grin(w=1)" in out and "my grin" in out


def test_expressions_command_lists_names_with_descriptions(capsys):
    code, out, _ = run(capsys, "expressions")
    assert code == 0
    lines = out.strip().split("\n")
    listed = [line.split()[0] for line in lines]
    for name in BASIC + VISEMES:
        assert name in listed
    assert any(line.startswith("asym(E, w=2)") for line in lines)
    code, out, _ = run(capsys, "expressions", "--kind", "viseme")
    assert [line.split()[0] for line in out.strip().split("\n")] == VISEMES


# -- the packaged library is parsed on first use (cold start): same entries, same errors as reading it whole

def test_packaged_library_parsed_on_first_use_equals_the_library_read_whole():
    from facerender.library import _packaged_eager, _packaged_library

    lazy, eager = _packaged_library(lazy=True), _packaged_eager()
    assert lazy.names() == eager.names() and len(lazy.names()) > 60
    assert lazy._origins == eager._origins
    for name in eager.names():
        assert lazy.lookup(name) == eager.lookup(name), name
    assert lazy.expressions() == eager.expressions() and lazy.definitions() == eager.definitions()
    assert [lazy.describe(n) for n in lazy.names()] == [eager.describe(n) for n in eager.names()]


def test_a_sentence_parses_only_the_library_words_it_uses():
    from facerender.library import _Pending, _packaged_library

    lib = _packaged_library(lazy=True)
    pending = {n: e for n, e in lib._entries.items() if isinstance(e, _Pending)}
    assert len(pending) == len(lib.names())  # nothing parsed at load
    evaluate("asym(joy)", library=lib.copy())  # a word and the expression it is given
    parsed = sorted(n for n, e in pending.items() if e._entry is not None)
    assert parsed == ["asym", "joy"]


def test_a_bad_packaged_row_or_word_fails_on_use_with_the_message_a_whole_read_gives():
    csv_text = 'name,kind,description,faps,source\nok,user,d,"{open_jaw: 10}",s\nx,user,d,"{open_jow: 1}",s\n'
    lazy = Library()
    lazy._load_csv(csv_text, "expressions.csv", lazy=True)
    with pytest.raises(LanguageError) as whole:
        Library()._load_csv(csv_text, "expressions.csv")
    with pytest.raises(LanguageError) as on_use:
        evaluate("x", library=lazy)
    assert str(on_use.value) == str(whole.value) and "line 3" in str(whole.value)
    assert evaluate("ok", library=lazy)["open_jaw"] == 10

    words = "# fine\nfine = ok\n\nbad(E) = E +\n"
    lazy._load_words_lazily(words, "words.fr")
    eager = Library()
    eager._load_csv(csv_text.rsplit("x,", 1)[0], "expressions.csv")
    with pytest.raises(LanguageError) as whole:
        eager.load_text(words, "words.fr")
    with pytest.raises(LanguageError) as on_use:
        evaluate("bad(ok)", library=lazy)
    assert str(on_use.value) == str(whole.value)
    assert "words.fr: line 4" in str(on_use.value)
    assert evaluate("fine", library=lazy)["open_jaw"] == 10 and lazy.describe("fine") == "fine"


def test_user_definitions_on_the_packaged_words_still_find_cycles_and_unknown_names():
    lib = default_library()
    with pytest.raises(LanguageError, match="recursive definition: a -> b -> a"):
        lib.load_text("a = asym(b)\nb = partial(a, 0.5)\n", source="user.fr")
    with pytest.raises(LanguageError, match="did you mean"):
        lib.load_text("c = asym(smlie)\n", source="user.fr")
    lib.load_text("lopsided = asym(smile, 1.5)\n", source="user.fr")
    assert evaluate("lopsided", library=lib) == evaluate("asym(smile, 1.5)")


def test_a_library_with_pending_entries_pickles_and_deep_copies_as_the_whole_read_one():
    import copy
    import pickle

    from facerender.library import _packaged_eager

    lib = default_library().load_text("lopsided = asym(smile, 1.5)\n", source="user.fr")
    eager = _packaged_eager()
    for clone in (pickle.loads(pickle.dumps(lib)), copy.deepcopy(lib)):
        assert clone.names() == lib.names() and clone._origins == lib._origins
        assert [clone.lookup(n) for n in eager.names()] == [eager.lookup(n) for n in eager.names()]
        assert evaluate("lopsided", library=clone) == evaluate("asym(smile, 1.5)")


def test_a_pending_expression_must_make_a_state():
    lib = Library().add_pending_expression("odd", lambda: {"open_jaw": 1})
    with pytest.raises(LanguageError, match="a FacialState is needed, not dict"):
        lib.lookup("odd")
