"""``facerender eval`` and ``facerender expressions``: evaluate sentences and list the library."""
from __future__ import annotations

import json

import click

from ..language import DOMAINS, ON_RANGE
from ._state import SentenceCommand, load_library as _library


library_option = click.option(
    "--library", "library_files", multiple=True, type=click.Path(dir_okay=False),
    help="Extra definitions (.fr) or expressions (.csv) to load; may be given more than once.")


@click.command("eval", cls=SentenceCommand)
@click.argument("sentence")
@click.option("--json", "as_json", is_flag=True, help="Print all 66 FAPs (3..68) as a JSON object by name.")
@click.option("--domain", type=click.Choice(DOMAINS), default="standard", show_default=True,
              help="Domain every operator's result must lie in.")
@click.option("--on-range", type=click.Choice(ON_RANGE), default="error", show_default=True,
              help="What to do with a value outside the domain.")
@library_option
def eval_cmd(sentence: str, as_json: bool, domain: str, on_range: str, library_files: tuple[str, ...]) -> None:
    """Evaluate an expression SENTENCE and print its FAP values (the non-zero ones by name).

    \b
    Examples:
      facerender eval "anger + smile"
      facerender eval "-1.3 * (neutral & anger[brows])" --json
      facerender eval "asym(smile, w=1.5)" --domain human --on-range clip
    """
    from .. import faps
    from ..language import evaluate

    state = evaluate(sentence, library=_library(library_files), domain=domain, on_range=on_range)
    if as_json:
        click.echo(json.dumps({n: int(v) for n, v in zip(faps.names(), state.values)}, indent=2))
        return
    items = state.to_dict()
    if not items:
        click.echo("neutral (every FAP 0)")
        return
    for name, value in items.items():
        fap = faps.get(name)
        click.echo(f"{fap.number:>3}  {name:<22} {value:>7}")


@click.command("expressions")
@click.option("--kind", type=click.Choice(["all", "basic", "viseme", "other", "words", "user"]), default="all",
              show_default=True, help="Only list one kind of entry.")
@library_option
def expressions(kind: str, library_files: tuple[str, ...]) -> None:
    """List the named expressions and definitions of the library, each with a one-line description.

    \b
    Examples:
      facerender expressions
      facerender expressions --kind viseme
      facerender expressions --library my_words.fr
    """
    from ..library import Expression

    lib = _library(library_files)
    rows = []
    for name in lib.names():
        entry = lib.lookup(name)
        if isinstance(entry, Expression):
            label, entry_kind = name, entry.kind
        else:
            label, entry_kind = entry.signature, "words" if entry.source == "words.fr" else "user"
        if kind in ("all", entry_kind):
            rows.append((label, entry_kind, lib.describe(name)))
    width = max((len(r[0]) for r in rows), default=0)
    for label, entry_kind, description in rows:
        click.echo(f"{label:<{width}}  {entry_kind:<6}  {description}")
