"""The packaged FAP table: complete, consistent with the reference, look-ups and errors."""
import numpy as np
import pytest

from facerender import faps
from facerender.errors import FacerenderError


def test_table_has_68_faps_in_order():
    assert [f.number for f in faps.table()] == list(range(1, 69))
    assert len(faps.low_level()) == faps.N_FAPS == 66
    assert faps.low_level()[0].name == "open_jaw"


def test_lookup_by_number_name_and_digit_string():
    assert faps.get(3) is faps.get("open_jaw") is faps.get("OPEN_JAW") is faps.get("3")
    assert faps.index("pull_r_ear") == 65


def test_translation_vectors_are_unit_and_rotations_have_axes():
    for f in faps.low_level():
        if f.kind in ("translation", "rotation"):
            assert np.isclose(np.linalg.norm(f.vector), 1.0), f.name


def test_mirrored_pairs_point_outward():
    assert faps.get("stretch_l_cornerlip").vector[0] > 0 > faps.get("stretch_r_cornerlip").vector[0]
    assert faps.get("squeeze_l_eyebrow").vector[0] < 0 < faps.get("squeeze_r_eyebrow").vector[0]


def test_unidirectional_ranges_start_at_zero():
    lo, hi = faps.std_range()
    for f, a, b in zip(faps.low_level(), lo, hi):
        assert a < b, f.name
        if not f.bidirectional:
            assert a == 0, f.name


@pytest.mark.parametrize("bad", ["opn_jaw", 0, 69, "", 3.5, True])
def test_unknown_keys_raise_project_error(bad):
    with pytest.raises(FacerenderError):
        faps.get(bad)


def test_did_you_mean():
    with pytest.raises(FacerenderError, match="did you mean open_jaw"):
        faps.get("opn_jaw")


def test_high_level_fap_has_no_state_index():
    with pytest.raises(FacerenderError, match="high-level"):
        faps.index("viseme")


def test_top_level_api_is_lazy_and_complete():
    import subprocess
    import sys

    code = (
        "import sys, facerender as fr\n"
        "assert 'facerender.algebra' not in sys.modules and 'pyrender' not in sys.modules\n"
        "s = fr.FacialState.from_dict({'open_jaw': 300})\n"
        "assert fr.amplify(s, 2).values[0] == 600\n"
        "assert callable(fr.render) and hasattr(fr.render, 'Renderer')\n"
        "assert fr.evaluate('2 * {open_jaw: 100}').values[0] == 200\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_cli_passes_on_a_commands_exit_code(monkeypatch):
    import click

    from facerender import cli

    @click.command()
    @click.pass_context
    def failing(ctx):
        ctx.exit(3)

    monkeypatch.setitem(cli.COMMANDS, "failing", ("tests.none", "x", "test"))
    monkeypatch.setattr(cli.LazyGroup, "get_command", lambda self, ctx, name: failing if name == "failing" else None)
    assert cli.main(["failing"]) == 3
