"""The studio's web application (Starlette): the page, and a small JSON API over one Session and one RenderThread.

Requests carry data only (sentences, view names, numbers), JSON bodies up to the CLI's library-file
limit. POSTs must be ``application/json``, which a page on another site cannot send without a CORS
preflight this app never grants, and the Host header must name this server (no DNS rebinding).
"""
from __future__ import annotations

import asyncio
import json
from importlib import resources

import numpy as np
from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.middleware import Middleware
from starlette.requests import Request
from starlette.responses import JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from ..errors import FacerenderError
from . import session as ses
from .regions import click_points, presets
from .worker import Busy, RenderThread, Stopped, Superseded

STATIC = resources.files("facerender.studio").joinpath("static")
CSP = ("default-src 'self'; img-src 'self' blob: data:; media-src 'self' blob:; style-src 'self'; "
       "script-src 'self'; connect-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'")


class HTTPProblem(Exception):
    """An answer other than 200, with a message for the page."""

    def __init__(self, status: int, message: str, **extra) -> None:
        super().__init__(message)
        self.status, self.message, self.extra = status, message, extra


def host_name(header: str) -> str:
    """The host of a Host header without its port: ``127.0.0.1:8765`` -> ``127.0.0.1``, ``[::1]:80`` -> ``::1``."""
    header = header.strip().lower()
    if header.startswith("["):
        return header[1:header.find("]")] if "]" in header else ""
    return header.split(":")[0]


class HostCheck:
    """ASGI middleware: answer 400 unless the Host header names this server (against DNS rebinding).

    Starlette's TrustedHostMiddleware cuts an IPv6 literal at its first colon, so this one parses it."""

    def __init__(self, app, allowed_hosts: list[str]) -> None:
        self.app = app
        self.allowed = {host_name(h) if h.startswith("[") else h.lower() for h in allowed_hosts}

    async def __call__(self, scope, receive, send):
        if scope["type"] in ("http", "websocket") and "*" not in self.allowed:
            headers = dict(scope.get("headers") or [])
            host = host_name(headers.get(b"host", b"").decode("latin-1"))
            if host not in self.allowed:
                await Response("Invalid host header", status_code=400, media_type="text/plain")(scope, receive, send)
                return
        await self.app(scope, receive, send)


def _problem(status: int, message: str, **extra) -> JSONResponse:
    return JSONResponse({"error": {"message": message, **extra}}, status_code=status)


def _language_problem(exc: FacerenderError) -> JSONResponse:
    """A LanguageError as the CLI shows it (line, column, the caret), plus its position for the page."""
    return _problem(422, str(exc), line=getattr(exc, "line", None), column=getattr(exc, "column", None),
                    kind=type(exc).__name__)


async def read_json(request: Request) -> dict:
    """The request's JSON object, refusing other content types and bodies over the size limit."""
    ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if ctype != "application/json":
        raise HTTPProblem(415, "send the request as application/json")
    length = request.headers.get("content-length")
    if length is not None and (not length.isdigit() or int(length) > ses.MAX_BODY):
        raise HTTPProblem(413, f"the request is larger than the limit of {ses.MAX_BODY:,} bytes")
    data = bytearray()
    async for chunk in request.stream():
        data += chunk
        if len(data) > ses.MAX_BODY:
            raise HTTPProblem(413, f"the request is larger than the limit of {ses.MAX_BODY:,} bytes")
    try:
        body = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise HTTPProblem(400, f"the request is not JSON ({exc})") from None
    if not isinstance(body, dict):
        raise HTTPProblem(400, "the request must be a JSON object")
    return body


def _handler(fn):
    """Turn the project's errors into JSON answers (422 with the CLI's message), never a traceback."""

    async def wrapped(request: Request):
        try:
            return await fn(request)
        except HTTPProblem as exc:
            return _problem(exc.status, exc.message, **exc.extra)
        except Superseded:
            return _problem(409, "superseded by a newer preview", superseded=True)
        except Busy as exc:
            return _problem(503, str(exc))
        except Stopped as exc:
            return _problem(503, str(exc))
        except FacerenderError as exc:
            return _language_problem(exc)

    return wrapped


def _download(content: bytes, media_type: str, filename: str) -> Response:
    return Response(content, media_type=media_type,
                    headers={"Content-Disposition": f'attachment; filename="{filename}"'})


def create_app(session: ses.Session, worker: RenderThread, allowed_hosts: list[str] | None = None) -> Starlette:
    """The app for one session and its started render thread."""

    async def evaluate(body: dict):
        return await run_in_threadpool(session.evaluate, body.get("sentence"), body.get("domain", "standard"),
                                       body.get("on_range", "error"))

    async def index(request: Request):
        html = STATIC.joinpath("index.html").read_bytes()
        return Response(html, media_type="text/html; charset=utf-8",
                        headers={"Content-Security-Policy": CSP, "X-Content-Type-Options": "nosniff",
                                 "Cache-Control": "no-store"})

    async def meta(request: Request):
        from .. import domains, faps, masks
        from ..animate import EASINGS
        from ..language import MAX_LENGTH
        from ..render import size_limits, view_names

        table = [{"number": f.number, "name": f.name, "unit": f.unit, "group": f.group, "side": f.side,
                  "bidirectional": f.bidirectional, "description": f.description} for f in faps.low_level()]
        doms = {name: {"lo": domains.get(name).lo.tolist(), "hi": domains.get(name).hi.tolist()}
                for name in domains.names()}
        regions = [{"name": n, "description": masks.describe(n), "faps": list(masks.get(n).faps())}
                   for n in masks.names()]
        return JSONResponse({
            "faps": table, "groups": presets()["fap_groups"], "domains": doms, "regions": regions,
            "click_regions": presets()["click_regions"], "views": list(view_names()),
            "sizes": presets()["sizes"], "default_size": presets()["default_size"],
            "size_limits": list(size_limits()), "max_sentence": MAX_LENGTH, "max_body": ses.MAX_BODY,
            "max_frames": presets()["max_frames"], "easings": list(EASINGS),
            "library_file": str(session.library_file) if session.library_file else None,
            "backend": worker.backend,
        })

    async def library(request: Request):
        return JSONResponse({"entries": session.entries()})

    async def regions(request: Request):
        view = request.query_params.get("view", "front")
        try:
            size = int(request.query_params.get("size", "256"))
        except ValueError:
            raise HTTPProblem(400, "size must be a whole number of pixels") from None
        ses.view_args({"size": size, "view": view})
        points = await run_in_threadpool(click_points, view, size, size)
        return JSONResponse({"size": size, "view": view, "points": list(points)})

    async def eval_(request: Request):
        state = await evaluate(await read_json(request))
        return JSONResponse({"values": [int(v) for v in state.values],
                             "nonzero": {k: int(v) for k, v in state.to_dict().items()}})

    async def preview(request: Request):
        body = await read_json(request)
        view = ses.view_args(body)
        quality, how = ses.preview_quality(body)
        state = await evaluate(body)
        client = str(body.get("client", request.client.host if request.client else "?"))[:64]
        values = np.asarray(state.values)
        image = await asyncio.wrap_future(worker.preview(client, lambda r: r.render(values, **how, **view)))
        data, media = await run_in_threadpool(ses.encode_preview, image, quality)  # off the render thread
        # the picture's FAP values travel with it, so the page shows values and picture of one sentence
        # and needs no second request per change
        return Response(data, media_type=media,
                        headers={"Cache-Control": "no-store", "X-Facerender-Quality": quality,
                                 "X-Facerender-Values": json.dumps([int(v) for v in values])})

    async def export(request: Request):
        fmt = request.path_params["fmt"]
        body = await read_json(request)
        state = await evaluate(body)
        values = np.asarray(state.values)
        if fmt == "png":
            view = ses.view_args(body)
            png = await asyncio.wrap_future(worker.job(lambda r: ses.export_png(r, values, view)))
            return _download(png, "image/png", "facerender.png")
        if fmt == "fap":
            data = await run_in_threadpool(ses.fap_bytes, values[None, :], 25.0, "facerender")
            return _download(data, "text/plain", "facerender.fap")
        if fmt == "glb":
            data = await run_in_threadpool(ses.glb_bytes, values, bool(body.get("morph_targets", False)))
            return _download(data, "model/gltf-binary", "facerender.glb")
        raise HTTPProblem(404, f"unknown export format {fmt!r}; choose png, fap or glb")

    async def define(request: Request):
        body = await read_json(request)
        result = await run_in_threadpool(session.define, body.get("text"), body.get("description", ""))
        return JSONResponse(result)

    async def timeline_stream(request: Request):
        body = await read_json(request)
        values, fps = await run_in_threadpool(ses.stream, session, body)
        return JSONResponse({"fps": fps, "frames": values.tolist()})

    async def timeline_export(request: Request):
        fmt = request.path_params["fmt"]
        body = await read_json(request)
        values, fps = await run_in_threadpool(ses.stream, session, body)
        if fmt == "fap":
            data = await run_in_threadpool(ses.fap_bytes, values, fps, "facerender")
            return _download(data, "text/plain", "facerender.fap")
        if fmt == "glb":
            data = await run_in_threadpool(ses.animation_glb, values, fps)
            return _download(data, "model/gltf-binary", "facerender.glb")
        if fmt not in ("gif", "mp4"):
            raise HTTPProblem(404, f"unknown animation format {fmt!r}; choose gif, mp4, fap or glb")
        job = ses.animation_job(values, fps, fmt, ses.view_args(body))
        data = await asyncio.wrap_future(worker.job(job))
        return _download(data, "image/gif" if fmt == "gif" else "video/mp4", f"facerender.{fmt}")

    async def stats(request: Request):
        return JSONResponse(dict(worker.stats))

    routes = [
        Route("/", index),
        Route("/api/meta", _handler(meta)),
        Route("/api/library", _handler(library)),
        Route("/api/regions", _handler(regions)),
        Route("/api/stats", _handler(stats)),
        Route("/api/eval", _handler(eval_), methods=["POST"]),
        Route("/api/preview", _handler(preview), methods=["POST"]),
        Route("/api/export/{fmt}", _handler(export), methods=["POST"]),
        Route("/api/define", _handler(define), methods=["POST"]),
        Route("/api/timeline/stream", _handler(timeline_stream), methods=["POST"]),
        Route("/api/timeline/export/{fmt}", _handler(timeline_export), methods=["POST"]),
        Mount("/static", StaticFiles(directory=str(STATIC))),
    ]
    middleware = [Middleware(HostCheck, allowed_hosts=allowed_hosts or ["127.0.0.1", "localhost"])]
    return Starlette(routes=routes, middleware=middleware)
