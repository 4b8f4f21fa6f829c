"""``facerender render`` and ``facerender sheet``: facial states to PNG files, written atomically."""
from __future__ import annotations

import click

from ._output import overwrite_option, refuse_existing
from ._state import SentenceCommand, resolve_state, state_options
from .model import detail_option, model_option, resolve_model_option

VIEW_HELP = "front, three-quarter-left, three-quarter-right, profile-left or profile-right"


def _check_output(path: str, overwrite: bool) -> None:
    """Fail before rendering if the PNG cannot be written, or exists without --overwrite (no render time lost)."""
    from pathlib import Path

    from ..imagefile import check_writable

    check_writable(Path(path), (".png",))
    refuse_existing(path, overwrite)


def _render_options(func):
    for option in reversed([
        click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
                     help="PNG file to write (an existing one only with --overwrite)."),
        click.option("--size", default="512", show_default=True, metavar="N|WxH",
                     help="Image size in pixels: 512 or 640x480 (16..2048 per side)."),
        click.option("--view", default="front", show_default=True, metavar="VIEW", help=f"Camera: {VIEW_HELP}."),
        click.option("--background", default="white", show_default=True, metavar="COLOUR",
                     help="white, black, gray, transparent (RGBA PNG) or #rrggbb."),
        click.option("--backend", type=click.Choice(["egl", "mesa", "osmesa"]), default=None,
                     help="Headless OpenGL backend (default: PYOPENGL_PLATFORM, else EGL, else OSMesa); "
                          "mesa = EGL on Mesa's llvmpipe even where a GPU is present."),
        click.option("--device", default=None, metavar="N|gpu|software",
                     help="EGL device to render on (default: FACERENDER_EGL_DEVICE, else the first GPU, else llvmpipe)."),
        detail_option,
        model_option,
    ]):
        func = option(func)
    return overwrite_option("OUTPUT")(func)


def _validate(size: str, view: str, background: str, detail: str = "full") -> None:
    from ..render import check_detail, get_view, parse_background, parse_size

    parse_size(size)
    get_view(view)
    parse_background(background)
    check_detail(detail)


@click.command("render", cls=SentenceCommand)
@click.argument("expr", required=False)
@_render_options
@state_options
def render(expr, output, size, view, background, backend, device, detail, faps_text, library_files, domain,
           on_range, overwrite, model_spec=None) -> None:
    """Render the expression EXPR (or --faps values) of the default face (or --model's) to a PNG.

    \b
    Examples:
      facerender render joy -o joy.png
      facerender render joy --model ada -o ada_joy.png     # a shipped identity (facerender model list)
      facerender render --faps open_jaw=600 -o open.png --size 256
      facerender render "0.5 * joy" --view three-quarter-left --background transparent -o joy34.png
      facerender render joy -o joy.png --overwrite       # replace joy.png (refused without the flag)
    """
    from ..render import get_renderer
    from ..render import render as render_state
    from ..imagefile import write_png

    _validate(size, view, background, detail)
    _check_output(output, overwrite)
    face = resolve_model_option(model_spec)
    state = resolve_state(expr, faps_text, library_files, domain, on_range)
    image = render_state(state, size=size, view=view, background=background, backend=backend, device=device,
                         detail=detail, model=face)
    write_png(output, image)
    click.echo(f"wrote {output} ({image.shape[1]}x{image.shape[0]}, {get_renderer(model=face).backend})")


@click.command("sheet", cls=SentenceCommand)
@click.argument("exprs", nargs=-1, metavar="EXPR...")
@_render_options
@click.option("--labels/--no-labels", default=True, show_default=True, help="Write each expression under its image.")
@click.option("--cols", type=click.IntRange(min=1), default=None, help="Images per row (default: a near-square grid).")
@click.option("--title", default=None, help="A title line above the grid.")
@state_options
def sheet(exprs, output, size, view, background, backend, device, detail, labels, cols, title, faps_text,
          library_files, domain, on_range, overwrite, model_spec=None) -> None:
    """Render several expressions as one labelled contact sheet (PNG).

    --faps, when given, is applied on top of every EXPR (or, with no EXPR, makes a single cell).

    \b
    Examples:
      facerender sheet joy sadness anger fear disgust surprise -o basic.png --cols 3
      facerender sheet joy "0.5 * joy" "2 * joy" -o amounts.png --size 256
      facerender sheet neutral joy anger --model ada -o ada.png
    """
    from ..render import parse_background
    from ..render import render as render_state
    from ..imagefile import write_png
    from ..sheet import make_sheet
    from ._state import load_library

    _validate(size, view, background, detail)
    _check_output(output, overwrite)
    if not exprs and not faps_text:
        raise click.UsageError("give at least one EXPR (or --faps)")
    face = resolve_model_option(model_spec)
    library = load_library(library_files)
    items = list(exprs) or [None]
    states = [resolve_state(e, faps_text, library=library, domain=domain, on_range=on_range) for e in items]
    images = [render_state(s, size=size, view=view, background=background, backend=backend, device=device,
                           detail=detail, model=face) for s in states]
    names = [e if e else f"--faps {faps_text}" for e in items]
    if faps_text and exprs:
        names = [f"{n} + {faps_text}" for n in names]
    bg_rgb, transparent = parse_background(background)
    sheet_bg = (255, 255, 255) if transparent else bg_rgb
    ink = (20, 20, 20) if 0.299 * sheet_bg[0] + 0.587 * sheet_bg[1] + 0.114 * sheet_bg[2] > 128 else (235, 235, 235)
    sheet_image = make_sheet(images, labels=names if labels else None, cols=cols, background=sheet_bg,
                             label_color=ink, title=title)
    write_png(output, sheet_image)
    click.echo(f"wrote {output} ({len(images)} image{'' if len(images) == 1 else 's'}, {sheet_image.shape[1]}x{sheet_image.shape[0]})")
