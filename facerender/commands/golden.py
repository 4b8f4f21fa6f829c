"""``facerender golden check|update`` and ``facerender figures paper``: goldens outside pytest."""
from __future__ import annotations

import time
import warnings
from pathlib import Path

import click

from .. import golden as G
from ._output import overwrite_option, refuse_existing
from .model import model_option, resolve_model_option


def _thresholds(ssim_min: float | None, max_bad_pixels: int | None) -> G.Thresholds:
    d = G.Thresholds()
    return G.Thresholds(ssim_min=d.ssim_min if ssim_min is None else ssim_min,
                        max_bad_pixels=d.max_bad_pixels if max_bad_pixels is None else max_bad_pixels)


def _select(store: G.GoldenStore, only: tuple[str, ...]) -> list[str]:
    names = store.names()
    if not only:
        if not names:
            raise G.GoldenError(f"no goldens in {store.root}/ (each golden is NAME.png + NAME.json)")
        return names
    missing = [n for n in only if n not in names]
    if missing:
        raise G.GoldenMissingError(
            f"no golden {', '.join(map(repr, missing))} in {store.root}/; a new golden is created by the test "
            f"that uses it: python -m pytest <test> --golden-update")
    return list(only)


@click.group("golden")
def golden() -> None:
    """Check or update golden images (NAME.png + NAME.json sidecar) outside pytest.

    \b
    Examples:
      facerender golden check                 # re-render every golden in golden_images/ and compare
      facerender golden check --tier 2        # judge by SSIM-map minimum even on the same machine
      facerender golden check --strict        # a tier-1 hash mismatch fails (no tier-2 fallback)
      facerender golden check --against out/  # compare out/NAME.png files instead of re-rendering
      facerender golden update --only face/smile-front
    """


@golden.command("check")
@click.argument("directory", default=G.DEFAULT_ROOT, type=click.Path(file_okay=False, path_type=Path))
@click.option("--only", multiple=True, metavar="NAME", help="check only this golden (repeatable)")
@click.option("--against", type=click.Path(exists=True, file_okay=False, path_type=Path), default=None,
              help="compare the PNGs of this folder (same NAMEs) instead of re-rendering from the sidecars")
@click.option("--tier", type=click.Choice(["auto", "1", "2"]), default="auto", show_default=True,
              help="auto: exact hash when the renderer signature matches the golden's and is llvmpipe "
                   "(a mismatch falls back to SSIM unless --strict), else SSIM; 1: exact hash only")
@click.option("--ssim-min", type=float, default=None, help=f"tier 2: lowest SSIM-map value [{G.Thresholds.ssim_min}]")
@click.option("--max-bad-pixels", type=int, default=None,
              help=f"tier 2: pixels allowed off by more than 2/255 [{G.Thresholds.max_bad_pixels}]")
@click.option("--failures", type=click.Path(file_okay=False, path_type=Path), default=Path("golden_failures"),
              show_default=True, help="folder for the artefacts of failing goldens")
@click.option("--strict/--no-strict", default=False, envvar="FACERENDER_GOLDEN_STRICT", show_envvar=True,
              help="a tier-1 hash mismatch fails (default: judged at tier 2, with a warning naming the first "
                   "differing pixel)")
def check(directory: Path, only: tuple[str, ...], against: Path | None, tier: str,
          ssim_min: float | None, max_bad_pixels: int | None, failures: Path, strict: bool) -> None:
    """Re-create each golden from its recorded inputs and compare (exit code 1 if any fails)."""
    Record, summary_html = G.Record, G.summary_html  # the same summary page as the pytest plugin

    store = G.GoldenStore(directory)
    names = _select(store, only)
    thr = _thresholds(ssim_min, max_bad_pixels)
    want_tier = None if tier == "auto" else int(tier)
    signature = None if against is not None else G.current_signature()
    records: list[Record] = []
    t0 = time.perf_counter()
    for name in names:
        try:
            gold = store.load(name)
            if against is not None:
                actual = G.read_png(against / f"{name}.png")
            else:
                actual = G.render_from_inputs(_require_inputs(gold))
            with warnings.catch_warnings():  # said below, with the golden's name
                warnings.simplefilter("ignore", G.GoldenWarning)
                result = G.compare(actual, gold.image, tier=want_tier, actual_signature=signature,
                                   expected_signature=gold.signature, thresholds=thr, strict=strict)
        except G.GoldenError as exc:
            records.append(Record(name, "facerender golden check", "error", str(exc)))
            click.echo(f"ERROR {name}: {exc}")
            continue
        if result.passed:
            records.append(Record(name, "facerender golden check", "passed", result.summary(), None, result))
            click.echo(f"ok    {name}: tier {result.tier}, {result.reason}"
                       + (f"\n      warning: {result.warning}" if result.warning else ""))
        else:
            folder = G.write_failure(failures, name, actual, gold.image, result,
                                     {"status": "failed", "inputs": gold.inputs, "golden_signature": gold.signature,
                                      "actual_signature": signature,
                                      "update_command": f"facerender golden update {directory} --only {name}"})
            notes = G.what_changed(gold, signature, None)
            records.append(Record(name, "facerender golden check", "failed", result.summary() + "\n" + notes,
                                  str(folder), result))
            click.echo(f"FAIL  {name}: {result.summary()}\n"
                       + "".join(f"      {line}\n" for line in notes.splitlines())
                       + f"      artefacts: {folder}/\n"
                       f"      update:    facerender golden update {directory} --only {name}")
    bad = [r for r in records if r.status != "passed"]
    click.echo(f"{len(records) - len(bad)} passed, {len(bad)} failed, of {len(records)} goldens in {directory}/ "
               f"({time.perf_counter() - t0:.2f} s)")
    if bad:
        failures.mkdir(parents=True, exist_ok=True)
        (failures / "index.html").write_text(summary_html(records, [], failures), encoding="utf-8")
        # an error (not ctx.exit) so that facerender.cli.main turns it into exit code 1
        raise G.GoldenError(f"{len(bad)} of {len(records)} goldens failed; summary: {failures / 'index.html'}")


def _require_inputs(gold: G.Golden) -> dict:
    if not gold.inputs or gold.inputs.get("kind", "render") not in ("render", "figure") or \
            (gold.inputs.get("kind", "render") == "render" and not ({"expression", "faps"} & set(gold.inputs))):
        raise G.GoldenError(f"golden {gold.name!r} records no render inputs, so it cannot be re-created here; "
                            f"compare images you made with --against DIR, or update it with pytest --golden-update")
    return gold.inputs


@golden.command("update")
@click.argument("directory", default=G.DEFAULT_ROOT, type=click.Path(file_okay=False, path_type=Path))
@click.option("--only", multiple=True, metavar="NAME", help="update only this golden (repeatable)")
def update(directory: Path, only: tuple[str, ...]) -> None:
    """Re-render goldens from their recorded inputs and rewrite those whose pixels or signature changed."""
    store = G.GoldenStore(directory)
    names = _select(store, only)
    todo = {name: _require_inputs(store.load(name)) for name in names}  # all re-creatable, before rendering
    signature = G.current_signature()
    changed = 0
    for name, inputs in todo.items():
        model_hash = G.model_hash_of(inputs.get("model"))
        image = G.render_from_inputs(inputs)
        if store.is_current(name, image, inputs=inputs, renderer_signature=signature):
            click.echo(f"unchanged {name}")
            continue
        store.save(name, image, inputs=inputs, renderer_signature=signature, model_hash=model_hash)
        changed += 1
        click.echo(f"updated   {name}")
    click.echo(f"{changed} of {len(names)} goldens rewritten in {directory}/")


@click.group("figures")
def figures() -> None:
    """Reproduce figures: ``facerender figures paper -o DIR`` writes the paper's figures 2-7."""


@figures.command("paper")
@click.option("-o", "--output", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="folder to write fig2.png ... fig7.png into (created if missing)")
@click.option("--only", multiple=True, metavar="FIG", help="only this figure, e.g. fig5 (repeatable)")
@click.option("--panel-size", type=int, default=256, show_default=True, help="pixel size of each face panel")
@overwrite_option("figure files", alias="--force")
@model_option
def paper(out_dir: Path, only: tuple[str, ...], panel_size: int, overwrite: bool, model_spec: str | None = None) -> None:
    """Render the paper's figures 2-7 (Paradiso, the Algebra of Facial Expressions), one PNG each.

    \b
    Examples:
      facerender figures paper -o figures/
      facerender figures paper -o figures_ada/ --model ada     # on a shipped identity
    """
    from .. import figures as F

    face = resolve_model_option(model_spec)
    ids = list(only) or list(F.figure_ids())
    for fid in ids:
        F.spec(fid)  # unknown ids fail before anything is rendered
    targets = {fid: out_dir / f"{fid}.png" for fid in ids}
    refuse_existing(targets.values(), overwrite)  # every figure checked before any is rendered
    for fid, path in targets.items():
        G.write_png(path, F.make_figure(fid, panel_size=panel_size, model=face))
        click.echo(f"wrote {path}  ({F.spec(fid).title})")
