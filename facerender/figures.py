"""The paper's figures 2-7 (Paradiso, *An Algebra of Facial Expressions*) re-made on our face.

Each figure is a row of face panels with (a), (b), ... captions, laid out by :func:`facerender.sheet.make_sheet`.
Every panel is a sentence of the expression language, so a figure says exactly which algebra it shows.
Negations and amplifications can leave the standard's range (a negated smile asks for ``open_jaw < 0``);
the figures evaluate with ``on_range="clip"``: values are clipped to the standard's range, the policy
the paper's own player implies (a jaw cannot open upwards). ``docs/figures.md`` discusses each figure.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import FacerenderError


class FigureError(FacerenderError, ValueError):
    """An unknown figure id or panel."""


@dataclass(frozen=True)
class Panel:
    """One face of a figure: the sentence rendered and its caption (after the (a), (b) letter)."""

    sentence: str
    caption: str
    view: str = "front"


@dataclass(frozen=True)
class FigureSpec:
    """A figure of the paper: id (fig2 ... fig7), title and its panels, left to right."""

    id: str
    title: str
    panels: tuple[Panel, ...]
    on_range: str = "clip"


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("fig2", "Fig. 2 - the sum: anger, smile, anger +0.5 smile, neutral", (
        Panel("anger", "anger"),
        Panel("smile", "smile"),
        Panel("anger +[0.5] smile", "anger +0.5 smile"),
        Panel("neutral", "neutral"),
    )),
    FigureSpec("fig3", "Fig. 3 - the amplifier: a smile and the smile amplified by w = 2", (
        Panel("smile", "smile"),
        Panel("2 * smile", "2 · smile"),
    )),
    FigureSpec("fig4", "Fig. 4 - attenuation and negation: 0.5 anger, -smile, -anger", (
        Panel("0.5 * anger", "0.5 · anger"),
        Panel("-1 * smile", "-1 · smile (paper: reads as sad)"),
        Panel("-1 * anger", "-1 · anger (paper: reads as surprised)"),
    )),
    FigureSpec("fig5", "Fig. 5 - the overlapper with masks: smile and anger, mouth and eyes/brows swapped", (
        Panel("smile[mouth] & anger[eyes, brows]", "smile[mouth] Ω anger[eyes, brows]"),
        Panel("anger[mouth] & smile[eyes, brows]", "anger[mouth] Ω smile[eyes, brows]"),
    )),
    FigureSpec("fig6", "Fig. 6 - -1.3 (N Ω A[brows]): anger's brows over neutral, negated and amplified", (
        Panel("neutral & anger[brows]", "N Ω A[brows]"),
        Panel("-1.3 * (neutral & anger[brows])", "-1.3 · (N Ω A[brows])"),
    )),
    FigureSpec("fig7", "Fig. 7 - the asymmetric smile (2 E)[left] Ω E[right], E = smile", (
        Panel("smile", "E = smile"),
        Panel("(2 * smile)[left] & smile[right]", "(2 · E)[left] Ω E[right]"),
    )),
)


def figure_ids() -> tuple[str, ...]:
    """The ids of the paper's figures, in order (fig2 ... fig7)."""
    return tuple(f.id for f in FIGURES)


def spec(figure_id: str) -> FigureSpec:
    """The spec of one figure; an unknown id raises FigureError listing the known ones."""
    for f in FIGURES:
        if f.id == str(figure_id).strip().lower():
            return f
    raise FigureError(f"unknown figure {figure_id!r}; the paper's figures are {', '.join(figure_ids())}")


def panel_states(figure_id: str) -> list:
    """The FacialStates of a figure's panels (evaluated with the figure's range policy)."""
    from .language import evaluate

    fig = spec(figure_id)
    return [evaluate(p.sentence, on_range=fig.on_range) for p in fig.panels]


def make_figure(figure_id: str, panel_size: int = 256) -> np.ndarray:
    """One figure as an (H, W, 3) uint8 image: panels in a row, captioned (a), (b), ... below."""
    from .render import render
    from .sheet import make_sheet

    fig = spec(figure_id)
    states = panel_states(figure_id)
    images = [render(s, size=panel_size, view=p.view, background="white") for s, p in zip(states, fig.panels)]
    labels = [f"({chr(ord('a') + i)}) {p.caption}" for i, p in enumerate(fig.panels)]
    return make_sheet(images, labels, columns=len(images), title=fig.title)
