"""Turn facial states into pictures: camera views, the light rig, one headless renderer per process.

Both backends render into the same 4× multisampled framebuffer object (pyrender's offscreen path, which
its own OSMesa wrapper skips), so EGL and OSMesa give byte-identical pixels; lights bind in a fixed order
and normals are summed in a fixed order, so the same input gives the same bytes run after run. The face
mesh is uploaded once; each frame rewrites its vertex buffer in place, so nothing is allocated on the GPU
per frame, and pyrender's shader cache is replaced by one that does not recompile every frame on OSMesa
(the ~3 MiB-per-render leak). Presets (views, lights, material, size limits) live in ``data/views.json``,
the face shaders in ``data/shaders/``. Importing this module is cheap: pyrender loads on the first render.
"""
from __future__ import annotations

import atexit
import difflib
import json
import os
import re
import sys
import threading
import weakref
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Any, Iterable, Iterator

import numpy as np

from . import backends
from .errors import FacerenderError
from .faps import N_FAPS


class RenderError(FacerenderError, ValueError):
    """A bad render request: unknown view, bad size or background, bad state shape, wrong thread."""


# ---------------------------------------------------------------------------------------------------------
# Presets (data/views.json)
# ---------------------------------------------------------------------------------------------------------


@lru_cache(maxsize=1)
def presets() -> dict[str, Any]:
    """The camera, view, light, material and size presets from ``data/views.json``."""
    with resources.files("facerender.data").joinpath("views.json").open() as fh:
        return json.load(fh)


def view_names() -> tuple[str, ...]:
    """Names of the camera views, in the order of the presets file."""
    return tuple(presets()["views"])


@dataclass(frozen=True)
class View:
    """A camera direction around the face: yaw towards the face's own left (+), pitch upwards (+)."""

    name: str
    yaw_deg: float
    pitch_deg: float
    description: str = ""


def get_view(name: str | View) -> View:
    """The view called ``name``; an unknown name raises ``RenderError`` with the closest names."""
    if isinstance(name, View):
        return name
    views = presets()["views"]
    key = str(name).strip().lower()
    if key not in views:
        close = difflib.get_close_matches(key, list(views), n=2, cutoff=0.5)
        hint = f"; did you mean {' or '.join(close)}?" if close else ""
        raise RenderError(f"unknown view {name!r}{hint} (views: {', '.join(views)})")
    v = views[key]
    return View(key, float(v["yaw_deg"]), float(v["pitch_deg"]), v.get("description", ""))


def size_limits() -> tuple[int, int]:
    """(min, max) pixels per side accepted by the renderer."""
    s = presets()["size"]
    return int(s["min"]), int(s["max"])


def parse_size(size: int | str | tuple[int, int]) -> tuple[int, int]:
    """(width, height) from 512, "512", "640x480" (or ×) or (640, 480), checked against the size limits."""
    lo, hi = size_limits()
    if isinstance(size, (bool, np.bool_)):
        raise RenderError(f"size must be a number of pixels or WxH, not {size!r}")
    if isinstance(size, (int, np.integer)):
        w = h = int(size)
    elif isinstance(size, str):
        m = re.fullmatch(r"\s*(\d+)\s*(?:[x×X]\s*(\d+)\s*)?", size)
        if not m:
            raise RenderError(f"size {size!r} is not a number of pixels or WxH (e.g. 512 or 640x480)")
        w = int(m.group(1))
        h = int(m.group(2)) if m.group(2) else w
    elif isinstance(size, (tuple, list)) and len(size) == 2 and all(isinstance(x, (int, np.integer)) for x in size):
        w, h = int(size[0]), int(size[1])
    else:
        raise RenderError(f"size must be a number of pixels or WxH, not {size!r}")
    for side, value in (("width", w), ("height", h)):
        if not lo <= value <= hi:
            raise RenderError(f"image {side} {value} px is outside {lo}..{hi} px")
    return w, h


_NAMED_COLOURS = {"white": (255, 255, 255), "black": (0, 0, 0), "gray": (128, 128, 128), "grey": (128, 128, 128)}


def parse_background(background: str | tuple) -> tuple[tuple[int, int, int], bool]:
    """((r, g, b) 0..255, transparent?) from "white", "black", "gray", "transparent", "#rrggbb" or an RGB tuple."""
    if isinstance(background, (tuple, list)) and len(background) == 3:
        rgb = tuple(int(c) for c in background)
        if all(0 <= c <= 255 for c in rgb):
            return rgb, False  # type: ignore[return-value]
        raise RenderError(f"background colour {background!r} must have components 0..255")
    if isinstance(background, str):
        text = background.strip().lower()
        if text == "transparent":
            return (0, 0, 0), True
        if text in _NAMED_COLOURS:
            return _NAMED_COLOURS[text], False
        m = re.fullmatch(r"#?([0-9a-f]{6})", text)
        if m:
            h = m.group(1)
            return (int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)), False
    raise RenderError(
        f"background {background!r} is not white, black, gray, transparent or a #rrggbb colour"
    )


def state_values(state: Any) -> np.ndarray:
    """The (66,) int64 FAP vector of a FacialState (``.values``) or anything array-like of 66 numbers."""
    values = getattr(state, "values", state)
    try:
        arr = np.asarray(values)
    except Exception as exc:  # noqa: BLE001 - any conversion failure is a bad argument
        raise RenderError(f"cannot read a facial state from {type(state).__name__}: {exc}") from None
    if arr.shape != (N_FAPS,) or not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise RenderError(f"a facial state is {N_FAPS} numbers (FAP 3..68); got shape {arr.shape} of {arr.dtype}")
    if not np.all(np.isfinite(arr)):
        raise RenderError("a facial state must not contain NaN or infinite values")
    return arr


# ---------------------------------------------------------------------------------------------------------
# Geometry helpers (pure numpy)
# ---------------------------------------------------------------------------------------------------------


class VertexNormals:
    """Unit area-weighted vertex normals for one fixed topology, computed the same way every frame.

    Face normals (cross products, length = twice the area) are summed onto each vertex in a fixed order
    (its faces by ascending index, from zero), so the output is deterministic. The first frames sum by
    gathering (numpy only: a one-image command never imports scipy, 0.1-0.2 s of a cold start); from
    ``SPARSE_AFTER`` frames on, by a precomputed sparse incidence product, a few ms a frame faster. Both
    add the same float32 numbers in the same order, so they give the same bits (tested). Vertices used by
    no face get a zero normal.
    """

    SPARSE_AFTER = 4
    GATHER_COLUMNS = 8  # incident faces summed as dense gathers; the few vertices with more go on apart

    def __init__(self, faces: np.ndarray, n_vertices: int) -> None:
        faces = np.asarray(faces, dtype=np.int64)
        if faces.ndim != 2 or faces.shape[1] != 3:
            raise RenderError(f"faces must be (F, 3), not {faces.shape}")
        if len(faces) and (faces.min() < 0 or faces.max() >= n_vertices):
            raise RenderError(f"faces index vertices outside 0..{n_vertices - 1}")
        self.n_vertices = int(n_vertices)
        self._faces = faces
        self._corners = [np.ascontiguousarray(faces[:, k]) for k in range(3)]
        self._calls = 0
        self._incidence = None
        # gather tables: for vertex v, its k-th face (ascending) or the zero row at index F
        n_faces = len(faces)
        vert = faces.ravel()
        face = np.repeat(np.arange(n_faces), 3)
        order = np.lexsort((face, vert))
        vs, fs = vert[order], face[order]
        keep = np.ones(len(vs), dtype=bool)  # a face naming a vertex twice has zero area: count it once
        keep[1:] = (vs[1:] != vs[:-1]) | (fs[1:] != fs[:-1])
        vs, fs = vs[keep], fs[keep]
        valence = np.bincount(vs, minlength=self.n_vertices)
        starts = np.concatenate([[0], np.cumsum(valence)[:-1]])
        slot = np.arange(len(vs)) - starts[vs]
        width = max(int(valence.max()) if len(valence) else 0, 1)
        k = min(self.GATHER_COLUMNS, width)
        low = slot < k
        table = np.full((k, self.n_vertices), n_faces, dtype=np.int64)  # column j: every vertex's j-th face
        table[slot[low], vs[low]] = fs[low]
        self._gather_cols = list(table)
        self._many = np.nonzero(valence > k)[0]  # the few vertices with more faces, summed on apart
        row = np.full(self.n_vertices, -1, dtype=np.int64)
        row[self._many] = np.arange(len(self._many))
        rest = np.full((width - k, len(self._many)), n_faces, dtype=np.int64)
        rest[slot[~low] - k, row[vs[~low]]] = fs[~low]
        self._many_cols = list(rest)

    def _face_normals(self, vertices: np.ndarray, pad: bool) -> np.ndarray:
        x, y, z = np.ascontiguousarray(np.asarray(vertices).T, dtype=np.float32)
        f0, f1, f2 = self._corners
        x0, y0, z0 = x[f0], y[f0], z[f0]
        ax, ay, az = x[f1] - x0, y[f1] - y0, z[f1] - z0
        bx, by, bz = x[f2] - x0, y[f2] - y0, z[f2] - z0
        n = len(f0)
        face_n = np.zeros((n + 1, 3), dtype=np.float32) if pad else np.empty((n, 3), dtype=np.float32)
        face_n[:n, 0] = ay * bz - az * by
        face_n[:n, 1] = az * bx - ax * bz
        face_n[:n, 2] = ax * by - ay * bx
        return face_n

    def _sum_gathered(self, face_n: np.ndarray) -> np.ndarray:
        out = np.zeros((self.n_vertices, 3), dtype=np.float32)
        tmp = np.empty_like(out)
        for col in self._gather_cols:
            np.take(face_n, col, axis=0, out=tmp)
            out += tmp
        if len(self._many):
            acc = out[self._many]
            for col in self._many_cols:
                acc += face_n[col]
            out[self._many] = acc
        return out

    def _sparse(self):
        if self._incidence is None:
            import scipy.sparse as sparse

            faces, n_faces = self._faces, len(self._faces)
            incidence = sparse.csr_matrix((np.ones(3 * n_faces), (faces.ravel(), np.repeat(np.arange(n_faces), 3))),
                                          shape=(self.n_vertices, n_faces))
            incidence.sum_duplicates()
            incidence.data[:] = 1.0  # a face naming a vertex twice has zero area: once, as in the gather
            self._incidence = incidence.astype(np.float32)
        return self._incidence

    def __call__(self, vertices: np.ndarray, sparse: bool | None = None) -> np.ndarray:
        """(V, 3) float32 unit normals of ``vertices`` (V, 3).

        Computed in float32 (what the GPU receives anyway): 40 % faster than float64, within 3e-4.
        ``sparse`` forces one way of summing (the default picks by the number of frames so far)."""
        self._calls += 1
        if sparse is None:
            sparse = self._calls > self.SPARSE_AFTER
        if sparse:
            out = np.asarray(self._sparse() @ self._face_normals(vertices, pad=False))
        else:
            out = self._sum_gathered(self._face_normals(vertices, pad=True))
        length = np.sqrt(np.einsum("ij,ij->i", out, out))
        length[length == 0] = 1.0
        out /= length[:, None]
        return out


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit area-weighted vertex normals (see ``VertexNormals``; keep one of those for many frames)."""
    return VertexNormals(faces, len(vertices))(vertices)


def _rotation_yx(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    """3×3 rotation taking +z to the direction at yaw (towards +x) and pitch (towards +y): pitch, then yaw."""
    y, p = np.radians(yaw_deg), -np.radians(pitch_deg)
    ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
    rx = np.array([[1, 0, 0], [0, np.cos(p), -np.sin(p)], [0, np.sin(p), np.cos(p)]])
    return ry @ rx


def frame_camera(vertices: np.ndarray, view: View, yfov: float, aspect: float, margin: float) -> tuple[np.ndarray, float, float]:
    """(4×4 camera pose, znear, zfar) so that ``vertices`` fill the frame from ``view`` with ``margin``.

    The camera looks along its −z; its distance is the smallest at which every vertex projects inside the
    frame shrunk by ``margin``, and it aims at the centre of the projected extent.
    """
    rot = _rotation_yx(view.yaw_deg, view.pitch_deg)
    centre = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    local = (vertices - centre) @ rot  # camera-aligned coordinates: x right, y up, z towards camera
    ty = np.tan(yfov / 2) * (1 - margin)
    tx = ty * aspect
    # Aim at the middle of the extents, then find the distance d where |x|/(d - z) <= tx and |y|/(d - z) <= ty.
    mid = np.array([0.5 * (local[:, 0].min() + local[:, 0].max()), 0.5 * (local[:, 1].min() + local[:, 1].max())])
    xy = local[:, :2] - mid
    d = float(np.max(np.maximum(np.abs(xy[:, 0]) / tx, np.abs(xy[:, 1]) / ty) + local[:, 2]))
    pose = np.eye(4)
    pose[:3, :3] = rot
    pose[:3, 3] = centre + rot @ np.array([mid[0], mid[1], d])
    depth = d - local[:, 2]
    znear = max(float(depth.min()) * 0.5, 1e-4)
    zfar = float(depth.max()) * 2.0
    return pose, znear, zfar


def framing_vertices(model, vertices: np.ndarray) -> np.ndarray:
    """The vertices a view frames: the head from the top down to a little below the chin (not the neck).

    Uses the model's chin feature point 2.1 when it has one (a vertex index or a position); otherwise
    the whole mesh. The band below the chin (12 % of the chin-to-top height) leaves room for an open jaw.
    """
    fps = getattr(model, "feature_points", None)
    chin = None
    try:
        chin = fps["2.1"] if fps is not None else None
    except (KeyError, TypeError, IndexError):
        chin = None
    if chin is None:
        return vertices
    chin_y = float(vertices[int(chin), 1]) if np.ndim(chin) == 0 else float(np.asarray(chin, dtype=float)[1])
    top = float(vertices[:, 1].max())
    keep = vertices[:, 1] >= chin_y - 0.12 * (top - chin_y)
    return vertices[keep] if keep.sum() >= 3 else vertices


def light_poses(camera_pose: np.ndarray) -> list[tuple[dict, np.ndarray]]:
    """The presets' lights, each with a 4×4 pose (its −z is the light's direction) fixed to the camera."""
    out = []
    for light in presets()["lights"]:
        local = np.eye(4)
        local[:3, :3] = _rotation_yx(float(light["azimuth_deg"]), float(light["elevation_deg"]))
        out.append((light, camera_pose @ local))
    return out


def linear_colours(vertex_colors: np.ndarray) -> np.ndarray:
    """(V, 4) linear-light RGBA floats from sRGB vertex colours (uint8 or 0..1 floats).

    pyrender's shader multiplies the vertex colour into the linear lit result and then applies a 1/2.2
    gamma, so sRGB colours must be linearised with the same 2.2 exponent to come out as authored.
    """
    c = np.asarray(vertex_colors)
    c = c.astype(np.float64) / 255.0 if np.issubdtype(c.dtype, np.integer) else c.astype(np.float64)
    if c.ndim != 2 or c.shape[1] not in (3, 4):
        raise RenderError(f"vertex colours must be (V, 3) or (V, 4), not {c.shape}")
    if c.shape[1] == 3:
        c = np.hstack([c, np.ones((len(c), 1))])
    c[:, :3] = np.power(np.clip(c[:, :3], 0.0, 1.0), 2.2)
    return c


def unpremultiply(rgba: np.ndarray) -> np.ndarray:
    """Straight-alpha RGBA from the resolved framebuffer, which is premultiplied (cleared to 0,0,0,0)."""
    a = rgba[..., 3:4].astype(np.uint32)
    rgb = rgba[..., :3].astype(np.uint32)
    straight = np.where(a > 0, (rgb * 255 + a // 2) // np.maximum(a, 1), 0)
    return np.concatenate([np.minimum(straight, 255).astype(np.uint8), rgba[..., 3:4]], axis=-1)


# ---------------------------------------------------------------------------------------------------------
# The face (adapter over facerender.face)
# ---------------------------------------------------------------------------------------------------------


def default_face(model=None):
    """(model, deform_fn): the default face model (or the named one: a shipped identity's name, a model
    folder, a FaceModel) and the function (model, values) -> (V, 3) vertices."""
    try:
        from .face.deform import deform
        from .face.registry import resolve_model
    except ImportError as exc:
        raise RenderError(f"the face model is not available ({exc})") from None

    return resolve_model(model), deform


# ---------------------------------------------------------------------------------------------------------
# The renderer
# ---------------------------------------------------------------------------------------------------------


FACE_SHADERS = resources.files("facerender.data").joinpath("shaders")


class _StableProgramCache:
    """pyrender's shader cache keyed without the GL context object, serving facerender's face shaders.

    Lit meshes get ``data/shaders/face.vert``/``face.frag`` (same inputs and uniforms as pyrender's PBR
    ``mesh.vert``/``mesh.frag``, far cheaper on llvmpipe); other passes keep pyrender's shaders.

    pyrender keys its cache on ``OpenGL.contextdata.getContext()``; on OSMesa that is a fresh ctypes
    pointer object each call, equal-hashing but never ``==``, so every frame compiled a new shader program
    (about 3 MiB of LLVM code per render, and slow). One context lives per process here, so the context
    needs no place in the key.
    """

    def __init__(self, face_shaders: bool = True) -> None:
        import os

        import pyrender.shader_program as sp

        self.face_shaders = face_shaders
        self._sp = sp
        self.shader_dir = os.path.join(os.path.dirname(os.path.realpath(sp.__file__)), "shaders")
        self._program_cache: dict = {}

    def get_program(self, vertex_shader, fragment_shader, geometry_shader=None, defines=None):
        import os

        defines = dict(defines or {})
        names = [x for x in (vertex_shader, fragment_shader, geometry_shader) if x is not None]
        key = (tuple(names), tuple(sorted(defines.items())))
        program = self._program_cache.get(key)
        if program is None:
            paths = [os.path.join(self.shader_dir, n) if n else None for n in (vertex_shader, fragment_shader, geometry_shader)]
            if self.face_shaders and (vertex_shader, fragment_shader, geometry_shader) == ("mesh.vert", "mesh.frag", None):
                paths = [str(FACE_SHADERS.joinpath("face.vert")), str(FACE_SHADERS.joinpath("face.frag")), None]
            program = self._sp.ShaderProgram(vertex_shader=paths[0], fragment_shader=paths[1],
                                              geometry_shader=paths[2], defines=defines)
            self._program_cache[key] = program
        return program

    def clear(self) -> None:
        for program in self._program_cache.values():
            program.delete()
        self._program_cache = {}

    def __len__(self) -> int:
        return len(self._program_cache)


def _ordered_scene_class(pyrender):
    """A pyrender Scene whose light nodes come in the order they were added.

    pyrender binds lights to shader slots by iterating a set of nodes, i.e. in an order that follows
    memory addresses and changes from process to process; the shader sums the lights in slot order, so
    rounding moved a few edge pixels by one level between runs. Lights in a fixed order fix that.
    """

    class OrderedScene(pyrender.Scene):
        @property
        def light_nodes(self):
            nodes = super().light_nodes
            return [n for n in self.light_order if n in nodes]

        @property
        def light_order(self):
            if not hasattr(self, "_light_order"):
                self._light_order = []
            return self._light_order

        def add_node(self, node, parent_node=None):
            super().add_node(node, parent_node=parent_node)
            if node.light is not None:
                self.light_order.append(node)

    return OrderedScene


MSAA_SAMPLES = 4  # pyrender's own count: every picture the CLI, the goldens and exports make


def _sample_counts(GL) -> tuple[int, ...]:
    """0 and the multisample counts the current context gives colour and depth renderbuffers exactly
    (llvmpipe: 4 only; it rounds any other count up to 4)."""
    import ctypes

    counts = None
    for fmt in (GL.GL_RGBA8, GL.GL_DEPTH_COMPONENT24):
        try:
            n = ctypes.c_int(0)
            GL.glGetInternalformativ(GL.GL_RENDERBUFFER, fmt, GL.GL_NUM_SAMPLE_COUNTS, 1, ctypes.byref(n))
            got = (ctypes.c_int * max(n.value, 1))()
            GL.glGetInternalformativ(GL.GL_RENDERBUFFER, fmt, GL.GL_SAMPLES, n.value, got)
            have = {int(x) for x in got[:n.value]}
        except Exception:  # noqa: BLE001 - no GL 4.2 query: pyrender's own count is known to work
            have = {MSAA_SAMPLES}
        counts = have if counts is None else counts & have
    return tuple(sorted({0, MSAA_SAMPLES} | (counts or set())))


def _sampled_renderer_class(pyrender):
    """pyrender's Renderer with the multisample count of its offscreen framebuffer in ``samples``.

    pyrender hard-codes 4 samples. With ``samples == 4`` this is pyrender's own framebuffer, untouched;
    another count re-specifies the storage of its two multisample renderbuffers (colour, depth) after
    pyrender made them, and changing the count again re-specifies them again. 0 is no multisampling,
    about twice as fast on llvmpipe (the studio's drag previews; ``Renderer.render(msaa=0)``).
    """

    class SampledRenderer(pyrender.Renderer):
        samples = MSAA_SAMPLES
        _fb_samples = MSAA_SAMPLES  # the count of the framebuffer as pyrender made it or we re-specified it

        def _configure_main_framebuffer(self):
            super()._configure_main_framebuffer()
            if self._fb_samples != self.samples:
                from OpenGL import GL

                w, h = self._main_fb_dims
                for buffer, fmt in ((self._main_cb_ms, GL.GL_RGBA), (self._main_db_ms, GL.GL_DEPTH_COMPONENT24)):
                    GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, buffer)
                    GL.glRenderbufferStorageMultisample(GL.GL_RENDERBUFFER, self.samples, fmt, w, h)
                GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, 0)
                self._fb_samples = self.samples

        def _delete_main_framebuffer(self):
            super()._delete_main_framebuffer()
            self._fb_samples = MSAA_SAMPLES  # pyrender's next one has its own 4 samples

    return SampledRenderer


_LOD_NEEDS = ("region", "region_names", "feature_points", "contours", "vertex_colors", "_cache")


def check_detail(detail: str) -> str:
    """``detail`` lower-cased if it is "full", "auto" or a level name, else a ``RenderError`` naming them."""
    from .face import lod

    try:
        return lod.check_detail(detail)
    except lod.LODError as exc:
        raise RenderError(str(exc)) from None


class _GLMesh:
    """One render mesh on the GPU: the full face, or a level of detail drawing the ``keep`` rows of the
    deformed full-model vertices (``face/lod.py``). Its interleaved vertex buffer is rewritten in place."""

    def __init__(self, pyrender, name: str, keep: np.ndarray | None, faces: np.ndarray, neutral: np.ndarray,
                 colours: np.ndarray, material, full_normals: "VertexNormals | None" = None, *,
                 rest: np.ndarray, lines: np.ndarray) -> None:
        self.name = name
        self.keep = keep
        self.faces = faces
        pick = (lambda a: a) if keep is None else (lambda a: a[keep])
        rows, cols = pick(neutral), pick(colours)
        rest, lines = pick(rest).astype(np.float32), pick(lines).astype(np.float32)
        self.n_vertices = len(rows)
        self.full_normals = full_normals  # shade with the full mesh's normals at the kept vertices
        self.normals = VertexNormals(faces, self.n_vertices)
        # Interleaved vertex buffer exactly as pyrender lays it out: position(3), normal(3), tangent(4),
        # texcoord_0(2), colour(4); the tangent and texcoord slots carry the rest position + crease gain and
        # the crease lines of the kept vertices (face/creases.py), so a level of detail creases like the face.
        self.interleaved = np.zeros((self.n_vertices, 16), dtype=np.float32)
        self.interleaved[:, 6:10] = rest
        self.interleaved[:, 10:12] = lines
        self.interleaved[:, 12:16] = cols
        self.primitive = pyrender.Primitive(
            positions=rows.astype(np.float32), normals=self.normals(rows).astype(np.float32),
            tangents=rest, texcoord_0=lines, color_0=cols.astype(np.float32), indices=faces.astype(np.uint32),
            material=material, mode=4,
        )
        self.mesh = pyrender.Mesh([self.primitive])
        self.last_values: np.ndarray | None = None
        self.buffer = None

    def bind_buffer(self) -> None:
        self.buffer = self.primitive._buffers[0]  # made when pyrender added the mesh to the context

    def rows(self, vertices: np.ndarray) -> np.ndarray:
        return vertices if self.keep is None else vertices[self.keep]

    def vertex_normals(self, vertices: np.ndarray) -> np.ndarray:
        """Normals of this mesh for full-model ``vertices`` (V, 3)."""
        if self.full_normals is not None:
            return self.full_normals(vertices)[self.keep]
        return self.normals(self.rows(vertices))

    def upload(self, gl, vertices: np.ndarray, normals: np.ndarray | None) -> None:
        rows = self.rows(vertices)
        self.interleaved[:, 0:3] = rows
        self.interleaved[:, 3:6] = self.vertex_normals(vertices) if normals is None else normals
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self.buffer)
        gl.glBufferSubData(gl.GL_ARRAY_BUFFER, 0, self.interleaved.nbytes, self.interleaved)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, 0)


class Renderer:
    """A headless renderer of one face model with an explicit lifetime, like pyrender's OffscreenRenderer.

    Use it as a context manager (``with Renderer() as r: r.render(...)``) or call ``close()``; it belongs to
    the thread that made it (another thread gets a ``RenderError`` naming both) and to its process (a
    forked child never touches the parent's GL context). A failure half-way through ``__init__`` releases
    the context it took. ``render()`` keeps one per process for you. Several may coexist (each has its own
    GL context, and closing one leaves the shared EGL display alone), all on the process's one backend:
    "egl", "mesa" (EGL on Mesa's llvmpipe only), "osmesa" or None (``PYOPENGL_PLATFORM``, else EGL, else
    OSMesa); ``device`` picks the EGL device (index, "gpu" or "software"; default ``FACERENDER_EGL_DEVICE``,
    else the first GPU, else device 0). ``model`` needs ``vertices`` (V, 3), ``faces`` (F, 3,
    counter-clockwise outward) and ``vertex_colors`` (V, 3|4); ``deform_fn(model, values) -> (V, 3)``.
    """

    _closed = True  # until __init__ has finished (so close() of a half-made renderer is safe)
    _forked = False
    _platform = None
    _renderer = None

    def __init__(self, backend: str | None = None, model=None, deform_fn=None, device: str | int | None = None,
                 detail: str = "full", msaa: int = MSAA_SAMPLES) -> None:
        self.detail = check_detail(detail)
        self.backend = backends.choose(backend)
        if model is None or isinstance(model, (str, os.PathLike)) or (deform_fn is None and _is_face_model(model)):
            model, default_deform = default_face(model)
            deform_fn = deform_fn or default_deform
        if deform_fn is None:
            raise RenderError("a custom model needs its deform function: Renderer(model=m, deform_fn=f)")
        self.model = model
        self._deform = deform_fn
        self._deformed: tuple[np.ndarray, np.ndarray] | None = None  # (values, vertices) of the last deform
        self._thread = threading.get_ident()
        self._thread_name = threading.current_thread().name
        self._pid = os.getpid()
        parent = backends.context_inherited()
        if parent is not None:
            raise RenderError(f"this process ({self._pid}) was forked from process {parent} after that one had made an "
                              f"OpenGL context; Mesa cannot make another in a forked child (it would hang): start "
                              f"workers with multiprocessing's 'spawn' or 'forkserver' method, or fork before rendering")
        self._platform, self.device = backends.create_platform(self.backend, device=device)
        try:
            self._setup(model)
            self.msaa = self._check_msaa(msaa)
        except BaseException:
            self._release()  # the context and whatever GL objects were made before the failure
            raise
        self._closed = False
        _LIVE.add(self)

    def _setup(self, model) -> None:
        import pyrender
        from OpenGL import GL
        from pyrender.constants import RenderFlags

        from .face.creases import crease_attributes

        self._gl = GL
        self._flags_rgb = RenderFlags.OFFSCREEN
        self._flags_rgba = RenderFlags.OFFSCREEN | RenderFlags.RGBA
        self._renderer = _sampled_renderer_class(pyrender)(64, 64)
        self._renderer._program_cache = _StableProgramCache()

        neutral = np.asarray(model.vertices, dtype=np.float64)
        self._colours = linear_colours(model.vertex_colors)
        self._neutral = neutral
        self._n_vertices = len(neutral)
        # The face shader shades compressed skin from the rest position, crease gain and crease lines
        # (face/creases.py); every render mesh (the full face or a level of detail) carries its rows of them.
        gain, lines = crease_attributes(model)
        self._rest = np.concatenate([neutral, gain[:, None]], axis=1).astype(np.float32)
        self._lines = np.asarray(lines, dtype=np.float32)
        mat = presets()["material"]
        self._material = pyrender.MetallicRoughnessMaterial(
            baseColorFactor=[1.0, 1.0, 1.0, 1.0], metallicFactor=float(mat["metallic"]),
            roughnessFactor=float(mat["roughness"]), doubleSided=False,
        )
        full = _GLMesh(pyrender, "full", None, np.ascontiguousarray(model.faces, dtype=np.int64), neutral,
                       self._colours, self._material, rest=self._rest, lines=self._lines)
        self._meshes = {"full": full}
        self._active = full
        self._scene = _ordered_scene_class(pyrender)(bg_color=[1.0, 1.0, 1.0, 1.0], ambient_light=presets()["ambient"])
        self._scene.add(full.mesh)
        cam = presets()["camera"]
        self._yfov = float(np.radians(cam["yfov_deg"]))
        self._margin = float(cam["margin"])
        self._camera = pyrender.PerspectiveCamera(yfov=self._yfov, aspectRatio=1.0)
        self._camera_node = self._scene.add(self._camera)
        self._light_nodes = []
        for light in presets()["lights"]:
            node = self._scene.add(pyrender.DirectionalLight(color=light["color"], intensity=float(light["intensity"])))
            self._light_nodes.append(node)
        self._frame_on = framing_vertices(model, neutral)
        self._framing: dict[tuple, tuple[np.ndarray, float, float]] = {}
        # Upload the mesh once (pyrender adds it to the context on its first render).
        self._platform.make_current()
        self.sample_counts = _sample_counts(GL)
        self._renderer._update_context(self._scene, self._flags_rgb)
        full.bind_buffer()
        self.frames_rendered = 0

    @property
    def _vertex_buffer(self):
        """The GL vertex buffer of the render mesh drawn last (rewritten in place every frame)."""
        return self._active.buffer

    def _vertices_for(self, values: np.ndarray) -> np.ndarray:
        """The deformed full-model vertices of ``values``: one deform serves every render mesh (a studio draft
        and then the full picture of the same state deform once)."""
        cached = self._deformed
        if cached is None or not np.array_equal(values, cached[0]):
            cached = (values.copy(), np.asarray(self._deform(self.model, values), dtype=np.float64))
            self._deformed = cached
        return cached[1]

    def _check_msaa(self, msaa) -> int:
        """``msaa`` if this context draws exactly that many samples (``sample_counts``), else a ``RenderError``."""
        counts = self.sample_counts
        if isinstance(msaa, (bool, np.bool_)) or not isinstance(msaa, (int, np.integer)) or int(msaa) not in counts:
            raise RenderError(f"msaa must be one of {', '.join(map(str, counts))} samples (0: none) on this "
                              f"renderer ({self.backend}), not {msaa!r}")
        return int(msaa)

    def level(self, size: int | str | tuple[int, int] = 512, detail: str | None = None) -> str:
        """The render mesh used at ``size`` with ``detail`` (default: the renderer's): "full" or a level name."""
        width, height = parse_size(size)
        return self._mesh_for(self.detail if detail is None else check_detail(detail), width, height).name

    def _mesh_for(self, detail: str, width: int, height: int) -> "_GLMesh":
        if detail == "full" or not all(hasattr(self.model, a) for a in _LOD_NEEDS):
            return self._meshes["full"]  # a model without regions and points has no levels
        from .face import lod

        level = lod.render_mesh(self.model, detail, width, height)
        if level is None:
            return self._meshes["full"]
        mesh = self._meshes.get(level.name)
        if mesh is None:
            full = self._meshes["full"]
            mesh = self._add_mesh(level.name, level.keep, level.faces, full.normals if level.full_normals else None)
            self._meshes[level.name] = mesh
        return mesh

    def _add_mesh(self, name: str, keep: np.ndarray, faces: np.ndarray,
                  full_normals: "VertexNormals | None" = None) -> "_GLMesh":
        """A hidden render mesh drawing the ``keep`` rows of the deformed vertices with ``faces``, in the scene and
        on the GPU (a level of detail; the speed benchmark's floor proxy)."""
        import pyrender

        mesh = _GLMesh(pyrender, name, keep, faces, self._neutral, self._colours, self._material, full_normals,
                       rest=self._rest, lines=self._lines)
        mesh.mesh.is_visible = False
        self._scene.add(mesh.mesh)
        self._renderer._update_context(self._scene, self._flags_rgb)
        mesh.bind_buffer()
        return mesh

    def _activate(self, mesh: "_GLMesh") -> None:
        if mesh is not self._active:
            self._active.mesh.is_visible = False
            mesh.mesh.is_visible = True
            self._active = mesh

    # -- per-frame ---------------------------------------------------------------------------------------

    def _check_thread(self) -> None:
        if self._forked or os.getpid() != self._pid:
            raise RenderError(f"this renderer was made in process {self._pid} before a fork; process {os.getpid()} "
                              f"cannot use its GL context: create a new Renderer in the child")
        if self._closed:
            raise RenderError("this renderer has been closed")
        here = threading.get_ident()
        if here != self._thread:
            raise RenderError(f"this renderer was created in thread {self._thread_name!r} (id {self._thread}) and is "
                              f"used from thread {threading.current_thread().name!r} (id {here}); a GL context belongs to one "
                              f"thread: create a Renderer in each thread (or use processes for parallelism)")

    def vertices(self, state: Any) -> np.ndarray:
        """The deformed (V, 3) vertices for ``state``."""
        values = state_values(state)
        return np.asarray(self._deform(self.model, values), dtype=np.float64)

    def _upload(self, vertices: np.ndarray, normals: np.ndarray | None = None) -> None:
        """Write the active mesh's vertex buffer from full-model ``vertices`` (V, 3); ``normals`` are the
        active mesh's own (its kept rows), else computed here."""
        if vertices.shape != (self._n_vertices, 3):
            raise RenderError(f"deformed vertices have shape {vertices.shape}, expected ({self._n_vertices}, 3)")
        mesh = self._active
        if normals is not None and np.shape(normals) != (mesh.n_vertices, 3):
            raise RenderError(f"normals have shape {np.shape(normals)}, expected ({mesh.n_vertices}, 3)")
        mesh.upload(self._gl, vertices, normals)

    def _place_camera(self, view: View, width: int, height: int) -> None:
        aspect = width / height
        key = (view.name, view.yaw_deg, view.pitch_deg, aspect)
        if key not in self._framing:  # framed on the neutral face, so the camera holds still while it moves
            self._framing[key] = frame_camera(self._frame_on, view, self._yfov, aspect, self._margin)
        pose, znear, zfar = self._framing[key]
        self._camera.aspectRatio = aspect
        self._camera.znear = znear
        self._camera.zfar = zfar
        self._scene.set_pose(self._camera_node, pose)
        for node, (_, lpose) in zip(self._light_nodes, light_poses(pose)):
            self._scene.set_pose(node, lpose)

    def render(self, state: Any, size: int | str | tuple[int, int] = 512, view: str | View = "front",
               background: str | tuple = "white", detail: str | None = None, msaa: int | None = None) -> np.ndarray:
        """An (H, W, 3) uint8 image of ``state``, or (H, W, 4) straight-alpha RGBA if ``background`` is transparent.

        ``detail`` ("full", "auto" or a level of ``data/lod.json``; default the renderer's) picks the render mesh;
        ``msaa`` the multisample count (default the renderer's, 4 unless told: every CLI picture; 0 is a draft)."""
        self._check_thread()
        samples = self.msaa if msaa is None else self._check_msaa(msaa)
        width, height = parse_size(size)
        v = get_view(view)
        rgb, transparent = parse_background(background)
        values = state_values(state)
        self._platform.make_current()
        self._activate(self._mesh_for(self.detail if detail is None else check_detail(detail), width, height))
        mesh = self._active
        if mesh.last_values is None or not np.array_equal(values, mesh.last_values):  # else already on the GPU
            self._upload(self._vertices_for(values))
            mesh.last_values = values.copy()
        return self._draw(v, width, height, rgb, transparent, samples)

    def render_vertices(self, vertices: np.ndarray, size=512, view="front", background="white",
                        normals: np.ndarray | None = None, detail: str | None = None,
                        msaa: int | None = None) -> np.ndarray:
        """Render already deformed (V, 3) vertices (for callers that deform in batches); ``normals``, if given,
        must be ``self.normals_for(vertices, size, detail)`` computed by the caller (e.g. on another thread)."""
        self._check_thread()
        samples = self.msaa if msaa is None else self._check_msaa(msaa)
        width, height = parse_size(size)
        v = get_view(view)
        rgb, transparent = parse_background(background)
        self._platform.make_current()
        self._activate(self._mesh_for(self.detail if detail is None else check_detail(detail), width, height))
        self._upload(np.asarray(vertices, dtype=np.float64), normals)
        self._active.last_values = None
        return self._draw(v, width, height, rgb, transparent, samples)

    def normals_function(self, size=512, detail: str | None = None):
        """(function full-model vertices (V, 3) -> normals of the render mesh used at ``size``, its name);
        pure numpy, so a caller may run it on another thread. Call from the renderer's thread (it may
        prepare the mesh)."""
        self._check_thread()
        width, height = parse_size(size)
        self._platform.make_current()
        mesh = self._mesh_for(self.detail if detail is None else check_detail(detail), width, height)
        return mesh.vertex_normals, mesh.name

    def frames(self, states: Iterable[Any] | np.ndarray, **kwargs) -> Iterator[np.ndarray]:
        """Render a stream of states ((N, 66) array or iterable of states) one image at a time."""
        for state in states:
            yield self.render(state, **kwargs)

    def _draw(self, view: View, width: int, height: int, rgb: tuple[int, int, int], transparent: bool,
              samples: int = MSAA_SAMPLES) -> np.ndarray:
        self._place_camera(view, width, height)
        self._renderer.samples = samples
        self._renderer.viewport_width = width
        self._renderer.viewport_height = height
        if transparent:
            self._scene.bg_color = np.array([0.0, 0.0, 0.0, 0.0])
            color, _ = self._renderer.render(self._scene, self._flags_rgba)
            image = unpremultiply(color)
        else:
            self._scene.bg_color = np.array([rgb[0] / 255, rgb[1] / 255, rgb[2] / 255, 1.0])
            color, _ = self._renderer.render(self._scene, self._flags_rgb)
            image = np.ascontiguousarray(color)
        self.frames_rendered += 1
        return image

    # -- introspection and teardown ------------------------------------------------------------------------

    def program_count(self) -> int:
        """Number of compiled shader programs (constant after the first frame of each kind; a leak check)."""
        return len(self._renderer._program_cache._program_cache)

    def signature(self) -> dict[str, str]:
        """What determines the pixels besides the input: backend, GL renderer/version, library versions."""
        self._check_thread()
        self._platform.make_current()
        gl = self._gl

        def gl_string(name: int) -> str:
            value = gl.glGetString(name)
            return value.decode("ascii", "replace") if isinstance(value, bytes) else str(value)

        from importlib import metadata

        def version(dist: str) -> str:
            try:
                return metadata.version(dist)
            except metadata.PackageNotFoundError:
                return "not installed"

        return {
            "backend": backends.PLATFORM[self.backend],  # "mesa" is the EGL platform (egl_device says which)
            "gl_vendor": gl_string(gl.GL_VENDOR),
            "gl_renderer": gl_string(gl.GL_RENDERER),
            "gl_version": gl_string(gl.GL_VERSION),
            "glsl_version": gl_string(gl.GL_SHADING_LANGUAGE_VERSION),
            "framebuffer": f"offscreen FBO, {self.msaa}x MSAA, RGBA8 + DEPTH24",
            "facerender": version("facerender"),
            "pyrender2": version("pyrender2"),
            "PyOpenGL": version("PyOpenGL"),
            "numpy": version("numpy"),
            "trimesh": version("trimesh"),
            "Pillow": version("Pillow"),
            # informational (golden.INFORMATIONAL_KEYS): shown in failure reports, not part of the tier-1 key
            "egl_device": self.device.describe() if self.device is not None else "",
            **backends.host_cpu(),
        }

    def close(self) -> None:
        """Free the GL objects and the context; closing twice is harmless. Only from the creating thread."""
        if self._closed:
            return
        if self._forked or os.getpid() != self._pid:  # the parent's context: forget it, never touch it
            self._closed = True
            return
        if threading.get_ident() != self._thread:
            self._check_thread()  # raises, naming both threads
        self._closed = True
        _LIVE.discard(self)
        self._release()

    def _release(self) -> None:
        """Delete pyrender's GL objects and the context (teardown must not raise)."""
        renderer, platform = self._renderer, self._platform
        self._renderer = self._platform = None
        try:
            if platform is not None:
                platform.make_current()
            if renderer is not None:
                renderer.delete()
        except Exception:  # noqa: BLE001
            pass
        try:
            if platform is not None:
                backends.release_platform(self.backend, platform)
        except Exception:  # noqa: BLE001
            pass

    def __enter__(self) -> "Renderer":
        self._check_thread()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        return self._closed


_LIVE: "weakref.WeakSet[Renderer]" = weakref.WeakSet()


def _after_fork_in_child() -> None:
    """In a forked child, every inherited renderer is dead: its GL context and driver threads are the parent's."""
    global _renderer
    for r in list(_LIVE):
        r._forked = True
    _LIVE.clear()
    _model_renderers.clear()
    _renderer = None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)


# ---------------------------------------------------------------------------------------------------------
# The per-process renderer
# ---------------------------------------------------------------------------------------------------------

_renderer: Renderer | None = None
_model_renderers: dict = {}  # id(FaceModel) -> Renderer of another face model (``model=``), per process
_lock = threading.Lock()


def _is_face_model(obj) -> bool:
    from .face.model import FaceModel

    return isinstance(obj, FaceModel)


def get_renderer(backend: str | None = None, device: str | int | None = None, model=None) -> Renderer:
    """The process's renderer, created on first use; asking for a different backend afterwards is an error.

    ``device`` (EGL only) applies when the renderer is made; asking for another one later is an error too.
    ``model`` (a shipped identity's name, a model folder or a FaceModel; None is the default face) gets a
    renderer of its own, kept for the process like the default one.
    """
    global _renderer
    if model is not None:
        face, _ = default_face(model)
        from .face.model import FaceModel

        if face is not FaceModel.default():
            with _lock:
                r = _model_renderers.get(id(face))
                if r is None or r.closed or r.model is not face:
                    if _renderer is not None and not _renderer.closed and backend is None:
                        backend = _renderer.backend
                    r = Renderer(backend=backend, device=device, model=face)
                    _model_renderers[id(face)] = r
                    atexit.register(_close_process_renderer)
                return r
    with _lock:
        if _renderer is None or _renderer.closed:
            _renderer = Renderer(backend=backend, device=device)
            atexit.register(_close_process_renderer)
        else:
            if backend is not None:
                backends.choose(backend)  # raises BackendError when it differs from the process's backend
            if device not in (None, "") and _renderer.device is not None:
                wanted = backends.select_device(backends.egl_devices(), device, mesa=_renderer.backend == "mesa")
                if wanted.index != _renderer.device.index:
                    raise RenderError(f"this process already renders on EGL {_renderer.device.describe()}; for "
                                      f"{wanted.describe()} make a Renderer(device={wanted.index}) of your own")
        return _renderer


def _close_process_renderer() -> None:
    global _renderer
    for r in list(_model_renderers.values()) + [_renderer]:
        if r is not None and threading.get_ident() == r._thread:
            r.close()
    _model_renderers.clear()
    _renderer = None


def render(state: Any, size: int | str | tuple[int, int] = 512, view: str = "front", background: str = "white",
           backend: str | None = None, device: str | int | None = None, detail: str = "full",
           model=None) -> np.ndarray:
    """Render a facial state: (H, W, 3) uint8, or (H, W, 4) RGBA when ``background="transparent"``.

    ``state`` is a FacialState or 66 FAP values (FAP 3..68). ``model`` is a shipped identity's name
    (``facerender model list``), a model folder or a FaceModel; None is the default face. Uses one
    renderer per process and model, made lazily.
    ``detail``: "full" (the model's own mesh), "auto" (a lighter level of detail chosen by the size) or a
    level named in ``data/lod.json`` (``face/lod.py``).
    """
    parse_size(size)  # validate before paying for a GL context
    get_view(view)
    parse_background(background)
    detail = check_detail(detail)
    return get_renderer(backend, device, model=model).render(state, size=size, view=view, background=background,
                                                             detail=detail)


def renderer_signature(backend: str | None = None) -> dict[str, str]:
    """The process renderer's signature (see ``Renderer.signature``); creates the renderer if needed."""
    return get_renderer(backend).signature()


class _CallableModule(type(sys.modules[__name__])):
    """This module, callable: ``facerender.render(state, ...)`` renders, and ``facerender.render.Renderer``,
    ``from facerender import render as m`` and ``from facerender.render import ...`` all keep working."""

    def __call__(self, state: Any, size: int | str | tuple[int, int] = 512, view: str = "front",
                 background: str = "white", backend: str | None = None, device: str | int | None = None,
                 detail: str = "full", model=None) -> np.ndarray:
        return render(state, size=size, view=view, background=background, backend=backend, device=device,
                      detail=detail, model=model)


sys.modules[__name__].__class__ = _CallableModule
