"""The paper's figures 2-7: specs, layout, the ``figures paper`` command, and each figure kept as a golden."""
import numpy as np
import pytest

from facerender import faps
from facerender import figures as F
from facerender import golden as G
from facerender.cli import main


def test_figure_ids_and_unknown_figure():
    assert F.figure_ids() == ("fig2", "fig3", "fig4", "fig5", "fig6", "fig7")
    with pytest.raises(F.FigureError, match="unknown figure 'fig8'.*fig2, fig3"):
        F.spec("fig8")


def test_panel_states_are_the_papers_algebra():
    """The sentences evaluate to what the paper's operators say (spot checks on single FAPs)."""
    i = faps.index
    anger, smile, sum_, neutral = F.panel_states("fig2")
    assert not neutral.values.any()
    k = i("raise_l_cornerlip")
    assert sum_.values[k] == round(0.5 * anger.values[k] + 0.5 * smile.values[k])
    s, s2 = F.panel_states("fig3")
    assert np.array_equal(s2.values, 2 * s.values)
    _, neg_smile, neg_anger = F.panel_states("fig4")
    assert np.array_equal(neg_smile.values, -smile.values) and np.array_equal(neg_anger.values, -anger.values)
    a, b = F.panel_states("fig5")
    assert a.values[i("raise_l_cornerlip")] == smile.values[i("raise_l_cornerlip")]  # smile's mouth
    assert a.values[i("raise_l_i_eyebrow")] == anger.values[i("raise_l_i_eyebrow")]  # anger's brows
    assert b.values[i("raise_b_midlip")] == anger.values[i("raise_b_midlip")]
    assert b.values[i("raise_l_i_eyebrow")] == smile.values[i("raise_l_i_eyebrow")]
    brows, neg = F.panel_states("fig6")
    assert brows.values[i("raise_l_m_eyebrow")] == anger.values[i("raise_l_m_eyebrow")] < 0
    assert neg.values[i("raise_l_m_eyebrow")] == round(-1.3 * anger.values[i("raise_l_m_eyebrow")]) > 0
    assert not neg.values[[i("raise_b_midlip"), i("close_t_l_eyelid")]].any()  # only the brows
    e, asym = F.panel_states("fig7")
    assert asym.values[i("raise_l_cornerlip")] == 2 * e.values[i("raise_l_cornerlip")]
    assert asym.values[i("raise_r_cornerlip")] == e.values[i("raise_r_cornerlip")]


@pytest.mark.parametrize("figure_id", F.figure_ids())
def test_paper_figure(golden, figure_id):
    golden.figure(figure_id)


def test_layout_is_one_row_of_captioned_panels():
    img = F.make_figure("fig3", panel_size=64)
    n = len(F.spec("fig3").panels)
    assert img.dtype == np.uint8 and img.shape[1] == n * 64 + (n + 1) * 8
    assert img.shape[0] > 64 + 16  # title and caption rows around the panels


def test_figures_command_writes_what_the_golden_holds(tmp_path, capsys):
    assert main(["figures", "paper", "-o", str(tmp_path), "--only", "fig6"]) == 0
    assert "wrote" in capsys.readouterr().out
    made = G.read_png(tmp_path / "fig6.png")
    gold = G.GoldenStore("golden_images").load("figures/fig6")
    assert G.compare(made, gold.image, actual_signature=G.current_signature(),
                     expected_signature=gold.signature).passed
