"""What runs where the pixels are made: render rows with the process's one renderer, return PNG bytes.

A worker is a process (spawned, never forked: a GL context must not cross a fork) that keeps one
renderer for its lifetime. It receives plain tasks (name, 66 values, size, view, background), encodes
each image as PNG and sends the bytes back with their pixel hash and its renderer signature; the caller
writes the files, so workers need no shared file system and a worker killed mid-task writes nothing.
"""
from __future__ import annotations

import os
from typing import Any

_signature: dict[str, str] | None = None
_settings: dict[str, Any] = {"backend": None}


def configure(backend: str | None = None, lp_threads: int | None = None) -> None:
    """Set up this worker process before its renderer exists: the GL backend and llvmpipe's thread count.

    ``LP_NUM_THREADS`` is read when Mesa creates its first context, so it must be set before that.
    """
    if lp_threads:
        os.environ["LP_NUM_THREADS"] = str(int(lp_threads))
    _settings["backend"] = backend


def init_process(backend: str | None = None, lp_threads: int | None = None) -> None:
    """Process-pool initializer: configure, then make the renderer now (so its start is not in the first task)."""
    configure(backend, lp_threads)
    signature()


def signature() -> dict[str, str]:
    """This process's renderer signature (makes the renderer on first use)."""
    global _signature
    if _signature is None:
        from ..render import renderer_signature

        _signature = renderer_signature(_settings["backend"])
    return _signature


def render_rows(tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Render each task with this process's renderer: {name, png, pixel_hash, signature} or {name, error}."""
    import numpy as np

    from ..errors import FacerenderError
    from ..imagefile import png_bytes
    from ..render import get_renderer
    from .records import image_hash

    sig = signature()
    out = []
    for task in tasks:
        try:
            renderer = get_renderer(_settings["backend"], model=task.get("model"))
            image = renderer.render(np.asarray(task["values"], dtype=np.int64), size=tuple(task["size"]),
                                    view=task["view"], background=task["background"])
            out.append({"name": task["name"], "png": png_bytes(image), "pixel_hash": image_hash(image),
                        "signature": sig})
        except FacerenderError as exc:
            out.append({"name": task["name"], "error": str(exc)})
    return out


def render_thread(backend: str | None = None, lp_threads: int | None = None):
    """A started thread that owns this process's renderer (``studio.worker.RenderThread``), for hosts whose
    task threads come and go (a Dask worker runs tasks on a pool of threads; a renderer is thread-bound).
    Its jobs are ``fn(renderer)``; ``render_rows`` there uses the same process renderer."""
    from ..studio.worker import RenderThread

    configure(backend, lp_threads)

    def make():
        signature()  # the process renderer, made on the render thread
        from ..render import get_renderer

        return get_renderer(_settings["backend"])

    return RenderThread(factory=make, max_jobs=1_000_000).start()
