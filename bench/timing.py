"""Timing helper shared by the bench_*.py modules (found because bench/, the running script's directory, is first on the path)."""
from __future__ import annotations

import time


def best_time(fn, repeats: int = 5, clock=time.perf_counter) -> float:
    """Shortest time [s] of ``repeats`` calls of ``fn()`` on ``clock`` (the least disturbed run)."""
    best = float("inf")
    for _ in range(repeats):
        t0 = clock()
        fn()
        best = min(best, clock() - t0)
    return best


def best_cpu_time(fn, repeats: int = 5) -> float:
    """Shortest CPU time [s] of this process over ``repeats`` calls of ``fn()``.

    CPU time (time.process_time) is less inflated than wall time by the other users of a shared
    machine; it counts every thread of the process (e.g. a multithreaded BLAS).
    """
    return best_time(fn, repeats, clock=time.process_time)
