"""The studio's render thread: one thread owns the renderer; previews coalesce per client, jobs interleave.

A fake renderer stands in for the GL one (the scheduling is what is tested here; tests/test_studio_api.py
runs the real one). Nothing here sleeps: tasks block on events the test releases.
"""
from __future__ import annotations

import threading
from concurrent.futures import CancelledError

import pytest

from facerender.studio.worker import Busy, RenderThread, Stopped, Superseded


class FakeRenderer:
    def __init__(self) -> None:
        self.thread = threading.get_ident()
        self.closed_on = None
        self.backend = "fake"

    def close(self) -> None:
        self.closed_on = threading.get_ident()


@pytest.fixture
def worker():
    made = []

    def factory():
        made.append(FakeRenderer())
        return made[-1]

    w = RenderThread(factory).start()
    w.made = made
    yield w
    w.stop()


def _blocker(worker):
    """Occupy the render thread until the returned event is set."""
    entered, release = threading.Event(), threading.Event()

    def task(r):
        entered.set()
        release.wait(10)
        return "blocker"

    fut = worker.preview("blocker", task)
    assert entered.wait(10)
    return release, fut


def test_every_task_runs_on_the_thread_that_made_the_renderer(worker):
    seen = [worker.preview(f"c{i}", lambda r: (threading.get_ident(), r.thread)).result(10) for i in range(5)]
    seen += [worker.job(lambda r: (threading.get_ident(), r.thread)).result(10)]
    assert {s for s in seen} == {(worker.thread_id, worker.thread_id)}
    assert worker.thread_id != threading.get_ident()
    worker.stop()
    assert worker.made[0].closed_on == worker.thread_id  # closed on its own thread too


def test_a_newer_preview_supersedes_the_waiting_one_of_the_same_client(worker):
    release, blocker = _blocker(worker)
    first = worker.preview("tab", lambda r: "first")
    second = worker.preview("tab", lambda r: "second")
    third = worker.preview("tab", lambda r: "third")
    release.set()
    assert blocker.result(10) == "blocker"
    assert third.result(10) == "third"
    for stale in (first, second):
        with pytest.raises(Superseded):
            stale.result(10)
    assert worker.stats["superseded"] == 2
    assert worker.stats["previews"] == 2  # the blocker and the newest: the stale ones were never drawn


def test_clients_are_served_oldest_first_so_a_busy_tab_cannot_starve_another(worker):
    order = []
    release, _ = _blocker(worker)
    a1 = worker.preview("A", lambda r: order.append("A1"))
    b1 = worker.preview("B", lambda r: order.append("B1"))
    a2 = worker.preview("A", lambda r: order.append("A2"))  # replaces A1 and goes behind B
    release.set()
    b1.result(10), a2.result(10)
    with pytest.raises(Superseded):
        a1.result(10)
    assert order == ["B1", "A2"]


def test_a_long_job_lets_waiting_previews_through_between_its_steps(worker):
    order = []
    step_gate = threading.Event()

    def job(r):
        def gen():
            for k in range(3):
                order.append(f"frame{k}")
                if k == 0:
                    step_gate.wait(10)  # the test submits a preview while the job is at frame 0
                yield
            return "done"
        return gen()

    fut = worker.job(job)
    while "frame0" not in order:
        threading.Event().wait(0.001)
    preview = worker.preview("tab", lambda r: order.append("preview"))
    step_gate.set()
    assert fut.result(10) == "done"
    preview.result(10)
    assert order.index("preview") < order.index("frame2")  # served between the job's frames


def test_too_many_waiting_jobs_are_refused_not_queued(worker):
    release, _ = _blocker(worker)
    futures = [worker.job(lambda r: "ok") for _ in range(4)]
    with pytest.raises(Busy):
        worker.job(lambda r: "one too many")
    release.set()
    assert [f.result(10) for f in futures] == ["ok"] * 4


def test_a_preview_whose_client_went_away_is_not_drawn(worker):
    drawn = []
    release, _ = _blocker(worker)
    gone = worker.preview("tab", lambda r: drawn.append("gone"))
    assert gone.cancel()
    worker.preview("tab", lambda r: drawn.append("newer")).cancel()
    kept = worker.preview("other", lambda r: drawn.append("kept"))
    release.set()
    kept.result(10)
    assert drawn == ["kept"]
    with pytest.raises(CancelledError):
        gone.result(0)


def test_errors_in_a_task_reach_the_caller_and_the_thread_goes_on(worker):
    def bad(r):
        raise ValueError("boom")

    with pytest.raises(ValueError, match="boom"):
        worker.preview("tab", bad).result(10)
    assert worker.preview("tab", lambda r: 42).result(10) == 42


def test_stop_fails_what_is_waiting_and_refuses_new_work(worker):
    release, _ = _blocker(worker)
    waiting = worker.preview("tab", lambda r: "never")
    job = worker.job(lambda r: "never")
    stopper = threading.Thread(target=worker.stop)
    stopper.start()
    release.set()
    stopper.join(10)
    for fut in (waiting, job):
        with pytest.raises(Stopped):
            fut.result(10)
    with pytest.raises(Stopped):
        worker.preview("tab", lambda r: 1).result(1)


def test_a_renderer_that_cannot_be_made_fails_start():
    def factory():
        raise RuntimeError("no GL here")

    with pytest.raises(RuntimeError, match="no GL here"):
        RenderThread(factory).start()


def test_busy_time_counts_the_drawing_not_the_waiting():
    """stats["busy_s"]: time inside previews and job steps, read from the thread's clock (a stand-in here,
    moved only by the tasks), so a benchmark can tell a starved render thread from an idle one."""
    now = [0.0]

    def advance(dt):
        def task(r):
            now[0] += dt
            return dt
        return task

    def job(r):
        for _ in range(3):
            now[0] += 1.0
            yield
        return "done"

    w = RenderThread(FakeRenderer, clock=lambda: now[0]).start()
    try:
        assert w.preview("tab", advance(7.0)).result(10) == 7.0
        assert w.job(job).result(10) == "done"
        now[0] += 100.0  # time passing with nothing to draw is not busy
        assert w.preview("tab", advance(0.5)).result(10) == 0.5
        assert w.stats["busy_s"] == pytest.approx(10.5)
    finally:
        w.stop()
