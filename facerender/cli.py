"""The ``facerender`` command: a click group whose subcommands are imported only when used (fast start)."""
from __future__ import annotations

import importlib
import sys

import click

from . import __version__
from .errors import FacerenderError

# name -> (module, attribute, one-line help). Modules live in facerender/commands/, one per area.
COMMANDS: dict[str, tuple[str, str, str]] = {
    "render": ("facerender.commands.render", "render", "Render an expression to a PNG."),
    "sheet": ("facerender.commands.render", "sheet", "Render several expressions as a labelled contact sheet."),
    "eval": ("facerender.commands.language", "eval_cmd", "Evaluate an expression sentence and print its FAP values."),
    "expressions": ("facerender.commands.language", "expressions", "List the named expressions of the library."),
    "model": ("facerender.commands.model", "model", "Inspect, export or rebuild the face model."),
    "golden": ("facerender.commands.golden", "golden", "Check or update golden images."),
    "figures": ("facerender.commands.golden", "figures", "Reproduce figures (the paper's figures 2-7)."),
    "faps": ("facerender.commands.faps", "faps_cmd", "List the MPEG-4 FAP table."),
    "animate": ("facerender.commands.animate", "animate", "Animate an expression, a stream or a .fap file to GIF/MP4/.fap/.glb."),
    "batch": ("facerender.commands.batch", "batch", "Render a stimulus set from a CSV/JSONL manifest (locally or on Dask)."),
    "describe": ("facerender.commands.describe", "describe", "Summarise a take (.fap) or stream: onset, apex, offset, FAPs."),
    "convert": ("facerender.commands.convert", "convert", "Convert a blendshape CSV take to a .fap stream, or back."),
    "studio": ("facerender.commands.studio", "studio", "Start the local web app: live expression editor on the face."),
    "judge": ("facerender.commands.judge", "judge", "Read images or expressions with independent judges (emotion, landmarks)."),
}


class LazyGroup(click.Group):
    """A group that imports a subcommand's module only when that subcommand runs."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name not in COMMANDS:
            return None
        module, attr, _ = COMMANDS[name]
        return getattr(importlib.import_module(module), attr)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        # Help for the group must not import every subcommand (cold start), so use the table's line.
        with formatter.section("Commands"):
            formatter.write_dl([(n, COMMANDS[n][2]) for n in sorted(COMMANDS)])


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="facerender")
def cli() -> None:
    """facerender: build facial expressions with the Algebra of Facial Expressions and render them.

    \b
    Examples:
      facerender render joy -o joy.png
      facerender render --faps open_jaw=600 -o open.png
      facerender eval "2 * smile"
    """


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings at the command line as one line, without Python source locations."""
    click.echo(f"facerender: warning: {message}", err=True)


def _skip_exit_collection() -> None:
    """Registered first, so it runs after every other exit handler (the renderer's close among them): the
    objects left are about to go with the process, and freezing them spares the interpreter's collections at
    shutdown, which walk every one of them (~0.1 s of a render's cold start with pyrender and PyOpenGL loaded).
    They are still freed by reference counting; only cycles are left to the operating system."""
    import gc

    gc.freeze()


BLAS_THREAD_TIMEOUT = ("OPENBLAS_THREAD_TIMEOUT", "4")  # 2**4 ticks (its minimum): idle threads sleep at once


def _let_blas_threads_sleep() -> None:
    """OpenBLAS (numpy's BLAS) keeps its idle threads spinning after each product (2**28 clock ticks, ~0.1 s, by
    default); beside llvmpipe, which renders on every core, the spin takes a core from the picture (~0.08 s
    of CPU in a render's cold start on 2 cores). With a short timeout the threads still share the work and
    sleep between products; the numbers are the same. Only before numpy is imported, and a user's own
    setting wins; processes the command starts (batch workers) inherit it."""
    import os

    if "numpy" not in sys.modules:
        os.environ.setdefault(*BLAS_THREAD_TIMEOUT)


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the command, turning the project's own errors into one line and exit code 1."""
    import warnings

    if argv is None:  # this process's own command line (console script, python -m facerender): it ends next
        import atexit

        atexit.register(_skip_exit_collection)
        _let_blas_threads_sleep()
    warnings.showwarning = _show_warning
    try:
        rc = cli.main(args=argv, prog_name="facerender", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("Aborted.", err=True)
        return 130
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except FacerenderError as exc:
        click.echo(f"facerender: error: {exc}", err=True)
        return 1
    except click.exceptions.Exit as exc:
        return exc.exit_code
    return rc if isinstance(rc, int) else 0  # a command's ctx.exit(n) comes back as its return value


if __name__ == "__main__":
    sys.exit(main())
