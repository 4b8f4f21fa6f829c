"""``facerender animate``: a stream sentence, an expression's onset-hold-offset, or a .fap file, to GIF, MP4 or .fap."""
from __future__ import annotations

import click

from ._output import overwrite_option, refuse_existing
from ._state import SentenceCommand, StateInputError, resolve_state, state_options
from .model import detail_option, model_option, resolve_model_option

FORMATS = (".gif", ".mp4", ".fap", ".glb")


@click.command("animate", cls=SentenceCommand)
@click.argument("expr", required=False, metavar="SENTENCE")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Output file: .gif, .mp4 (H.264), .fap (the FAP stream itself, not rendered) or .glb "
                   "(glTF: the face with morph targets and joints, and an animation driving them).")
@click.option("--fap", "fap_file", type=click.Path(dir_okay=False), default=None,
              help="Play this .fap file instead of an expression envelope.")
@click.option("--blendshapes", "blendshape_file", type=click.Path(dir_okay=False), default=None,
              help="Play this ARKit / Live Link Face blendshape CSV (docs/interop.md).")
@click.option("--onset", type=click.FloatRange(min=0), default=0.4, show_default=True, help="Seconds from neutral to apex.")
@click.option("--hold", type=click.FloatRange(min=0), default=0.8, show_default=True, help="Seconds at the apex.")
@click.option("--offset", type=click.FloatRange(min=0), default=0.4, show_default=True, help="Seconds back to neutral.")
@click.option("--fps", type=click.FloatRange(min=1, max=120), default=None,
              help="Frames per second [default: 25, or the stream's own rate]; a stream at another rate is "
                   "resampled (linear interpolation, rounded once).")
@click.option("--easing", type=click.Choice(["smooth", "linear", "step"]), default="smooth", show_default=True)
@click.option("--unset", type=click.Choice(["hold", "reset"]), default="hold", show_default=True,
              help="For --fap: a FAP not set in a frame keeps its value (hold) or returns to 0 (reset).")
@click.option("--size", default="256", show_default=True, metavar="N|WxH", help="Frame size in pixels.")
@click.option("--view", default="front", show_default=True, metavar="VIEW",
              help="front, three-quarter-left, three-quarter-right, profile-left or profile-right.")
@click.option("--background", default="white", show_default=True, metavar="COLOUR", help="white, black, gray or #rrggbb.")
@click.option("--backend", type=click.Choice(["egl", "mesa", "osmesa"]), default=None,
              help="Headless OpenGL backend (mesa = EGL on Mesa's llvmpipe even where a GPU is present).")
@click.option("--device", default=None, metavar="N|gpu|software",
              help="EGL device to render on (default: FACERENDER_EGL_DEVICE, else the first GPU, else llvmpipe).")
@detail_option
@overwrite_option("OUTPUT", alias="--no-overwrite", alias_means=False)
@model_option
@state_options
def animate(expr, output, fap_file, blendshape_file, onset, hold, offset, fps, easing, unset, size, view, background,
            backend, device, detail, overwrite, faps_text, library_files, domain, on_range, model_spec=None) -> None:
    """Play SENTENCE to GIF/MP4/.fap: a stream as it is, a facial state from neutral to its apex and back.

    A stream sentence uses fap("file.fap"), envelope(E, onset, hold, offset), keys(t: S, ...), the time
    operators (A ; B, A >> t, A[t0:t1], speed, repeat, reverse) and the algebra frame by frame
    (docs/language.md, streams). --onset/--hold/--offset shape a state's envelope only.

    \b
    Examples:
      facerender animate joy -o joy.gif
      facerender animate joy -o joy.gif --overwrite     # replace joy.gif (refused without the flag)
      facerender animate "asym(smile)" --onset 0.2 --hold 1 --offset 0.5 -o asym.mp4 --size 512
      facerender animate 'fap("talk.fap")[mouth] & envelope(joy, 0.3, 2, 0.5)[~mouth]' -o talk_joy.mp4
      facerender animate 'envelope(joy) ;[0.3] envelope(sadness)' -o mood.gif
      facerender animate --fap talk.fap -o talk.mp4
      facerender animate --blendshapes take.csv -o take.mp4
      facerender animate surprise -o surprise.fap
      facerender animate --fap talk.fap -o talk.glb       # plays in Blender, three.js, <model-viewer>
      facerender animate joy --model chidi -o chidi_joy.gif   # a shipped identity (facerender model list)
    """
    from pathlib import Path

    import numpy as np

    from .. import animate as anim
    from ..errors import FacerenderError
    from ..fapfile import check_domain, read_fap, write_fap

    out = Path(output)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise click.BadParameter(f"{output}: the output must end in {', '.join(FORMATS)}", param_hint="-o")
    if sum(map(bool, (fap_file, blendshape_file, expr or faps_text))) > 1:
        raise click.UsageError("give one source: EXPR/--faps, --fap FILE or --blendshapes FILE, not both")
    refuse_existing(out, overwrite)
    face = resolve_model_option(model_spec)
    if blendshape_file:
        from ..interop import blendshapes

        from .. import domains

        take = blendshapes.read_csv(blendshape_file, fps=fps)
        values = domains.check(take.faps(), domain, on_range, what=blendshape_file)  # before any frame is rendered
        rate = take.fps
        if not 1 <= rate <= 120:
            raise FacerenderError(f"{blendshape_file}: frame rate {rate:g} is outside 1..120 fps; give --fps")
    elif fap_file:
        stream = read_fap(fap_file, unset=unset)
        values, rate = check_domain(stream, domain, on_range), fps or stream.fps  # before any frame is rendered
        if not 1 <= rate <= 120:
            raise FacerenderError(f"{fap_file}: frame rate {rate:g} is outside 1..120 fps; give --fps to play it")
    else:
        if not expr and not faps_text:
            raise StateInputError("give an expression or stream sentence (e.g. joy), --faps name=value,..., "
                                  "--fap FILE.fap or --blendshapes TAKE.csv")
        stream = _stream_of(expr, faps_text, library_files, domain, on_range, fps)
        if stream is not None:
            _no_envelope_options(click.get_current_context())
            values, rate = stream.values, stream.fps
        else:
            state = resolve_state(expr, faps_text, library_files, domain, on_range)
            rate = fps or 25.0
            values = anim.envelope(state, onset, hold, offset, fps=rate, easing=easing)
    if suffix == ".fap":
        write_fap(out, values, fps=rate, name=out.stem, overwrite=True)
        click.echo(f"wrote {output} ({len(values)} frames at {rate:g} fps)")
        return
    if suffix == ".glb":
        from ..interop.gltf import write_glb

        write_glb(out, model=face, animation=values, fps=rate, overwrite=True)
        click.echo(f"wrote {output} ({len(values)} frames at {rate:g} fps, morph targets and joints)")
        return
    from tqdm import tqdm

    from .. import render as rendering
    from ..imagefile import check_writable, write_gif

    width, height = rendering.parse_size(size)
    if suffix == ".mp4" and (width % 2 or height % 2):
        raise click.BadParameter(f"MP4 (yuv420p) needs an even width and height, not {width}x{height}", param_hint="--size")
    rendering.get_view(view)
    rendering.check_detail(detail)
    rgb, transparent = rendering.parse_background(background)
    if transparent:
        raise click.BadParameter("animations need an opaque background", param_hint="--background")
    check_writable(out, (suffix,))
    from ..batch import pipeline

    renderer = rendering.get_renderer(backend, device, model=face)
    values = np.asarray(values)
    with tqdm(total=len(values), desc="rendering", unit="frame", leave=False, disable=None) as bar:
        if suffix == ".mp4":  # deform, draw and encode overlapped; no frame list held
            n = pipeline.write_mp4(out, renderer, values, fps=rate, size=size, view=view, background=background,
                                   detail=detail, progress=lambda _: bar.update(1))
        else:  # a GIF's palette needs every frame
            frames = []
            for image in pipeline.frames(renderer, values, size=size, view=view, background=background,
                                         detail=detail):
                frames.append(image)
                bar.update(1)
            write_gif(out, frames, fps=rate)
            n = len(frames)
    click.echo(f"wrote {output} ({n} frames at {rate:g} fps, {width}x{height})")


def _stream_of(expr, faps_text, library_files, domain, on_range, fps):
    """The Stream a stream sentence gives (resampled to --fps if given), or None for a state sentence."""
    if not expr:
        return None
    from ..errors import FacerenderError
    from ..language import evaluate_any
    from ..streams import Stream
    from ..streams.align import resample
    from ._state import load_library

    value = evaluate_any(expr, library=load_library(library_files), domain=domain, on_range=on_range,
                         options={"fps": fps or 25.0})
    if not isinstance(value, Stream):
        return None
    if value.velocity:
        raise FacerenderError(f"{value!r} is a velocity (FAP units per second), not a face; animate the stream "
                              "itself, or print d(...) with facerender eval")
    if faps_text:
        raise click.UsageError("--faps sets FAPs of a state; for a stream write them in the sentence: "
                               "A & {open_jaw: 400}")
    if fps:
        return resample(value, fps)
    if not 1 <= value.fps <= 120:
        raise FacerenderError(f"{value!r}: frame rate {value.fps:g} is outside 1..120 fps; give --fps to resample it")
    return value


def _no_envelope_options(ctx: click.Context) -> None:
    from click.core import ParameterSource

    given = [f"--{n}" for n in ("onset", "hold", "offset", "easing")
             if ctx.get_parameter_source(n) not in (ParameterSource.DEFAULT, None)]
    if given:
        raise click.UsageError(f"{', '.join(given)} shape the envelope of a state; this sentence is a stream "
                               "with its own timing (use envelope(E, onset, hold, offset) inside it)")
