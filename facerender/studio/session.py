"""What the studio serves: the library (and the one file it may write), sentences to states, frames to bytes.

Everything a page sends is data: sentences go through the expression language (``language.evaluate``,
with the CLI's limits), views through the renderer's own validators. The only file the studio writes is
the ``--library`` file named on the command line; exports go back to the browser, which saves them where
the user says.
"""
from __future__ import annotations

import io
import tempfile
import threading
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FacerenderError
from ..language import DOMAINS, MAX_LENGTH, ON_RANGE
from ..library import MAX_FILE_BYTES, default_library, split_definitions
from .regions import presets

MAX_BODY = MAX_FILE_BYTES  # the largest request: the CLI's limit on a library file
MAX_DESCRIPTION = 200


class StudioError(FacerenderError, ValueError):
    """A bad request from the page: a wrong field, a limit exceeded, nowhere to save."""


class Session:
    """The studio's library (packaged words plus the ``--library`` file) and the tasks the renderer runs."""

    def __init__(self, library_file: str | Path | None = None) -> None:
        self.library_file = Path(library_file) if library_file else None
        if self.library_file is not None:
            if self.library_file.suffix.lower() == ".csv":
                raise StudioError(f"{self.library_file}: the studio saves definitions, so --library must be a "
                                  "definitions file (.fr), not a .csv")
            if self.library_file.is_dir():
                raise StudioError(f"{self.library_file} is a directory, not a library file")
            if not self.library_file.exists() and not self.library_file.parent.is_dir():
                raise StudioError(f"{self.library_file}: directory {self.library_file.parent} does not exist, "
                                  "so words could not be saved there")
        self._lock = threading.Lock()
        self.library = self._load()

    def _load(self):
        lib = default_library()
        if self.library_file is not None and self.library_file.exists():
            lib.load(self.library_file)
        return lib

    # -- sentences ----------------------------------------------------------------------------------------

    def evaluate(self, sentence: Any, domain: Any = "standard", on_range: Any = "error"):
        """The FacialState of a sentence, exactly as ``facerender eval`` computes it (a stream sentence is
        an error here: the timeline plays it)."""
        from ..algebra import FacialState
        from ..language import LanguageError

        value = self.evaluate_any(sentence, domain, on_range)
        if not isinstance(value, FacialState):
            raise LanguageError(f"the sentence is a stream ({value!r}), not one facial state; play it in the "
                                "timeline (the sentence is a stream)", text=sentence, line=1, column=1)
        return value

    def evaluate_any(self, sentence: Any, domain: Any = "standard", on_range: Any = "error", fps: float = 25.0):
        """A FacialState, or a Stream for a sentence using the stream functions (``fps``: their default rate)."""
        from ..language import evaluate_any

        if domain not in DOMAINS:
            raise StudioError(f"unknown domain {domain!r}; choose one of {', '.join(DOMAINS)}")
        if on_range not in ON_RANGE:
            raise StudioError(f"unknown on_range {on_range!r}; choose one of {', '.join(ON_RANGE)}")
        return evaluate_any(sentence, library=self.library, domain=domain, on_range=on_range,
                            options={"fps": fps})

    def entries(self) -> list[dict]:
        """The library for the page: name, kind, description, and for a definition its signature."""
        from ..library import Expression

        out = []
        lib = self.library
        for name in lib.names():
            entry = lib.lookup(name)
            if isinstance(entry, Expression):
                out.append({"name": name, "kind": entry.kind, "description": lib.describe(name),
                            "insert": name})
            else:
                required = [p.name for p in entry.params if p.default is None]
                kind = "words" if entry.source == "words.fr" else "user"
                insert = f"{name}({', '.join(required)})" if entry.params else name
                out.append({"name": name, "kind": kind, "description": lib.describe(name),
                            "signature": entry.signature, "insert": insert})
        return out

    # -- defining words -----------------------------------------------------------------------------------

    def define(self, text: Any, description: Any = "") -> dict:
        """Add one definition (``name(params) = body``); append it to the ``--library`` file if there is one.

        The file is written only if the whole new file loads as ``--library`` would load it.
        """
        if not isinstance(text, str) or not text.strip():
            raise StudioError("write a definition, e.g. grin(w=1) = w * smile[mouth]")
        if len(text) > MAX_LENGTH:
            raise StudioError(f"the definition is {len(text):,} characters long; the limit is {MAX_LENGTH:,}")
        description = "" if description is None else description
        if not isinstance(description, str) or "\n" in description or "\r" in description:
            raise StudioError("the description must be one line of text")
        if len(description) > MAX_DESCRIPTION:
            raise StudioError(f"the description is longer than {MAX_DESCRIPTION} characters")
        body = "\n".join(line.rstrip() for line in text.strip("\n").split("\n")).rstrip()
        parsed = list(split_definitions(body, "<studio>"))
        if len(parsed) != 1:
            raise StudioError(f"give exactly one definition, not {len(parsed)} (continue a long one on "
                              "indented lines)")
        chunk = (f"# {description.strip()}\n" if description.strip() else "") + body + "\n"
        with self._lock:
            name = parsed[0].name
            if self.library_file is None:
                trial = self.library.copy()
                trial.load_text(chunk, "<studio>")
                self.library = trial
                return {"name": name, "saved_to": None}
            path = self.library_file
            old = path.read_text(encoding="utf-8") if path.exists() else ""
            sep = "" if not old else ("\n" if old.endswith("\n") else "\n\n")
            new = old + sep + chunk
            if len(new.encode("utf-8")) > MAX_FILE_BYTES:
                raise StudioError(f"{path} would grow past the library file limit of {MAX_FILE_BYTES:,} bytes")
            fresh = default_library()
            fresh.load_text(new, str(path))  # the file as --library will read it: errors name file and line
            from ..imagefile import atomic_path

            with atomic_path(path, (path.suffix.lower(),)) as tmp:
                tmp.write_text(new, encoding="utf-8")
            self.library = fresh
            return {"name": name, "saved_to": str(path)}


# -- what the render thread runs ------------------------------------------------------------------------


QUALITIES = ("full", "draft")


def preview_quality(body: dict) -> tuple[str, dict]:
    """(quality, renderer keywords) of a preview request: "full" (the default) is the CLI's picture (the full
    mesh, or the ``detail`` asked for, with 4x MSAA); "draft", which the page asks for while a slider is
    dragged, is ``data/studio.json``'s draft: the lightest level of detail without MSAA, about four times
    cheaper to draw. The page asks for full when the slider is released."""
    from ..render import check_detail

    quality = body.get("quality", "full")
    if quality not in QUALITIES:
        raise StudioError(f"quality must be {' or '.join(QUALITIES)}, not {quality!r}")
    if quality == "draft":
        draft = presets()["draft"]
        return quality, {"detail": check_detail(draft["detail"]), "msaa": int(draft["msaa"])}
    detail = body.get("detail", "full")
    if not isinstance(detail, str):
        raise StudioError("detail must be full, auto or a level name")
    return quality, {"detail": check_detail(detail)}


def view_args(body: dict) -> dict:
    """size, view and background from a request, checked by the renderer's own validators."""
    from ..render import get_view, parse_background, parse_size

    size = body.get("size", presets()["default_size"])
    view = body.get("view", "front")
    background = body.get("background", "white")
    if not isinstance(size, (int, str)) or isinstance(size, bool):
        raise StudioError("size must be a number of pixels or WxH")
    if not isinstance(view, str) or not isinstance(background, str):
        raise StudioError("view and background must be names")
    parse_size(size)
    get_view(view)
    parse_background(background)
    return {"size": size, "view": view, "background": background}


def encode_preview(image: np.ndarray, quality: str = "full") -> tuple[bytes, str]:
    """(bytes, media type) of a preview: a full one is the PNG ``facerender render`` writes for these pixels,
    byte for byte; a draft one a JPEG (``data/studio.json``: a 384 px frame encodes in under 1 ms, a
    quarter of a fast PNG's bytes), or a fast PNG when it has an alpha channel."""
    from PIL import Image

    from ..imagefile import png_bytes

    if quality != "draft":
        return png_bytes(image), "image/png"
    buf = io.BytesIO()
    draft = presets()["draft"]
    if draft["format"] == "jpeg" and image.shape[-1] == 3:
        Image.fromarray(image).save(buf, format="JPEG", quality=int(draft["jpeg_quality"]))
        return buf.getvalue(), "image/jpeg"
    Image.fromarray(image).save(buf, format="PNG", compress_level=1)
    return buf.getvalue(), "image/png"


def export_png(renderer, values: np.ndarray, view: dict) -> bytes:
    """The PNG ``facerender render`` writes for the same state, view and size, byte for byte
    (the same pixels through the CLI's own PNG encoding, ``imagefile.png_bytes``)."""
    from ..imagefile import png_bytes

    return png_bytes(renderer.render(values, **view))


def fap_bytes(values: np.ndarray, fps: float, name: str) -> bytes:
    """A .fap stream ((N, 66) values) as ``facerender animate -o x.fap`` writes it."""
    from ..fapfile import write_fap

    with tempfile.TemporaryDirectory(prefix="facerender-studio-") as tmp:
        path = Path(tmp) / f"{name}.fap"
        write_fap(path, values, fps=fps, name=name, overwrite=True)
        return path.read_bytes()


def glb_bytes(values: np.ndarray, morph_targets: bool = False) -> bytes:
    """The face as GLB, as ``facerender model export x.glb`` writes it: the deformed mesh, or with
    ``morph_targets`` the rig (a morph target per linear FAP, joints) posed by ``values`` (``--morph-targets``)."""
    if morph_targets:
        from ..interop.gltf import write_glb

        with tempfile.TemporaryDirectory(prefix="facerender-studio-") as tmp:
            path = Path(tmp) / "facerender.glb"
            write_glb(path, state=np.asarray(values, dtype=np.float64), overwrite=True)
            return path.read_bytes()
    import trimesh

    from ..face.deform import deform
    from .regions import _model

    m = _model()
    verts = deform(m, np.asarray(values, dtype=np.float64))
    tm = trimesh.Trimesh(vertices=verts, faces=m.faces, vertex_colors=m.vertex_colors, process=False)
    return tm.export(file_type="glb")


def animation_glb(values: np.ndarray, fps: float) -> bytes:
    """A stream as the rig's animation, as ``facerender animate ... -o x.glb`` writes it."""
    from ..interop.gltf import write_glb

    with tempfile.TemporaryDirectory(prefix="facerender-studio-") as tmp:
        path = Path(tmp) / "facerender.glb"
        write_glb(path, animation=values, fps=fps, overwrite=True)
        return path.read_bytes()


def animation_job(values: np.ndarray, fps: float, fmt: str, view: dict):
    """A render-thread job: the frames of ``values`` one step at a time, then GIF or MP4 bytes
    (encoded by the CLI's own writers)."""
    from ..imagefile import write_gif, write_mp4
    from ..render import parse_background, parse_size

    width, height = parse_size(view["size"])
    mib = len(values) * width * height * 3 / 2**20
    if mib > presets()["max_animation_mib"]:
        raise StudioError(f"{len(values)} frames of {width}x{height} would take {mib:,.0f} MiB; the studio's "
                          f"limit is {presets()['max_animation_mib']} MiB (a smaller size or fewer frames)")
    if fmt == "mp4" and (width % 2 or height % 2):
        raise StudioError(f"MP4 (yuv420p) needs an even width and height, not {width}x{height}")
    if parse_background(view["background"])[1]:
        raise StudioError("animations need an opaque background")

    def job(renderer):
        frames = []
        for row in values:
            frames.append(renderer.render(row, **view))
            yield
        with tempfile.TemporaryDirectory(prefix="facerender-studio-") as tmp:
            path = Path(tmp) / f"animation.{fmt}"
            (write_gif if fmt == "gif" else write_mp4)(path, frames, fps=fps)
            return path.read_bytes()

    return job


def _number(body: dict, key: str, default: float, lo: float, hi: float) -> float:
    import math

    value = body.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise StudioError(f"{key} must be a number, not {value!r}")
    if not lo <= value <= hi:
        raise StudioError(f"{key} must lie in {lo:g}..{hi:g}, not {value:g}")
    return float(value)


def stream(session: Session, body: dict) -> tuple[np.ndarray, float]:
    """The timeline as a (frames, 66) stream: an envelope of one sentence (onset, hold, offset), keyframes
    of sentences, or a stream sentence (``keys(0: neutral, 1: joy)``), each as ``facerender animate``
    makes it (a stream sentence as ``facerender animate SENTENCE --fps F``)."""
    from .. import animate

    fps = _number(body, "fps", 25.0, 1, 120)  # the CLI's --fps range
    easing = body.get("easing", "smooth")
    if easing not in animate.EASINGS:
        raise StudioError(f"unknown easing {easing!r}; choose one of {', '.join(animate.EASINGS)}")
    domain, on_range = body.get("domain", "standard"), body.get("on_range", "error")
    limit = int(presets()["max_frames"])
    mode = body.get("mode", "envelope")
    if mode == "envelope":
        onset, hold, offset = (_number(body, k, d, 0, 3600) for k, d in (("onset", 0.4), ("hold", 0.8), ("offset", 0.4)))
        n = round((onset + hold + offset) * fps) + 1
        if n > limit:
            raise StudioError(f"the animation would have {n} frames; the studio's limit is {limit}")
        state = session.evaluate(body.get("sentence"), domain, on_range)
        return animate.envelope(state, onset, hold, offset, fps=fps, easing=easing), fps
    if mode == "stream":
        from ..streams import Stream
        from ..streams.align import resample

        value = session.evaluate_any(body.get("sentence"), domain, on_range, fps)
        if not isinstance(value, Stream):
            raise StudioError("the sentence is one facial state, not a stream: choose the envelope, or write a "
                              "stream such as keys(0: neutral, 1: joy) or envelope(joy, hold=1)")
        if value.velocity:
            raise StudioError(f"{value!r} is a velocity (FAP units per second), not a face; play the stream itself")
        if value.n_frames > limit:
            raise StudioError(f"the stream has {value.n_frames} frames; the studio's limit is {limit}")
        value = resample(value, fps)
        if len(value.values) > limit:
            raise StudioError(f"the stream has {len(value.values)} frames at {fps:g} fps; the studio's limit is {limit}")
        return value.values, value.fps
    if mode != "keyframes":
        raise StudioError(f"unknown timeline mode {mode!r}; choose envelope, keyframes or stream")
    keys = body.get("keyframes")
    if not isinstance(keys, list) or not keys:
        raise StudioError("keyframes must be a list of {time, sentence}")
    if len(keys) > limit:
        raise StudioError(f"at most {limit} keyframes")
    times, states = [], []
    for i, key in enumerate(keys):
        if not isinstance(key, dict):
            raise StudioError(f"keyframe {i + 1} must be an object with time and sentence")
        times.append(_number(key, "time", 0.0, 0, 3600))
        try:
            states.append(session.evaluate(key.get("sentence"), domain, on_range))
        except FacerenderError as exc:
            raise StudioError(f"keyframe {i + 1} ({key.get('sentence')!r}): {exc}") from None
    n = round(max(times) * fps) + 1
    if n > limit:
        raise StudioError(f"the animation would have {n} frames; the studio's limit is {limit}")
    return animate.keyframes(times, states, fps=fps, easing=easing), fps
