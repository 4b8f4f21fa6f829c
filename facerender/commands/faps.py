"""``facerender faps``: print the FAP table."""
import click

from .. import faps


@click.command("faps")
@click.argument("key", required=False)
def faps_cmd(key: str | None) -> None:
    """List the MPEG-4 FAPs (number, name, unit, range), or show one FAP by number or name.

    \b
    Examples:
      facerender faps
      facerender faps open_jaw
    """
    rows = [faps.get(key)] if key else faps.table()
    for f in rows:
        rng = "" if f.std_min is None else f"[{f.std_min}, {f.std_max}]"
        click.echo(f"{f.number:>3}  {f.name:<22} {f.unit:<5} {'B' if f.bidirectional else 'U'}  "
                   f"group {f.group:<2} fp {f.feature_point:<7} {f.kind:<11} {rng}")
        if key:
            click.echo(f"     {f.description}")
