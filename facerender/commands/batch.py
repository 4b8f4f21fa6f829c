"""``facerender batch``: render a stimulus set from a manifest, and write manifests of the common designs."""
from __future__ import annotations

import click

from ._output import overwrite_option, refuse_existing


class _BatchGroup(click.Group):
    """``facerender batch MANIFEST -o DIR`` is ``facerender batch run MANIFEST -o DIR``; the other
    subcommands (generate) keep their names (a manifest file called "generate" needs ``batch run``)."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if args and args[0] not in self.commands and args[0] not in ("-h", "--help"):
            args = ["run", *args]
        return super().parse_args(ctx, args)


@click.group("batch", cls=_BatchGroup)
def batch() -> None:
    """Render a stimulus set: one image per row of a CSV or JSONL manifest.

    \b
    A manifest row has: name (the image is NAME.png), sentence and/or faps (name=value,...; on top of
    the sentence), and optionally view, size, background, domain, on_range and model (a shipped
    identity's name or a model folder; default: --model, else the default face). The output folder gets the
    images and batch.jsonl, the record of each (inputs, file, pixel hash, renderer signature).

    \b
    Examples:
      facerender batch stimuli.csv -o out/
      facerender batch stimuli.jsonl -o out/ --workers 2 --strict
      facerender batch stimuli.csv -o out/ --scheduler tcp://scheduler:8786
      facerender batch generate morph anger smile --weights 0:1:0.1 -o morph.csv
      facerender batch generate intensity joy --weights 0:2:0.25 -o joy.csv
      facerender batch generate grid joy anger fear --views front,profile-left -o grid.csv
    """


@batch.command("run")
@click.argument("manifest", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "folder", required=True, type=click.Path(file_okay=False),
              help="Folder for the images and batch.jsonl (made if missing).")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Local processes, one renderer each [default: one per core].")
@click.option("--lp-threads", type=click.IntRange(min=1), default=None,
              help="llvmpipe threads per process (LP_NUM_THREADS) [default: cores / workers].")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run on this Dask scheduler (tcp://host:8786) instead of local processes.")
@click.option("--backend", type=click.Choice(["egl", "osmesa"]), default=None, help="Headless OpenGL backend.")
@click.option("--strict", is_flag=True, help="Render nothing if any row is bad (and stop at a render error).")
@click.option("--overwrite", is_flag=True, help="Replace images in the folder that this batch did not write.")
@click.option("--rerender", is_flag=True, help="Render every row again, even those already done.")
@click.option("--force", "force_alias", is_flag=True, hidden=True,
              help="Old name of --rerender (elsewhere --force means --overwrite, so it is deprecated here).")
@click.option("--progress/--no-progress", default=True, show_default=True, help="Show a progress bar.")
@click.option("--model", "model_spec", default=None, metavar="NAME|DIR",
              help="Face model of the rows without a model column: a shipped identity's name (facerender model "
                   "list) or a model folder; default: the default face.")
def run(manifest, folder, workers, lp_threads, scheduler, backend, strict, overwrite, rerender, force_alias,
        progress, model_spec=None) -> None:
    """Render every row of MANIFEST into the folder; rows already done are skipped (resumable).

    \b
    Examples:
      facerender batch run stimuli.csv -o out/
      facerender batch run stimuli.csv -o out_ada/ --model ada
    """
    from ..batch import run_batch

    if scheduler and workers:
        raise click.UsageError("--workers is for local runs; a Dask cluster has its own workers")
    if force_alias:
        click.echo("facerender: warning: `batch run --force` is now --rerender (on every other command --force is "
                   "the old name of --overwrite)", err=True)
    force = rerender or force_alias
    result = run_batch(manifest, folder, workers=workers, lp_threads=lp_threads, backend=backend,
                       scheduler=scheduler, strict=strict, overwrite=overwrite, force=force, progress=progress,
                       model=model_spec)
    for err in result.errors:
        click.echo(f"facerender: error: {err}", err=True)
    click.echo(f"{len(result.written)} written, {len(result.skipped)} already done, {len(result.errors)} bad "
               f"row(s); record: {result.record_file}")
    if result.errors:
        click.get_current_context().exit(1)


@batch.group("generate")
def generate() -> None:
    """Write a manifest of a common design (morph continuum, intensity series, expressions × views)."""


def _design_options(func):
    for option in reversed([
        click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
                     help="Manifest to write: .csv or .jsonl (refused if it exists, unless --overwrite)."),
        click.option("--size", default=None, metavar="N|WxH", help="Image size of every row [default: 256]."),
        click.option("--background", default=None, metavar="COLOUR", help="Background of every row."),
        click.option("--prefix", default=None, help="Start of every image name."),
    ]):
        func = option(func)
    return overwrite_option("OUTPUT")(func)


def _write(rows, output, overwrite) -> None:
    import os
    import tempfile
    from pathlib import Path

    from ..batch import read_manifest, write_manifest
    from ..errors import FacerenderError

    out = Path(output)
    refuse_existing(out, overwrite)
    # a design that does not read back is a bad design: check it in a file beside OUTPUT, so a bad design
    # neither replaces the user's file nor leaves half a manifest behind
    fd, tmp = tempfile.mkstemp(prefix=f".{out.stem}-", suffix=out.suffix, dir=out.parent if str(out.parent) else ".")
    os.close(fd)
    try:
        write_manifest(tmp, rows)
        _, errors = read_manifest(tmp)
        if errors:
            more = f", {len(errors) - 1} more like it" if len(errors) > 1 else ""
            raise FacerenderError(f"the design has {len(errors)} bad row(s), so nothing was written{more}; "
                                  f"the first, as {output} would hold it:\n" + str(errors[0]).replace(tmp, output, 1))
        os.chmod(tmp, 0o644)
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    click.echo(f"wrote {output} ({len(rows)} rows)")


@generate.command("morph")
@click.argument("a")
@click.argument("b")
@click.option("--weights", default="0:1:0.1", show_default=True, metavar="START:STOP:STEP|v,v,...",
              help="The weights v of A +[v] B (v = 1 is A, 0 is B).")
@click.option("--view", default=None, metavar="VIEW", help="Camera of every row [default: front].")
@_design_options
def morph_cmd(a, b, weights, view, output, size, background, prefix, overwrite) -> None:
    """A morph continuum A +[v] B for each weight v."""
    from ..batch.designs import morph, parse_range

    _write(morph(a, b, parse_range(weights), prefix=prefix, size=size, background=background, view=view),
           output, overwrite)


@generate.command("intensity")
@click.argument("expr")
@click.option("--weights", default="0:1:0.1", show_default=True, metavar="START:STOP:STEP|w,w,...",
              help="The intensities w of w * EXPR.")
@click.option("--view", default=None, metavar="VIEW", help="Camera of every row [default: front].")
@_design_options
def intensity_cmd(expr, weights, view, output, size, background, prefix, overwrite) -> None:
    """An intensity series w * EXPR for each w."""
    from ..batch.designs import intensity, parse_range

    _write(intensity(expr, parse_range(weights), prefix=prefix, size=size, background=background, view=view),
           output, overwrite)


@generate.command("grid")
@click.argument("exprs", nargs=-1, required=True, metavar="EXPR...")
@click.option("--views", default="front", show_default=True, metavar="VIEW,...", help="Comma-separated views.")
@_design_options
def grid_cmd(exprs, views, output, size, background, prefix, overwrite) -> None:
    """Every EXPR from every view."""
    from ..batch.designs import grid

    _write(grid(list(exprs), [v.strip() for v in views.split(",") if v.strip()], prefix=prefix, size=size,
                background=background), output, overwrite)
