"""Choose the headless OpenGL backend (EGL, Mesa-only EGL or OSMesa) before PyOpenGL is imported, and the
EGL device; create the context.

PyOpenGL binds to one platform at its first import, fixed by ``PYOPENGL_PLATFORM``; so the choice is made
here, once per process: ``PYOPENGL_PLATFORM`` if set, else the caller's request (``--backend``), else EGL if
its libraries load and find a device, else OSMesa. When nothing loads, one error names the Debian packages.

EGL devices: on a machine with an NVIDIA driver, glvnd lists the GPU first and ``egl`` renders on it (fast,
but not byte-identical to llvmpipe: goldens then compare at tier 2). ``FACERENDER_EGL_DEVICE`` (or
``--device``) picks a device by index or as ``gpu`` / ``software``; ``mesa`` is EGL restricted to Mesa's
vendor library (``__EGL_VENDOR_LIBRARY_FILENAMES``), i.e. llvmpipe on the CPU whatever GPU is present.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import glob
import importlib
import importlib.util
import os
import platform as _platform
import sys
import threading
import types
from dataclasses import dataclass
from pathlib import Path

from .errors import FacerenderError

BACKENDS = ("egl", "osmesa", "mesa")
PLATFORM = {"egl": "egl", "osmesa": "osmesa", "mesa": "egl"}  # the PyOpenGL platform of each backend
PACKAGES = {"egl": "libegl1 libgl1-mesa-dri", "osmesa": "libosmesa6", "mesa": "libegl1 libegl-mesa0 libgl1-mesa-dri"}
# Shared libraries each backend needs (sonames as Debian ships them); tests swap these to simulate absence.
LIBRARIES = {"egl": ("libEGL.so.1",), "osmesa": ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"),
             "mesa": ("libEGL.so.1",)}
DEVICE_ENV = "FACERENDER_EGL_DEVICE"
VENDOR_ENV = "__EGL_VENDOR_LIBRARY_FILENAMES"  # glvnd: load only these vendor libraries
# Where distributions put Mesa's glvnd EGL vendor file; tests swap these.
MESA_VENDOR_GLOBS = ("/usr/share/glvnd/egl_vendor.d/*mesa*.json", "/etc/glvnd/egl_vendor.d/*mesa*.json")
EGL_EXTENSIONS, EGL_DRM_DEVICE_FILE_EXT = 0x3055, 0x3233

_chosen: str | None = None
_context_pid: int | None = None  # the process that made the first GL context (llvmpipe's threads live there)


class BackendError(FacerenderError, RuntimeError):
    """No usable headless OpenGL backend, an unknown backend name, or a switch after the first render."""


def _install_hint(names: tuple[str, ...] | list[str]) -> str:
    cmds = " or ".join(f"`apt-get install {PACKAGES[n]}` ({n.upper() if n == 'egl' else 'OSMesa'})" for n in names)
    return f"install the system package(s): {cmds}"


def _load_first(candidates: tuple[str, ...]) -> ctypes.CDLL:
    errors = []
    for name in candidates:
        try:
            return ctypes.CDLL(name)
        except OSError as exc:
            errors.append(str(exc))
    raise OSError("; ".join(errors) or "no candidate library names")


def _egl_lib() -> ctypes.CDLL:
    lib = _load_first(LIBRARIES["egl"])
    lib.eglGetProcAddress.restype = ctypes.c_void_p
    lib.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    return lib


@dataclass(frozen=True)
class EGLDevice:
    """One EGL device as ``eglQueryDevicesEXT`` lists it (its index is what pyrender and EGL_DEVICE_ID use)."""

    index: int
    extensions: tuple[str, ...] = ()
    drm_file: str | None = None

    @property
    def software(self) -> bool:
        """Mesa's software device (llvmpipe on the CPU)."""
        return "EGL_MESA_device_software" in self.extensions

    @property
    def kind(self) -> str:
        if self.software:
            return "software (Mesa llvmpipe)"
        if "EGL_NV_device_cuda" in self.extensions:
            return "GPU (NVIDIA)"
        return "GPU"

    def describe(self) -> str:
        return f"device {self.index}: {self.kind}" + (f", {self.drm_file}" if self.drm_file else "")


def egl_devices() -> list[EGLDevice]:
    """The EGL devices of this machine, in EGL's order (empty when EGL lacks device enumeration)."""
    lib = _egl_lib()
    query, query_string = lib.eglGetProcAddress(b"eglQueryDevicesEXT"), lib.eglGetProcAddress(b"eglQueryDeviceStringEXT")
    if not query:
        return []
    query = ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_int))(query)
    count = ctypes.c_int(0)
    if not query(0, None, ctypes.byref(count)) or count.value < 1:
        return []
    handles = (ctypes.c_void_p * count.value)()
    query(count.value, handles, ctypes.byref(count))
    as_string = ctypes.CFUNCTYPE(ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int)(query_string) if query_string else None
    out = []
    for i in range(count.value):
        exts: tuple[str, ...] = ()
        drm = None
        if as_string is not None:
            exts = tuple((as_string(handles[i], EGL_EXTENSIONS) or b"").decode("ascii", "replace").split())
            if "EGL_EXT_device_drm" in exts:
                drm = (as_string(handles[i], EGL_DRM_DEVICE_FILE_EXT) or b"").decode("ascii", "replace") or None
        out.append(EGLDevice(i, exts, drm))
    return out


def select_device(devices: list[EGLDevice], requested: str | int | None = None, mesa: bool = False) -> EGLDevice:
    """The device to render on: ``requested`` (an index, ``gpu`` or ``software``; else ``FACERENDER_EGL_DEVICE``,
    else ``EGL_DEVICE_ID``), by default the first GPU (that is what a GPU host has one for), else device 0.

    ``mesa`` accepts only Mesa's software device. Raises ``BackendError`` naming the devices there are.
    """
    if requested is None or (isinstance(requested, str) and not requested.strip()):
        requested = os.environ.get(DEVICE_ENV) or os.environ.get("EGL_DEVICE_ID") or None
    listing = "; ".join(d.describe() for d in devices) or "none"
    if not devices:
        raise BackendError("EGL finds no device (is Mesa's DRI driver installed?); "
                           f"{_install_hint(['mesa' if mesa else 'egl'])}")
    pool = [d for d in devices if d.software] if mesa else list(devices)
    if mesa and not pool:
        raise BackendError(f"the mesa backend needs Mesa's software EGL device, and EGL lists none ({listing}); "
                           f"{_install_hint(['mesa'])}")
    if requested is None:
        gpus = [d for d in pool if not d.software]
        return gpus[0] if gpus else pool[0]
    text = str(requested).strip().lower()
    if text in ("gpu", "software"):
        match = [d for d in pool if d.software == (text == "software")]
        if not match:
            raise BackendError(f"no {text} EGL device here ({listing})")
        return match[0]
    try:
        index = int(text)
    except ValueError:
        raise BackendError(f"EGL device {requested!r} is not an index, 'gpu' or 'software' (devices: {listing})") from None
    chosen_one = next((d for d in devices if d.index == index), None)
    if chosen_one is None:
        raise BackendError(f"there is no EGL device {index} (devices: {listing})")
    if mesa and not chosen_one.software:
        raise BackendError(f"the mesa backend renders on Mesa's software device, and {chosen_one.describe()} "
                           f"is not one (devices: {listing}); use --backend egl for a GPU")
    return chosen_one


def mesa_vendor_file() -> str | None:
    """Mesa's glvnd EGL vendor file (``50_mesa.json``), or None when it is not installed."""
    for pattern in MESA_VENDOR_GLOBS:
        found = sorted(glob.glob(pattern))
        if found:
            return found[0]
    return None


def _use_mesa_vendor() -> str | None:
    """Restrict glvnd to Mesa (before libEGL loads); None when done, else why it cannot be."""
    current = os.environ.get(VENDOR_ENV)
    if current:
        return None if "mesa" in current.lower() else f"{VENDOR_ENV}={current} names another vendor than Mesa"
    vendor = mesa_vendor_file()
    if vendor is None:
        return "Mesa's EGL vendor file (egl_vendor.d/50_mesa.json) is not installed"
    os.environ[VENDOR_ENV] = vendor
    return None


def probe(name: str) -> str | None:
    """Why backend ``name`` cannot be used here, or None when it can (checked without importing PyOpenGL)."""
    if name == "mesa":
        reason = _use_mesa_vendor()
        if reason is not None:
            return reason
    try:
        lib = _load_first(LIBRARIES[name])
    except OSError as exc:
        return f"cannot load its library ({exc})"
    if name == "osmesa":
        return None if hasattr(lib, "OSMesaCreateContextAttribs") else "libOSMesa lacks OSMesaCreateContextAttribs"
    # EGL: the library loads; a display must also initialise (needs Mesa's DRI drivers, libgl1-mesa-dri).
    lib = _egl_lib()
    lib.eglGetDisplay.restype = ctypes.c_void_p
    lib.eglGetDisplay.argtypes = [ctypes.c_void_p]
    lib.eglInitialize.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    get_platform_display = lib.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
    devices = egl_devices()
    if devices and get_platform_display:  # the path pyrender takes: a device's platform display
        try:
            device = select_device(devices, mesa=name == "mesa")
        except BackendError as exc:
            return str(exc)
        query = ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_int))(
            lib.eglGetProcAddress(b"eglQueryDevicesEXT"))
        handles = (ctypes.c_void_p * len(devices))()
        count = ctypes.c_int(0)
        query(len(devices), handles, ctypes.byref(count))
        display = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p)(
            get_platform_display
        )(0x313F, handles[device.index], None)
    elif lib.eglGetProcAddress(b"eglQueryDevicesEXT"):
        return "EGL finds no device (is Mesa's DRI driver installed?)"
    else:
        display = lib.eglGetDisplay(None)
    if not display or not lib.eglInitialize(display, None, None):
        return "EGL display does not initialise (is Mesa's DRI driver installed?)"
    # No eglTerminate: the display is one per device and process, and terminating it would kill the
    # contexts of any renderer already using it; pyrender initialises this same display next.
    return None


AUTO = ("egl", "osmesa")  # tried in this order when nothing is asked for


def choose(requested: str | None = None) -> str:
    """The backend this process uses; sets ``PYOPENGL_PLATFORM`` so PyOpenGL binds to it on first import.

    Order: ``PYOPENGL_PLATFORM`` if set, else ``requested``, else EGL if usable, else OSMesa. ``mesa`` is the
    EGL platform restricted to Mesa's vendor library. Calling again with a different request after the choice
    is made raises ``BackendError`` (one GL platform per process).
    """
    global _chosen
    if requested is not None:
        requested = requested.strip().lower()
        if requested not in BACKENDS:
            raise BackendError(f"unknown backend {requested!r}: choose one of {', '.join(BACKENDS)}")
    env = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if _chosen is not None:
        if requested is not None and requested != _chosen:
            raise BackendError(
                f"this process already renders with {_chosen}; it cannot switch to {requested} "
                "(one OpenGL platform per process: use a separate process)"
            )
        return _chosen
    if env:
        if env not in AUTO:
            raise BackendError(f"PYOPENGL_PLATFORM={env!r} is not a headless backend: use one of {', '.join(AUTO)}")
        if requested is not None and PLATFORM[requested] != env:
            raise BackendError(
                f"PYOPENGL_PLATFORM={env} is set, which conflicts with the requested backend {requested}; "
                "unset PYOPENGL_PLATFORM or drop the backend option"
            )
        name = requested or env
    elif requested is not None:
        name = requested
    else:
        name = None
    if name is not None:
        reason = probe(name)
        if reason is not None:
            raise BackendError(f"the {name} backend is not available: {reason}; {_install_hint([name])}")
    else:
        reasons = {}
        for candidate in AUTO:
            reasons[candidate] = probe(candidate)
            if reasons[candidate] is None:
                name = candidate
                break
        if name is None:
            detail = "; ".join(f"{n}: {r}" for n, r in reasons.items())
            raise BackendError(f"no headless OpenGL backend could be loaded ({detail}); {_install_hint(list(AUTO))}")
    platform = PLATFORM[name]
    if "OpenGL" in sys.modules and env != platform:
        raise BackendError(
            f"PyOpenGL was imported before facerender chose the {name} backend; "
            f"set PYOPENGL_PLATFORM={platform} before importing OpenGL or pyrender"
        )
    os.environ["PYOPENGL_PLATFORM"] = platform
    _chosen = name
    return name


def chosen() -> str | None:
    """The backend already chosen in this process, or None."""
    return _chosen


def context_inherited() -> int | None:
    """The pid of the ancestor this forked process inherited live GL state from, or None.

    A child forked after a GL context exists cannot make one of its own (Mesa's worker threads did not
    survive the fork: the child hangs); so the renderer refuses with a clear error instead.
    """
    return _context_pid if _context_pid is not None and _context_pid != os.getpid() else None


# ---------------------------------------------------------------------------------------------------------
# Loading pyrender without what offscreen rendering never uses
# ---------------------------------------------------------------------------------------------------------

# pyrender's package imports these at its top level, yet an offscreen render never touches them: trimesh's
# package (with scipy.spatial, scipy.optimize and networkx's graph algorithms behind it, ~0.6 s of a cold
# start; pyrender only needs trimesh.transformations, a plain numpy module, and the rest in Mesh.from_trimesh
# and Scene.bounds), freetype (only pyrender's text overlay makes a font, ~10 ms) and the interactive viewer
# (pyglet's windowing, ~0.1 s). They wait until first used. networkx (~0.1 s) is kept out differently: its
# one user, pyrender's Scene, gets the small transform tree below (SCENE_GRAPH_NAMES is what it may call).
DEFERRED_PACKAGES = ("trimesh", "freetype")
_defer_lock = threading.RLock()


class _DeferredModule(types.ModuleType):
    """Stands in for a package until one of its attributes is asked for; then imports the real one (which
    replaces it in ``sys.modules``) and hands that attribute on, so every holder of the stand-in keeps working.
    It carries the package's ``__path__``, so its submodules (``trimesh.transformations``) import for real
    without running the package's ``__init__``."""

    def __init__(self, spec) -> None:
        super().__init__(spec.name)
        self.__spec__ = spec
        self.__path__ = list(spec.submodule_search_locations or [])

    def __getattr__(self, attr: str):
        return getattr(_load_deferred(self.__name__), attr)

    def __dir__(self):
        return dir(_load_deferred(self.__name__))


def _load_deferred(name: str) -> types.ModuleType:
    """The real module ``name``, importing it (and its package) now if only stand-ins are in ``sys.modules``."""
    with _defer_lock:
        current = sys.modules.get(name)
        if current is not None and not isinstance(current, _DeferredModule):
            return current
        stand_in = sys.modules.pop(name, None)
        try:
            return importlib.import_module(name)
        except BaseException:
            if stand_in is not None:
                sys.modules.setdefault(name, stand_in)
            raise


class _DeferredViewer:
    """pyrender's interactive ``Viewer``, imported from pyrender (with pyglet) when one is first made."""

    def __new__(cls, *args, **kwargs):
        return _load_viewer().Viewer(*args, **kwargs)


def _load_viewer():
    with _defer_lock:
        current = sys.modules.get("pyrender.viewer")
        if current is not None and getattr(current, "Viewer", None) is not _DeferredViewer:
            return current
        sys.modules.pop("pyrender.viewer", None)
        real = importlib.import_module("pyrender.viewer")
        pyrender = sys.modules.get("pyrender")
        if pyrender is not None and getattr(pyrender, "Viewer", None) is _DeferredViewer:
            pyrender.Viewer = real.Viewer
        return real


# The names pyrender.scene may use from networkx (``nx.DiGraph``, ``nx.shortest_path``) and from its graph
# (``self._digraph.add_node`` ...); tests/test_lazy_imports.py reads pyrender/scene.py and fails if a newer
# pyrender uses anything else, so the tree below never meets a call it does not know.
SCENE_GRAPH_NAMES = {"nx": ("DiGraph", "shortest_path"),
                     "graph": ("add_node", "add_edge", "neighbors", "remove_node")}


def _real_networkx() -> types.ModuleType:
    """networkx itself, imported now if needed (only a scene-graph error or an unknown name needs it)."""
    with _defer_lock:
        if isinstance(sys.modules.get("networkx"), _NetworkxStandIn):
            return _load_deferred("networkx")
        return importlib.import_module("networkx")


class _SceneTree:
    """pyrender's transform tree: one edge from each node to its parent, ``'world'`` at the root, which
    pyrender keeps in a ``networkx.DiGraph``; here a dict child -> parent with the four operations pyrender.scene
    performs on it, so rendering never imports networkx. Misuse raises what networkx raises (it is then imported)."""

    def __init__(self) -> None:
        self._parent: dict = {}  # node -> its parent (the one successor), or None for a root
        self._children: dict = {}  # node -> the set of nodes whose parent it is (so removal is not a scan)

    def __reduce__(self):
        # Unpickled as whatever DiGraph pyrender.scene has in the loading process (networkx's own there,
        # when pyrender was imported plainly), with the same nodes and edges.
        return _scene_graph_from, (dict(self._parent),)

    def add_node(self, node) -> None:
        if node not in self._parent:
            self._parent[node] = None
            self._children.setdefault(node, set())

    def add_edge(self, node, parent) -> None:
        if self._parent.get(node) not in (None, parent):  # a second successor: beyond a tree, use networkx's
            raise NotImplementedError("a pyrender scene node has one parent")
        self.add_node(node)
        self.add_node(parent)
        self._parent[node] = parent
        self._children[parent].add(node)

    def __contains__(self, node) -> bool:
        return node in self._parent

    def neighbors(self, node):
        if node not in self._parent:
            raise _real_networkx().NetworkXError(f"The node {node} is not in the digraph.")
        parent = self._parent[node]
        return iter(() if parent is None else (parent,))

    def remove_node(self, node) -> None:
        if node not in self._parent:
            raise _real_networkx().NetworkXError(f"The node {node} is not in the digraph.")
        parent = self._parent.pop(node)
        if parent is not None:
            self._children[parent].discard(node)
        for child in self._children.pop(node, ()):  # edges into it go too, as in networkx
            self._parent[child] = None

    def path(self, source, target) -> list:
        """The path from ``source`` up to ``target`` (networkx's shortest path in a tree)."""
        if source not in self._parent or target not in self._parent:
            nx = _real_networkx()
            graph = nx.DiGraph()
            graph.add_nodes_from(self._parent)
            graph.add_edges_from((c, p) for c, p in self._parent.items() if p is not None)
            return nx.shortest_path(graph, source, target)  # raises NodeNotFound as it would have
        path, node = [source], source
        while node != target:
            node = self._parent[node]
            if node is None or len(path) > len(self._parent):
                raise _real_networkx().NetworkXNoPath(f"No path between {source} and {target}.")
            path.append(node)
        return path


def _scene_graph_from(parent: dict):
    """A pickled scene tree rebuilt as the DiGraph class pyrender.scene uses in this process (the GL platform
    chosen first, as the renderer does: pyrender imports PyOpenGL, which fixes the process's platform)."""
    if chosen() is None and "OpenGL" not in sys.modules:
        try:
            choose()
        except BackendError:
            pass  # no headless GL here: the tree still unpickles (pyrender imports as it would anyway)
    import pyrender.scene

    graph = pyrender.scene.nx.DiGraph()
    for node in parent:
        graph.add_node(node)
    for node, up in parent.items():
        if up is not None:
            graph.add_edge(node, up)
    return graph


def _pyrender_uses_only_known_graph_calls(spec) -> bool:
    """True when this pyrender's scene.py calls nothing of networkx and its graph beyond SCENE_GRAPH_NAMES (read
    from its source, ~1 ms): otherwise a newer pyrender keeps the real networkx."""
    import re

    try:
        text = Path(spec.submodule_search_locations[0], "scene.py").read_text(encoding="utf-8")
    except (OSError, IndexError, TypeError):
        return False
    used_nx = set(re.findall(r"\bnx\.(\w+)", text))
    used_graph = set(re.findall(r"_digraph\.(\w+)", text))
    return bool(used_nx) and used_nx <= set(SCENE_GRAPH_NAMES["nx"]) and used_graph <= set(SCENE_GRAPH_NAMES["graph"])


class _SceneGraphs(types.ModuleType):
    """What ``nx`` means inside pyrender.scene once facerender imported it: the tree above, and networkx
    itself (imported then) for any other name."""

    DiGraph = _SceneTree

    def __init__(self) -> None:
        super().__init__("facerender.backends.scene_graphs", "networkx as pyrender.scene sees it (facerender.backends)")

    @staticmethod
    def shortest_path(G, source=None, target=None, *args, **kwargs):
        if isinstance(G, _SceneTree) and source is not None and target is not None and not args and not kwargs:
            return G.path(source, target)
        return _real_networkx().shortest_path(G, source, target, *args, **kwargs)

    def __getattr__(self, attr: str):
        if attr.startswith("__"):  # module machinery (repr, pickling) is not a networkx name
            raise AttributeError(attr)
        return getattr(_real_networkx(), attr)


class _NetworkxStandIn(_DeferredModule):
    """networkx in ``sys.modules`` only while pyrender imports (so pyrender.scene's ``import networkx as nx``
    costs nothing); removed right after, when pyrender.scene's ``nx`` becomes ``_SceneGraphs``."""


def _place_networkx_stand_in() -> _NetworkxStandIn | None:
    if "networkx" in sys.modules:
        return None
    pyrender_spec = importlib.util.find_spec("pyrender")
    if pyrender_spec is None or not _pyrender_uses_only_known_graph_calls(pyrender_spec):
        return None
    spec = importlib.util.find_spec("networkx")
    if spec is None or not spec.submodule_search_locations:
        return None
    stand_in = _NetworkxStandIn(spec)
    sys.modules["networkx"] = stand_in
    return stand_in


def _withdraw_networkx_stand_in(stand_in: _NetworkxStandIn | None) -> None:
    if stand_in is None:
        return
    if sys.modules.get("networkx") is stand_in:
        del sys.modules["networkx"]  # nothing else saw it: a later ``import networkx`` is the real one
    scene = sys.modules.get("pyrender.scene")
    if scene is not None and getattr(scene, "nx", None) is stand_in:
        scene.nx = _SceneGraphs()


def import_pyrender():
    """``import pyrender``, with trimesh, freetype and the interactive viewer put off until something uses
    them, and its scene graph kept without networkx.

    Only modules not imported yet are deferred. If this pyrender does not import the way the stand-ins
    expect (a newer release), the stand-ins are withdrawn and pyrender is imported plainly: slower, never broken.
    """
    with _defer_lock:
        if "pyrender" in sys.modules:
            return sys.modules["pyrender"]
        placed = []
        networkx_stand_in = _place_networkx_stand_in()
        for name in DEFERRED_PACKAGES:
            spec = importlib.util.find_spec(name) if name not in sys.modules else None
            if spec is not None and spec.submodule_search_locations:
                sys.modules[name] = _DeferredModule(spec)
                placed.append(name)
        if "pyrender.viewer" not in sys.modules:
            viewer = types.ModuleType("pyrender.viewer", "stand-in: the real viewer loads when a Viewer is made")
            viewer.Viewer = _DeferredViewer
            sys.modules["pyrender.viewer"] = viewer
            placed.append("pyrender.viewer")
        try:
            module = importlib.import_module("pyrender")
        except Exception:  # noqa: BLE001 - an unexpected pyrender: withdraw and import it the plain way
            for name in list(sys.modules):
                if name == "pyrender" or name.startswith("pyrender.") or name in placed:
                    del sys.modules[name]
            if networkx_stand_in is not None and sys.modules.get("networkx") is networkx_stand_in:
                del sys.modules["networkx"]
            return importlib.import_module("pyrender")
        _withdraw_networkx_stand_in(networkx_stand_in)
        return module


def create_platform(name: str, width: int = 1, height: int = 1, device: str | int | None = None):
    """(pyrender platform with a live, current context, the EGLDevice it renders on or None for OSMesa).

    ``device`` picks the EGL device (see ``select_device``). Rendering always goes to facerender's own
    framebuffer objects, so the platform's own surface size does not matter (OSMesa's is kept at 1×1).
    """
    dev = platform = None
    if PLATFORM.get(name) == "egl":
        dev = select_device(egl_devices(), device, mesa=name == "mesa")  # BackendError names the devices
    elif device not in (None, ""):
        raise BackendError(f"--device selects an EGL device; the {name} backend has none to choose")
    global _context_pid
    if _context_pid is None:
        _context_pid = os.getpid()
    try:
        import_pyrender()
        if dev is not None:
            from pyrender.platforms import egl

            platform = egl.EGLPlatform(width, height, device=egl.get_device_by_index(dev.index))
        elif name == "osmesa":
            from pyrender.platforms.osmesa import OSMesaPlatform

            platform = OSMesaPlatform(width, height)
        else:  # pragma: no cover - choose() validates names
            raise BackendError(f"unknown backend {name!r}")
        platform.init_context()
        platform.make_current()
    except BaseException as exc:
        if platform is not None:  # half made: release what it took before saying why
            try:
                release_platform(name, platform)
            except Exception:  # noqa: BLE001 - the original failure is the one to report
                pass
        if isinstance(exc, BackendError) or not isinstance(exc, Exception):
            raise
        raise BackendError(f"could not create an {name} OpenGL context ({type(exc).__name__}: {exc}); "
                           f"{_install_hint([name])}") from exc
    return platform, dev


def release_platform(name: str, platform) -> None:
    """Destroy the platform's context without tearing down what other contexts share.

    pyrender's EGL ``delete_context`` calls ``eglTerminate``, which kills the display for every other live
    EGL context in the process; here the context is released and destroyed and the display left alone.
    """
    if PLATFORM.get(name) == "egl":
        from OpenGL import EGL as egl

        display, context = platform._egl_display, platform._egl_context
        if display is not None and context is not None:
            egl.eglMakeCurrent(display, egl.EGL_NO_SURFACE, egl.EGL_NO_SURFACE, egl.EGL_NO_CONTEXT)
            egl.eglDestroyContext(display, context)
        platform._egl_context = None
        platform._egl_display = None  # so pyrender's __del__ does not terminate the shared display
    else:
        platform.delete_context()


# The instruction-set extensions that change llvmpipe's code paths (x86 and Arm names as /proc/cpuinfo spells them).
SIMD_FLAGS = ("sse2", "ssse3", "sse4_1", "sse4_2", "avx", "avx2", "fma", "f16c", "avx512f", "avx512bw",
              "avx512vl", "neon", "asimd", "sve")
CPUINFO = Path("/proc/cpuinfo")


def host_cpu(cpuinfo: str | None = None) -> dict[str, str]:
    """The CPU model, its SIMD flags and any ``GALLIUM_OVERRIDE_CPU_CAPS``: what llvmpipe compiles for.

    Informational in a renderer signature (recorded with goldens, shown in failure reports).
    """
    if cpuinfo is None:
        try:
            cpuinfo = CPUINFO.read_text(errors="replace")
        except OSError:
            cpuinfo = ""
    model, flags = "", set()
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        key = key.strip().lower()
        if key in ("model name", "hardware", "cpu model") and not model:
            model = value.strip()
        elif key in ("flags", "features") and not flags:
            flags = set(value.split())
    return {"cpu_model": model or _platform.processor() or _platform.machine() or "unknown",
            "cpu_flags": " ".join(f for f in SIMD_FLAGS if f in flags),
            "cpu_caps_override": os.environ.get("GALLIUM_OVERRIDE_CPU_CAPS", "")}
