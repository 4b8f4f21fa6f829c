"""The benchmarks' one timer: the smallest wall (or other clock's) time of repeated calls, the least
disturbed run on a shared machine."""
from __future__ import annotations

import time


def best_time(fn, repeat: int, clock=time.perf_counter, warm_up: bool = True) -> float:
    """Smallest ``clock`` time of ``repeat`` calls of ``fn``, in seconds; one untimed call first unless
    ``warm_up`` is false (allocations, caches, weights)."""
    if warm_up:
        fn()
    times = []
    for _ in range(repeat):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return min(times)
