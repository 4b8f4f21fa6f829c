"""``facerender model``: inspect the face model, export a deformed mesh, rebuild the shipped ``models/`` files."""
from __future__ import annotations

from pathlib import Path

import click

from ..errors import FacerenderError
from ._output import overwrite_option, refuse_existing


class ModelCommandError(FacerenderError, ValueError):
    """A bad ``facerender model`` request (output exists, unknown format, ...)."""


def _model(mesh: str | None, fp_file: str | None, model_spec: str | None = None):
    from ..face.model import FaceModel
    from ..face.registry import resolve_model

    if mesh or fp_file:
        if not (mesh and fp_file):
            raise ModelCommandError("--mesh and --fp-file go together (a mesh and its feature-point JSON)")
        if model_spec:
            raise ModelCommandError("--model and --mesh/--fp-file are two ways to name the face: give one")
        return FaceModel.load(mesh, fp_file)
    return resolve_model(model_spec)


MODEL_HELP = ("Face model: a shipped identity's name (facerender model list) or a folder with face.ply and "
              "face.json (facerender model build --identity); default: the default face.")


def model_option(func):
    """``--model NAME|DIR``, shared by the commands that render or export a face."""
    return click.option("--model", "model_spec", default=None, metavar="NAME|DIR", help=MODEL_HELP)(func)


detail_option = click.option(
    "--detail", default="full", show_default=True, metavar="full|auto|LEVEL",
    help="Render mesh: full (the face's own), auto (a lighter level of detail chosen by the size, faster, for "
         "previews: the judges read it differently, docs/face.md) or a level of data/lod.json (low, medium).")


def resolve_model_option(model_spec):
    """The face model --model names (None: the default face), resolved before anything is rendered, so an
    unknown model fails first."""
    if model_spec is None:
        return None
    from ..face.registry import resolve_model

    return resolve_model(model_spec)


_user_model = [
    model_option,
    click.option("--mesh", type=click.Path(dir_okay=False), help="A user's mesh (anything trimesh reads)."),
    click.option("--fp-file", type=click.Path(dir_okay=False), help="Its feature-point JSON (models/face.json format)."),
]


def _with_user_model(f):
    for opt in reversed(_user_model):
        f = opt(f)
    return f


@click.group("model")
def model() -> None:
    """Inspect, export or rebuild the face model; list and build identities.

    \b
    Examples:
      facerender model list
      facerender model info --model ada
      facerender model export open.glb --faps open_jaw=400
      facerender model build --check
      facerender model build --identity me.json -o me/
    """


@model.command("info")
@_with_user_model
@click.option("--points/--no-points", default=True, help="List the feature points.")
def info(mesh, fp_file, points, model_spec=None) -> None:
    """Print vertex/face counts, regions, the FAPU values and the feature points."""
    import numpy as np

    from ..face.fapu import distances

    m = _model(mesh, fp_file, model_spec)
    click.echo(f"model: {m.source}")
    click.echo(f"vertices: {m.n_vertices}   faces: {len(m.faces)}")
    click.echo("regions:")
    for name, idx in m.regions.items():
        if len(idx):
            click.echo(f"  {name:<12} {len(idx):>6} vertices")
    click.echo("FAPU (unit = distance / 1024; AU fixed):")
    dist = distances(m.fapu)
    for k, v in m.fapu.items():
        extra = f"   {k}0 = {dist[k + '0']:.6f}" if k + "0" in dist else ""
        click.echo(f"  {k:<6} {v:.6e}{extra}")
    if m.disabled:
        click.echo("disabled FAPs:")
        for num, why in sorted(m.disabled.items()):
            click.echo(f"  {num}: {why}")
    if points:
        click.echo(f"feature points ({len(m.fp_positions)}):")
        for k, p in m.fp_positions.items():
            idx = m.feature_points.get(k)
            where = f"vertex {idx:>6}" if idx is not None else "position    "
            click.echo(f"  {k:<6} {where}  ({p[0]: .5f}, {p[1]: .5f}, {p[2]: .5f})")
    del np


@model.command("export")
@click.argument("out", type=click.Path(dir_okay=False))
@click.option("--faps", "faps_text", help="FAP values, e.g. open_jaw=400,raise_l_cornerlip=120.")
@overwrite_option("OUT", alias="--force")
@click.option("--morph-targets", is_flag=True,
              help="(.glb) The neutral mesh with one morph target per linear FAP, baked poses and joints for "
                   "the rest; --faps then sets the default weights (docs/interop.md).")
@_with_user_model
def export(out, faps_text, overwrite, mesh, fp_file, morph_targets=False, model_spec=None) -> None:
    """Write the (deformed) mesh with vertex colours to OUT (.obj, .glb or .ply).

    \b
    Examples:
      facerender model export smile.glb --faps raise_l_cornerlip=200
      facerender model export face.glb --morph-targets          # for Blender, three.js, <model-viewer>
    """
    import numpy as np

    from ..face.deform import deform, out_of_range
    from .. import faps
    from ._state import parse_faps

    path = Path(out)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("obj", "glb", "ply"):
        raise ModelCommandError(f"{out}: unknown format {path.suffix!r}; use .obj, .glb or .ply")
    refuse_existing(path, overwrite)
    m = _model(mesh, fp_file, model_spec)
    values = np.zeros(faps.N_FAPS)
    if faps_text:
        for number, value in parse_faps(faps_text).items():
            values[number - faps.FIRST_FAP] = value
    for msg in out_of_range(values):
        click.echo(f"facerender: warning: {msg}", err=True)
    for num in sorted(m.disabled):
        if values[num - faps.FIRST_FAP] != 0:
            click.echo(f"facerender: warning: FAP {num} ({faps.get(num).name}) is disabled on this model: "
                       f"{m.disabled[num]}", err=True)
    if morph_targets:
        if fmt != "glb":
            raise ModelCommandError(f"{out}: --morph-targets needs a .glb output")
        from ..interop.gltf import write_glb
        from ..interop.rig import build_rig

        write_glb(path, m, state=values, overwrite=True)
        rig = build_rig(m)
        click.echo(f"wrote {out} ({m.n_vertices} vertices, {len(rig.target_names)} morph targets, "
                   f"{len(rig.pivots)} joints)")
        return
    verts = deform(m, values)
    if fmt == "ply":
        from ..face.meshio import ply_bytes

        data = ply_bytes(verts, m.faces, m.vertex_colors)
    else:
        import trimesh

        tm = trimesh.Trimesh(vertices=verts, faces=m.faces, vertex_colors=m.vertex_colors, process=False)
        data = tm.export(file_type=fmt)
        if isinstance(data, str):
            data = data.encode()
    from ..imagefile import atomic_path

    with atomic_path(path, (".obj", ".glb", ".ply")) as tmp:
        tmp.write_bytes(data)
    click.echo(f"wrote {out} ({len(verts)} vertices, {len(m.faces)} faces)")


@model.command("list")
def list_() -> None:
    """List the face models --model can name: name, vertex count, where they come from, description.

    The default face and the shipped identities (models/<name>/) come with facerender; identities built
    with `facerender model build --identity FILE.json` (no -o) are listed from the user cache folder.

    \b
    Examples:
      facerender model list
      facerender render joy --model ada -o ada_joy.png
    """
    from ..face.registry import list_models

    rows = list_models()
    width = max(len(e.name) for e in rows)
    click.echo(f"{'name':<{width}}  {'vertices':>8}  {'source':<10}  description")
    for e in rows:
        nv = "?" if e.vertices is None else str(e.vertices)
        where = e.source if e.source == "shipped" else f"{e.source} ({e.directory})"
        click.echo(f"{e.name:<{width}}  {nv:>8}  {where:<10}  {e.description}")


@model.command("build")
@click.option("-o", "--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Directory to write face.ply and face.json (default: the user cache folder, "
                   "e.g. ~/.cache/facerender/models, or models/<name> there for an --identity; in a checkout, "
                   "--out models rewrites the shipped files).")
@click.option("--identity", "identity_file", type=click.Path(dir_okay=False), default=None,
              help="Build this identity (a JSON file: name, description, parameters; see docs/face.md) instead "
                   "of the default face; also writes identity.json and the deformation fields (face_fields.npz).")
@overwrite_option("face.ply and face.json (and an identity's identity.json and face_fields.npz)", alias="--force")
@click.option("--check", is_flag=True,
              help="Only compare the files in --out (default: the shipped ones) with a fresh build (positions "
                   "within 1e-12 m, integers exactly); exit 1 and say how far they differ if they do.")
def build(out_dir, identity_file, overwrite, check) -> None:
    """Build the face model files from the recipe, or an identity's from its parameters.

    Never writes into the installed package: the files go to --out or to the user cache folder. The
    build is deterministic up to the last bits of a float (numpy's kernels differ per CPU and release),
    so --check compares by value, never by bytes. An identity's folder can then be named with --model
    DIR on render, sheet, animate, figures and batch (an identity built into the user cache by its name).

    \b
    Examples:
      facerender model build --out my_face/
      facerender model build --check              # are the shipped files what the recipe builds?
      facerender model build --out models --overwrite  # (in a checkout) rewrite the shipped files
      facerender model build --identity me.json -o me/     # then: facerender render joy --model me/ -o joy.png
      facerender model build --identity models/ada/identity.json -o models/ada --check
    """
    from ..face.model import JSON_NAME, MESH_NAME, MODELS_DIR, FaceModel, default_build_dir

    if identity_file:
        _build_identity(identity_file, out_dir, overwrite, check)
        return
    d = Path(out_dir) if out_dir else (MODELS_DIR if check else default_build_dir())
    if not check:
        refuse_existing([d / MESH_NAME, d / JSON_NAME], overwrite)  # before the build, which takes a while
    m = FaceModel.build()
    if check:
        _check(d, m)
        return
    try:
        mesh, meta = m.save(d, overwrite=overwrite)
    except OSError as exc:
        raise ModelCommandError(f"{d}: cannot write the model files ({exc.strerror or exc})") from None
    click.echo(f"wrote {mesh} and {meta} ({m.n_vertices} vertices, {len(m.faces)} faces)")


def _build_identity(identity_file: str, out_dir: str | None, overwrite: bool, check: bool) -> None:
    """``build --identity``: the identity's face.ply, face.json, identity.json and face_fields.npz in one folder."""
    import json

    from ..face.basis import CACHE_NAME, build_fields, save_packed
    from ..face.identity import build_identity, read_identity
    from ..face.model import JSON_NAME, MESH_NAME, default_build_dir
    from ..face.registry import IDENTITY_NAME

    ident = read_identity(identity_file)
    d = Path(out_dir) if out_dir else default_build_dir() / ident.name
    names = (MESH_NAME, JSON_NAME, IDENTITY_NAME, CACHE_NAME)
    if not check:
        refuse_existing([d / n for n in names], overwrite)  # before the build, which takes a while
    m = build_identity(ident)
    if check:
        _check(d, m)
        return
    fields = build_fields(m)
    try:
        m.save(d, overwrite=True)
        doc = json.dumps(ident.document(), indent=1) + "\n"
        (d / IDENTITY_NAME).write_text(doc)
        save_packed(fields, d / CACHE_NAME)
    except OSError as exc:
        raise ModelCommandError(f"{d}: cannot write the model files ({exc.strerror or exc})") from None
    click.echo(f"wrote {d}/ ({', '.join(names)}; {m.n_vertices} vertices, {len(m.faces)} faces) "
               f"for identity {ident.name!r}")


def _check(directory: Path, built) -> None:
    """``build --check``: the files in ``directory`` against a fresh build, by value within the tolerance."""
    from ..face.compare import compare_files

    diff = compare_files(directory, built)
    if diff.same:
        click.echo(f"{directory}: up to date ({diff.summary()})")
        return
    raise ModelCommandError(f"{directory}: model files differ from a fresh build beyond {diff.tolerance:g} m "
                            f"or in integers:\n{diff.summary()}\nrun: facerender model build --overwrite --out {directory}")
