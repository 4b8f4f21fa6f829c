"""The server's one renderer, owned by one thread: previews coalesce per client, long jobs run between them.

A renderer is thread-bound (one GL context, made current on the thread that created it), so every use
goes through :class:`RenderThread`. A preview from a client replaces that client's preview still
waiting (the older one ends with :class:`Superseded`), so a slider drag never queues behind a backlog;
clients waiting are served oldest first, so one busy tab cannot starve another. A long job (an
animation) is a generator stepped one frame at a time, with waiting previews served between steps.
"""
from __future__ import annotations

import threading
import time
from collections import OrderedDict, deque
from concurrent.futures import Future, InvalidStateError
from typing import Any, Callable

from ..errors import FacerenderError

MAX_JOBS = 4  # long jobs waiting at once; more are refused (busy) rather than queued without bound


class Superseded(FacerenderError):
    """A newer preview from the same client replaced this one before it was drawn."""


class Busy(FacerenderError):
    """Too many long jobs are waiting; try again when one has finished."""


class Stopped(FacerenderError):
    """The render thread has stopped."""


def _default_factory():
    from ..render import Renderer

    return Renderer()


class RenderThread:
    """One thread that creates, uses and closes the renderer; tasks are ``fn(renderer) -> result``."""

    def __init__(self, factory: Callable[[], Any] | None = None, max_jobs: int = MAX_JOBS,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self._factory = factory or _default_factory
        self._max_jobs = max_jobs
        self._clock = clock
        self._cond = threading.Condition()
        self._previews: OrderedDict[str, tuple[Callable, Future]] = OrderedDict()
        self._jobs: deque[tuple[Callable, Future]] = deque()
        self._stop = False
        self._ready: Future = Future()
        self._thread = threading.Thread(target=self._run, name="facerender-render", daemon=True)
        # busy_s: seconds spent drawing (previews, job steps); what a drag leaves idle is the wall time minus it
        self.stats = {"previews": 0, "superseded": 0, "jobs": 0, "steps": 0, "busy_s": 0.0}
        self.backend: str | None = None

    # -- control ------------------------------------------------------------------------------------------

    def start(self, timeout: float | None = 120.0) -> "RenderThread":
        """Start the thread and wait until the renderer exists (re-raises its creation error)."""
        self._thread.start()
        self._ready.result(timeout=timeout)
        return self

    def stop(self, timeout: float | None = 30.0) -> None:
        """Finish the step in progress, fail what is waiting, close the renderer on its own thread."""
        with self._cond:
            self._stop = True
            self._cond.notify_all()
        if self._thread.is_alive():
            self._thread.join(timeout)

    @property
    def thread_id(self) -> int | None:
        return self._thread.ident

    # -- submitting ---------------------------------------------------------------------------------------

    def preview(self, client: str, task: Callable) -> Future:
        """Draw ``task`` for ``client`` soon; a preview of the same client still waiting is superseded."""
        fut: Future = Future()
        with self._cond:
            if self._stop:
                fut.set_exception(Stopped("the studio's renderer has stopped"))
                return fut
            old = self._previews.pop(client, None)
            if old is not None:
                self.stats["superseded"] += 1
                _fail(old[1], Superseded("replaced by a newer preview"))
            self._previews[client] = (task, fut)
            self._cond.notify()
        return fut

    def job(self, task: Callable) -> Future:
        """Run ``task(renderer)``; if it returns a generator, step it one ``next()`` at a time with waiting
        previews served between steps; the generator's return value is the job's result."""
        fut: Future = Future()
        with self._cond:
            if self._stop:
                fut.set_exception(Stopped("the studio's renderer has stopped"))
                return fut
            if len(self._jobs) >= self._max_jobs:
                raise Busy(f"{len(self._jobs)} exports are already waiting; try again when one has finished")
            self._jobs.append((task, fut))
            self._cond.notify()
        return fut

    # -- the thread ---------------------------------------------------------------------------------------

    def _run(self) -> None:
        try:
            renderer = self._factory()
        except BaseException as exc:  # noqa: BLE001 - reported to start()'s caller
            self._ready.set_exception(exc)
            return
        self.backend = getattr(renderer, "backend", None)
        self._ready.set_result(True)
        active: tuple[Any, Future] | None = None  # a job's generator in progress
        try:
            while True:
                preview = job = None
                with self._cond:
                    while not self._stop and not self._previews and not self._jobs and active is None:
                        self._cond.wait()
                    if self._stop:
                        break
                    if self._previews:
                        _, preview = self._previews.popitem(last=False)  # the longest-waiting client first
                    elif active is None:
                        job = self._jobs.popleft()
                if preview is not None:
                    self._call(preview, renderer)
                    self.stats["previews"] += 1
                elif job is not None:
                    active = self._begin(job, renderer)
                elif active is not None:
                    active = self._step(active)
        finally:
            self._fail_waiting(active)
            close = getattr(renderer, "close", None)
            if close is not None:
                close()

    def _timed(self, fn, *args):
        """``fn(*args)``, its time added to ``stats["busy_s"]`` before anyone sees its result."""
        t0 = self._clock()
        try:
            return fn(*args)
        finally:
            self.stats["busy_s"] += self._clock() - t0

    def _call(self, item: tuple[Callable, Future], renderer) -> None:
        task, fut = item
        if not fut.set_running_or_notify_cancel():  # the client went away
            return
        try:
            fut.set_result(self._timed(task, renderer))
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting request
            fut.set_exception(exc)

    def _begin(self, item: tuple[Callable, Future], renderer):
        task, fut = item
        if not fut.set_running_or_notify_cancel():
            return None
        self.stats["jobs"] += 1
        try:
            result = self._timed(task, renderer)
        except BaseException as exc:  # noqa: BLE001
            fut.set_exception(exc)
            return None
        if hasattr(result, "__next__"):
            return (result, fut)
        fut.set_result(result)
        return None

    def _step(self, active: tuple[Any, Future]):
        gen, fut = active
        self.stats["steps"] += 1
        try:
            self._timed(next, gen)
        except StopIteration as stop:
            fut.set_result(stop.value)
            return None
        except BaseException as exc:  # noqa: BLE001
            fut.set_exception(exc)
            return None
        return active

    def _fail_waiting(self, active) -> None:
        with self._cond:
            waiting = [f for _, f in self._previews.values()] + [f for _, f in self._jobs]
            self._previews.clear()
            self._jobs.clear()
        if active is not None:
            active[0].close()
            waiting.append(active[1])
        for fut in waiting:
            _fail(fut, Stopped("the studio's renderer has stopped"))


def _fail(fut: Future, exc: BaseException) -> None:
    """End a waiting future with ``exc`` unless it is already done or was cancelled by its client."""
    try:
        fut.set_exception(exc)
    except InvalidStateError:
        pass
