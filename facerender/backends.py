"""Choose the headless OpenGL backend (EGL or OSMesa) before PyOpenGL is imported, and create its context.

PyOpenGL binds to one platform at its first import, fixed by ``PYOPENGL_PLATFORM``; so the choice is made
here, once per process: ``PYOPENGL_PLATFORM`` if set, else the caller's request (``--backend``), else EGL if
its libraries load and find a device, else OSMesa. When nothing loads, one error names the Debian packages.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

from .errors import FacerenderError

BACKENDS = ("egl", "osmesa")
PACKAGES = {"egl": "libegl1 libgl1-mesa-dri", "osmesa": "libosmesa6"}
# Shared libraries each backend needs (sonames as Debian ships them); tests swap these to simulate absence.
LIBRARIES = {"egl": ("libEGL.so.1",), "osmesa": ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")}

_chosen: str | None = None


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


def probe(name: str) -> str | None:
    """Why backend ``name`` cannot be used here, or None when it can (checked without importing PyOpenGL)."""
    try:
        lib = _load_first(LIBRARIES[name])
    except OSError as exc:
        return f"cannot load its library ({exc})"
    if name == "osmesa":
        return None if hasattr(lib, "OSMesaCreateContextAttribs") else "libOSMesa lacks OSMesaCreateContextAttribs"
    # EGL: the library loads; a display must also initialise (needs Mesa's DRI drivers, libgl1-mesa-dri).
    lib.eglGetProcAddress.restype = ctypes.c_void_p
    lib.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    lib.eglGetDisplay.restype = ctypes.c_void_p
    lib.eglGetDisplay.argtypes = [ctypes.c_void_p]
    lib.eglInitialize.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    query = lib.eglGetProcAddress(b"eglQueryDevicesEXT")
    get_platform_display = lib.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
    if query and get_platform_display:  # the path pyrender takes: first EGL device
        devices = (ctypes.c_void_p * 1)()
        count = ctypes.c_int(0)
        ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_int))(query)(
            1, devices, ctypes.byref(count)
        )
        if count.value < 1:
            return "EGL finds no device (is Mesa's DRI driver installed?)"
        display = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p)(
            get_platform_display
        )(0x313F, devices[0], None)
    else:
        display = lib.eglGetDisplay(None)
    if not display or not lib.eglInitialize(display, None, None):
        return "EGL display does not initialise (is Mesa's DRI driver installed?)"
    # No eglTerminate: the display is one per device and process, and terminating it would kill the
    # contexts of any renderer already using it; pyrender initialises this same display next.
    return None


def choose(requested: str | None = None) -> str:
    """The backend this process uses; sets ``PYOPENGL_PLATFORM`` so PyOpenGL binds to it on first import.

    Order: ``PYOPENGL_PLATFORM`` if set, else ``requested``, else EGL if usable, else OSMesa. Calling again
    with a different request after the choice is made raises ``BackendError`` (one GL platform per process).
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
        if env not in BACKENDS:
            raise BackendError(f"PYOPENGL_PLATFORM={env!r} is not a headless backend: use one of {', '.join(BACKENDS)}")
        if requested is not None and requested != env:
            raise BackendError(
                f"PYOPENGL_PLATFORM={env} is set, which conflicts with the requested backend {requested}; "
                "unset PYOPENGL_PLATFORM or drop the backend option"
            )
        name = env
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
        for candidate in BACKENDS:
            reasons[candidate] = probe(candidate)
            if reasons[candidate] is None:
                name = candidate
                break
        if name is None:
            detail = "; ".join(f"{n}: {r}" for n, r in reasons.items())
            raise BackendError(f"no headless OpenGL backend could be loaded ({detail}); {_install_hint(list(BACKENDS))}")
    if "OpenGL" in sys.modules and env != name:
        raise BackendError(
            f"PyOpenGL was imported before facerender chose the {name} backend; "
            f"set PYOPENGL_PLATFORM={name} before importing OpenGL or pyrender"
        )
    os.environ["PYOPENGL_PLATFORM"] = name
    _chosen = name
    return name


def chosen() -> str | None:
    """The backend already chosen in this process, or None."""
    return _chosen


def create_platform(name: str, width: int = 1, height: int = 1):
    """A pyrender platform object for ``name`` with a live, current context.

    Rendering always goes to facerender's own framebuffer objects, so the platform's own surface size does
    not matter (OSMesa's buffer is kept at 1×1 to save memory).
    """
    try:
        if name == "egl":
            from pyrender.platforms import egl

            platform = egl.EGLPlatform(width, height, device=egl.get_device_by_index(int(os.environ.get("EGL_DEVICE_ID", "0"))))
        elif name == "osmesa":
            from pyrender.platforms.osmesa import OSMesaPlatform

            platform = OSMesaPlatform(width, height)
        else:  # pragma: no cover - choose() validates names
            raise BackendError(f"unknown backend {name!r}")
        platform.init_context()
        platform.make_current()
    except BackendError:
        raise
    except Exception as exc:  # PyOpenGL/driver failures deep inside: say what and what to install
        raise BackendError(f"could not create an {name} OpenGL context ({type(exc).__name__}: {exc}); "
                           f"{_install_hint([name])}") from exc
    return platform


def release_platform(name: str, platform) -> None:
    """Destroy the platform's context without tearing down what other contexts share.

    pyrender's EGL ``delete_context`` calls ``eglTerminate``, which kills the display for every other live
    EGL context in the process; here the context is released and destroyed and the display left alone.
    """
    if name == "egl":
        from OpenGL import EGL as egl

        display, context = platform._egl_display, platform._egl_context
        if display is not None and context is not None:
            egl.eglMakeCurrent(display, egl.EGL_NO_SURFACE, egl.EGL_NO_SURFACE, egl.EGL_NO_CONTEXT)
            egl.eglDestroyContext(display, context)
        platform._egl_context = None
        platform._egl_display = None  # so pyrender's __del__ does not terminate the shared display
    else:
        platform.delete_context()
