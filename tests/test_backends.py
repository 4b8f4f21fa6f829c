"""Backend selection: PYOPENGL_PLATFORM, then the request, then EGL, then OSMesa; one clear error otherwise."""
import sys

import pytest

from facerender import backends
from facerender.backends import BackendError
from facerender.errors import FacerenderError


@pytest.fixture
def fresh(monkeypatch):
    """A process in which no backend was chosen and PyOpenGL is not imported yet."""
    monkeypatch.setattr(backends, "_chosen", None)
    monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
    monkeypatch.delitem(sys.modules, "OpenGL", raising=False)
    return monkeypatch


def _probes(monkeypatch, **reasons):
    monkeypatch.setattr(backends, "probe", lambda name: reasons.get(name))


def test_environment_variable_wins_over_default(fresh):
    _probes(fresh)
    fresh.setenv("PYOPENGL_PLATFORM", "osmesa")
    assert backends.choose() == "osmesa"


def test_request_used_when_environment_is_unset(fresh):
    _probes(fresh)
    assert backends.choose("osmesa") == "osmesa"
    import os

    assert os.environ["PYOPENGL_PLATFORM"] == "osmesa"


def test_default_is_egl_then_osmesa(fresh):
    _probes(fresh)
    assert backends.choose() == "egl"
    fresh.setattr(backends, "_chosen", None)
    fresh.delenv("PYOPENGL_PLATFORM")
    _probes(fresh, egl="no EGL here")
    assert backends.choose() == "osmesa"


def test_no_backend_names_both_debian_packages(fresh):
    _probes(fresh, egl="cannot load its library", osmesa="cannot load its library")
    with pytest.raises(BackendError) as info:
        backends.choose()
    message = str(info.value)
    assert "libegl1 libgl1-mesa-dri" in message and "libosmesa6" in message
    assert isinstance(info.value, FacerenderError)


def test_requested_backend_missing_names_its_package(fresh):
    _probes(fresh, osmesa="cannot load its library")
    with pytest.raises(BackendError, match="libosmesa6"):
        backends.choose("osmesa")


def test_real_probe_reports_a_missing_library(fresh):
    fresh.setitem(backends.LIBRARIES, "osmesa", ("libNoSuchOSMesa.so.99",))
    reason = backends.probe("osmesa")
    assert reason is not None and "libNoSuchOSMesa" in reason
    fresh.setitem(backends.LIBRARIES, "egl", ("libNoSuchEGL.so.99",))
    with pytest.raises(BackendError, match="libegl1 libgl1-mesa-dri.*libosmesa6"):
        backends.choose()


def test_unknown_names_are_rejected(fresh):
    with pytest.raises(BackendError, match="unknown backend 'vulkan'"):
        backends.choose("vulkan")
    fresh.setenv("PYOPENGL_PLATFORM", "glx")
    with pytest.raises(BackendError, match="PYOPENGL_PLATFORM='glx'"):
        backends.choose()


def test_environment_and_request_must_agree(fresh):
    _probes(fresh)
    fresh.setenv("PYOPENGL_PLATFORM", "egl")
    with pytest.raises(BackendError, match="conflicts"):
        backends.choose("osmesa")


def test_no_switch_after_the_choice(fresh):
    _probes(fresh)
    assert backends.choose("egl") == "egl"
    assert backends.choose() == "egl"
    assert backends.choose("egl") == "egl"
    with pytest.raises(BackendError, match="cannot switch"):
        backends.choose("osmesa")


def test_refuses_when_pyopengl_was_imported_for_another_platform(fresh):
    _probes(fresh)
    fresh.setitem(sys.modules, "OpenGL", object())
    with pytest.raises(BackendError, match="before facerender chose"):
        backends.choose("osmesa")


@pytest.mark.parametrize("name", backends.BACKENDS)
def test_installed_backends_probe_clean(name):
    # The CI image installs both (README); a failure here names what is missing.
    assert backends.probe(name) is None


def test_probing_does_not_disturb_a_live_renderer():
    import importlib

    import numpy as np

    R = importlib.import_module("facerender.render")
    before = R.render(np.zeros(66, np.int64), size=32)
    backends.probe("egl")  # used to eglTerminate the shared display, killing the renderer's context
    backends.probe("osmesa")
    assert np.array_equal(R.render(np.zeros(66, np.int64), size=32), before)
