"""Sentences that start with "-" (the paper's negations) reach the commands as sentences, not options."""
import json

import pytest

from facerender.cli import main
from facerender.language import evaluate


def test_eval_takes_the_papers_negated_overlap(capsys):
    assert main(["eval", "-1.3 * (neutral & anger[brows])", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    expected = evaluate("-1.3 * (neutral & anger[brows])").to_dict()
    assert {k: v for k, v in printed.items() if v} == expected


def test_options_after_and_before_a_negative_sentence(capsys):
    assert main(["eval", "--json", "-smile"]) == 0
    assert json.loads(capsys.readouterr().out)["stretch_l_cornerlip"] == -evaluate("smile").to_dict()["stretch_l_cornerlip"]


def test_sheet_keeps_the_order_of_mixed_sentences():
    from facerender.commands.render import sheet

    ctx = sheet.make_context("sheet", ["joy", "-1 * smile", "-o", "s.png", "smile", "-open_smile", "--size", "32"])
    assert ctx.params["exprs"] == ("joy", "-1 * smile", "smile", "-open_smile")
    assert ctx.params["output"] == "s.png" and ctx.params["size"] == "32"


def test_sentences_starting_like_short_options_stay_sentences(tmp_path, capsys):
    words = tmp_path / "u.fr"
    words.write_text("happy(E) = 2 * E\n")
    assert main(["eval", "--library", str(words), "-happy({open_jaw: 0, raise_l_cornerlip: 10})"]) == 0
    assert "raise_l_cornerlip" in capsys.readouterr().out


def test_misspelt_long_options_are_still_reported(capsys):
    assert main(["render", "joy", "--sise", "64", "-o", "x.png"]) != 0
    assert "No such option '--sise'" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["eval", "-"], ["eval", "-1 *"]])
def test_a_bad_negative_sentence_is_a_language_error(argv, capsys):
    assert main(argv) == 1
    assert "facerender: error: line 1" in capsys.readouterr().err
